// Memory safety, output integrity and resource limits of the handcap program
// (issue 25): poses that cannot show the hand, outputs that would overwrite
// an input or each other, runs that fail or are killed, full disks, closed
// pipes, second signals, frames too small, too large or missing, and the
// exit-code classes of each.
#include <gtest/gtest.h>

#include <csignal>
#include <filesystem>
#include <fstream>
#include <string>
#include <vector>

#include <sys/stat.h>
#include <sys/wait.h>

#include <opencv2/core.hpp>

#include "engine/io/pose_csv.hpp"
#include "engine/io/sequence_json.hpp"
#include "engine/space/glove_data.hpp"
#include "platform/errors.hpp"
#include "platform/image/image_files.hpp"
#include "platform/video/video_io.hpp"
#include "tests/support/test_support.hpp"

namespace handcap {
namespace {

namespace fs = std::filesystem;
using test::make_sequence;
using test::quoted;

// The pose CSV `text` with field `column` of data row `row` (0-based) set to
// `value`, verbatim (write_pose_csv's fixed decimals would round 1e-308 to 0).
std::string with_field(const std::string& text, size_t row, size_t column, const std::string& value) {
  std::vector<std::string> lines;
  size_t start = 0;
  while (start < text.size()) {
    const size_t end = text.find('\n', start);
    lines.push_back(text.substr(start, end - start));
    start = end == std::string::npos ? text.size() : end + 1;
  }
  std::string& line = lines.at(row + 1);
  size_t a = 0;
  for (size_t k = 0; k < column; ++k) a = line.find(',', a) + 1;
  const size_t b = line.find(',', a);
  line.replace(a, b == std::string::npos ? std::string::npos : b - a, value);
  std::string out;
  for (const auto& l : lines) out += l + "\n";
  return out;
}

// Runs a shell command line; the exit code (128 + signal when killed by one).
int run_shell(const std::string& command) {
  const int status = std::system(command.c_str());
  if (status == -1) return -1;
  if (WIFSIGNALED(status)) return 128 + WTERMSIG(status);
  return WEXITSTATUS(status);
}

std::string bin() { return quoted(test::handcap_binary()); }

TEST(CliSafety, InitPoseThatCannotShowTheHandIsExit3NamingTheField) {
  // A finite but huge s or tx once reached the rasteriser, whose casts above
  // INT_MAX wrote outside its buffer (s = 1e8: SIGSEGV) or hung (s = 5e7).
  test::TempDir d;
  const std::string seq = make_sequence(d, 2);
  const std::string good = test::read_file(seq + "/init.csv");
  struct Case {
    const char* column;
    size_t index;  // frame,tx,ty,s,...
    const char* value;
  };
  for (const Case& c : {Case{"s", 3, "1e8"}, Case{"s", 3, "5e7"}, Case{"s", 3, "1e-308"}, Case{"tx", 1, "1e12"},
                        Case{"ty", 2, "-1e12"}}) {
    const std::string init = d.file("init.csv");
    test::write_file(init, with_field(good, 0, c.index, c.value));
    for (const std::string& command : {"track " + quoted(seq) + " --out " + quoted(d.file("est.csv")),
                                      "calibrate --source " + quoted(seq) + " --out " + quoted(d.file("hand.json"))}) {
      std::string err;
      EXPECT_EQ(test::run_handcap(command + " --init " + quoted(init), nullptr, &err), exit_code::kInput)
          << c.column << " = " << c.value << "\n" << err;
      EXPECT_NE(err.find(std::string("column ") + c.column), std::string::npos) << err;
    }
  }
  EXPECT_FALSE(fs::exists(d.file("est.csv")));
  EXPECT_FALSE(fs::exists(d.file("hand.json")));
}

TEST(CliSafety, OutputsNamingAnInputOrEachOtherAreUsageErrorsAndLeaveThemWhole) {
  test::TempDir d;
  const std::string seq = make_sequence(d, 3);
  const SequenceSpec spec = read_sequence_json(seq);
  const std::string frame0 = spec.frame_path(0), frame1 = spec.frame_path(1);
  const std::vector<std::string> inputs = {seq + "/init.csv", seq + "/hand.json", seq + "/sequence.json", frame0,
                                           frame1};
  std::vector<std::string> before;
  for (const auto& f : inputs) before.push_back(test::read_file(f));
  const std::string base = "-q track " + quoted(seq);
  const std::string est = d.file("est.csv");
  const std::vector<std::string> cases = {
      " --out " + quoted(seq + "/init.csv"),
      " --out " + quoted(seq + "/hand.json"),
      " --out " + quoted(seq + "/sequence.json"),
      " --out " + quoted(frame0),
      // The same frame through another spelling of its path.
      " --out " + quoted((fs::path(frame1).parent_path() / "." / fs::path(frame1).filename()).string()),
      " --out " + quoted(est) + " --overlay " + quoted(frame1),
      " --out " + quoted(d.file("x.mp4")) + " --overlay " + quoted(d.file("x.mp4")),
  };
  for (const std::string& c : cases) {
    std::string err;
    EXPECT_EQ(test::run_handcap(base + c, nullptr, &err), exit_code::kUsage) << c << "\n" << err;
    EXPECT_NE(err.find("--o"), std::string::npos) << err;  // names --out or --overlay
  }
  for (size_t i = 0; i < inputs.size(); ++i) EXPECT_EQ(test::read_file(inputs[i]), before[i]) << inputs[i];
  EXPECT_FALSE(fs::exists(d.file("x.mp4")));
  EXPECT_FALSE(fs::exists(est));
}

TEST(CliSafety, ARunThatFailsAtStartUpLeavesTheOldOutputWhole) {
  test::TempDir d;
  const std::string seq = make_sequence(d, 2);
  const std::string est = d.file("est.csv");
  test::write_file(est, "the old file\n");
  std::string err;
  EXPECT_EQ(test::run_handcap("track " + quoted(seq) + " --out " + quoted(est) + " --space " +
                                  quoted(d.file("no-such-space.json")),
                              nullptr, &err),
            exit_code::kInput)
      << err;
  EXPECT_EQ(test::read_file(est), "the old file\n");
  // A run that succeeds replaces it, and leaves no temporary file or lock.
  ASSERT_EQ(test::run_handcap("-q track " + quoted(seq) + " --out " + quoted(est), nullptr, &err), 0) << err;
  EXPECT_EQ(read_pose_csv(est).size(), 2u);
  for (const auto& e : fs::directory_iterator(d.path()))
    EXPECT_NE(e.path().filename().string()[0], '.') << e.path();
}

TEST(CliSafety, ASecondSignalExitsAtOnceAndLeavesTheOldOutputWhole) {
  test::TempDir d;
  const std::string seq = make_sequence(d, 100);
  const std::string est = d.file("est.csv");
  test::write_file(est, "the old file\n");
  test::RunningHandcap p({"-q", "track", seq, "--out", est, "--method", "random", "--particles", "3000"},
                         d.file("out"), d.file("err"));
  ASSERT_TRUE(p.started());
  ASSERT_TRUE(test::wait_until([&] { return test::partial_output_size(est) > 0; }, 120));
  p.signal(SIGINT);
  p.signal(SIGINT);
  const int code = p.wait(60);
  ASSERT_NE(code, -1) << "still running 60 s after the second signal";
  EXPECT_EQ(code, exit_code::kInterrupted) << test::read_file(d.file("err"));
  // Whichever signal ended it: the old file whole (second) or every finished row (first).
  const std::string text = test::read_file(est);
  if (text != "the old file\n") {
    EXPECT_EQ(text.back(), '\n');
    EXPECT_NO_THROW(read_pose_csv(est));
  }
  EXPECT_EQ(test::partial_output_size(est), -1) << "the temporary file is left behind";
}

TEST(CliSafety, ASecondWriterOfTheSameOutputIsRefused) {
  test::TempDir d;
  const std::string seq = make_sequence(d, 100);
  const std::string est = d.file("est.csv");
  test::RunningHandcap first({"-q", "track", seq, "--out", est, "--method", "random", "--particles", "3000"},
                             d.file("out"), d.file("err"));
  ASSERT_TRUE(first.started());
  ASSERT_TRUE(test::wait_until([&] { return test::partial_output_size(est) > 0; }, 120));
  std::string err;
  EXPECT_EQ(test::run_handcap("track " + quoted(seq) + " --out " + quoted(est), nullptr, &err), exit_code::kOutput)
      << err;
  EXPECT_NE(err.find("another run is writing it"), std::string::npos) << err;
  first.signal(SIGTERM);
  EXPECT_EQ(first.wait(60), exit_code::kInterrupted);
  const auto rows = read_pose_csv(est);  // the first run's rows, whole
  ASSERT_FALSE(rows.empty());
  for (size_t i = 0; i < rows.size(); ++i) EXPECT_EQ(rows[i].frame, static_cast<int>(i));
}

TEST(CliSafety, OverlayOnAFullDiskIsExit5AndKeepsTheOldFile) {
  test::TempDir d;
  const std::string seq = make_sequence(d, 20);
  {
    auto probe = platform::video::make_video_writer();
    std::string error;
    if (!probe->open(d.file("probe.mp4"), 30, 320, 240, error)) GTEST_SKIP() << "no mp4 encoder: " << error;
    probe->close();
  }
  const std::string mp4 = d.file("overlay.mp4");
  test::write_file(mp4, "the old file\n");
  // A file size limit of 10 kB: writes beyond it fail (EFBIG) as on a full disk.
  const int code = run_shell("ulimit -f 20; " + bin() + " -q track " + quoted(seq) + " --out - --overlay " +
                             quoted(mp4) + " >/dev/null 2>" + quoted(d.file("err")));
  const std::string err = test::read_file(d.file("err"));
  EXPECT_EQ(code, exit_code::kOutput) << err;
  EXPECT_NE(err.find("overlay.mp4"), std::string::npos) << err;
  // -q: without the warnings OpenCV's videoio prints for itself ("[ WARN...").
  // (GStreamer's own critical messages, which the read-back of the cut file
  // may raise, go through GLib and are not OpenCV's to silence.)
  EXPECT_EQ(err.find("[ WARN"), std::string::npos) << err;
  EXPECT_EQ(test::read_file(mp4), "the old file\n");
}

TEST(CliSafety, AnUnwritableOverlayNamesTheCauseNotTheEncoder) {
  test::TempDir d;
  const std::string seq = make_sequence(d, 2);
  std::string err;
  EXPECT_EQ(test::run_handcap("-q track " + quoted(seq) + " --out " + quoted(d.file("a.csv")) + " --overlay " +
                                  quoted(d.file("no-such-folder/x.mp4")),
                              nullptr, &err),
            exit_code::kOutput)
      << err;
  EXPECT_NE(err.find("No such file or directory"), std::string::npos) << err;
  EXPECT_EQ(err.find("encoder"), std::string::npos) << err;
}

TEST(CliSafety, AClosedStdoutIsExit5NotSigpipe) {
  test::TempDir d;
  const std::string seq = make_sequence(d, 30);
  const std::string code_file = d.file("code");
  run_shell("(" + bin() + " -q track " + quoted(seq) + " --out - 2>/dev/null; echo $? >" + quoted(code_file) +
            ") | head -c 1 >/dev/null");
  EXPECT_EQ(test::read_file(code_file), "5\n");
}

// `frames` grey PGM files frames/%06d.pgm of width x height under `dir`.
std::string write_pgm_frames(const test::TempDir& dir, const std::string& name, int width, int height, int frames) {
  const std::string folder = dir.file(name);
  fs::create_directories(folder);
  for (int i = 0; i < frames; ++i) {
    std::string bytes = "P5\n" + std::to_string(width) + " " + std::to_string(height) + "\n255\n";
    bytes.append(static_cast<size_t>(width) * height, static_cast<char>(40 + 10 * i));
    char file[32];
    std::snprintf(file, sizeof file, "/%06d.pgm", i);
    test::write_file(folder + file, bytes);
  }
  return "dir:" + folder + "/%06d.pgm";
}

TEST(CliSafety, FramesTooSmallOrTooLargeForTheTrackerAreExit3) {
  test::TempDir d;
  for (const auto& [name, w, h] : {std::tuple{"tiny", 12, 12}, std::tuple{"wide", 8200, 16}}) {
    const std::string source = write_pgm_frames(d, name, w, h, 2);
    std::string err;
    EXPECT_EQ(test::run_handcap("track --source " + quoted(source) + " --init auto --out " +
                                    quoted(d.file(std::string(name) + ".csv")),
                                nullptr, &err),
              exit_code::kInput)
        << name << "\n" << err;
    EXPECT_NE(err.find("16 to 8192 px"), std::string::npos) << err;
  }
}

TEST(CliSafety, AFrameOverTheMemoryBudgetIsExit3BeforeAllocatingForIt) {
  // A small PNG claiming 8192x8192 (67 Mpx): sized for, it took over 6 GB.
  test::TempDir d;
  fs::create_directories(d.file("big"));
  platform::image::write_png_file(d.file("big/000000.png"), cv::Mat(8192, 8192, CV_8UC1, cv::Scalar(0)));
  ASSERT_LT(fs::file_size(d.file("big/000000.png")), 1u << 20);
  // Under a 2 GB address-space limit, so a run that does allocate fails fast
  // (not under AddressSanitizer, whose shadow memory needs more).
#if defined(__SANITIZE_ADDRESS__)
  const std::string limit;
#else
  const std::string limit = "ulimit -v 2000000; ";
#endif
  const int code = run_shell(limit + bin() + " track --source " +
                             quoted("dir:" + d.file("big/%06d.png")) + " --init auto --out " +
                             quoted(d.file("big.csv")) + " 2>" + quoted(d.file("err")));
  const std::string err = test::read_file(d.file("err"));
  EXPECT_EQ(code, exit_code::kInput) << err;
  EXPECT_NE(err.find("--max-frame-pixels"), std::string::npos) << err;
}

TEST(CliSafety, MissingFramesInARowEndASequenceRunWithExit3) {
  // count 10,000,000 with 8 frames on disk once wrote a bad-frame row per
  // missing file for hours.
  test::TempDir d;
  const std::string seq = make_sequence(d, 8);
  SequenceSpec spec = read_sequence_json(seq);
  spec.count = 10'000'000;
  write_sequence_json(seq, spec);
  const std::string est = d.file("est.csv");
  test::RunningHandcap p({"-q", "track", seq, "--out", est, "--max-missing-frames", "20"}, d.file("out"),
                         d.file("err"));
  ASSERT_TRUE(p.started());
  const int code = p.wait(120);
  ASSERT_NE(code, -1) << "still running after 120 s";
  const std::string err = test::read_file(d.file("err"));
  EXPECT_EQ(code, exit_code::kInput) << err;
  EXPECT_NE(err.find("frames 8 to 27 are missing"), std::string::npos) << err;
  const auto rows = read_pose_csv(est);
  EXPECT_EQ(rows.size(), 28u);
}

TEST(CliSafety, ADirectoryOrFifoWhereAFrameShouldBeIsABadFrameRow) {
  test::TempDir d;
  const std::string seq = make_sequence(d, 5);
  const SequenceSpec spec = read_sequence_json(seq);
  fs::create_directories(d.file("frames"));
  for (int i = 0; i < 5; ++i) fs::copy_file(spec.frame_path(i), d.file("frames/" + std::to_string(i) + ".png"));
  fs::remove(d.file("frames/1.png"));
  fs::create_directory(d.file("frames/1.png"));
  fs::remove(d.file("frames/2.png"));
  ASSERT_EQ(::mkfifo(d.file("frames/2.png").c_str(), 0644), 0);
  const std::string est = d.file("est.csv");
  std::string err;
  ASSERT_EQ(test::run_handcap("track --source " + quoted("dir:" + d.file("frames/%d.png")) + " --hand " +
                                  quoted(seq + "/hand.json") + " --init " + quoted(seq + "/init.csv") + " --out " +
                                  quoted(est),
                              nullptr, &err),
            0)
      << err;
  const auto rows = read_pose_csv(est);
  ASSERT_EQ(rows.size(), 5u);
  EXPECT_EQ(rows[1].status, "bad_frame");
  EXPECT_EQ(rows[2].status, "bad_frame");
  EXPECT_NE(rows[3].status, "bad_frame");
  EXPECT_NE(err.find("2 bad frames"), std::string::npos) << err;
}

TEST(CliSafety, ABadUdpTargetIsAUsageError) {
  test::TempDir d;
  const std::string seq = make_sequence(d, 2);
  std::string err;
  EXPECT_EQ(test::run_handcap("track " + quoted(seq) + " --out " + quoted(d.file("a.csv")) + " --udp abc", nullptr,
                              &err),
            exit_code::kUsage)
      << err;
  EXPECT_NE(err.find("--udp"), std::string::npos) << err;
  EXPECT_FALSE(fs::exists(d.file("a.csv")));
}

TEST(CliSafety, ExportBvhRefusesPosesAndPrincipalPointsWithoutFiniteMotion) {
  test::TempDir d;
  const std::string seq = make_sequence(d, 2);
  test::write_file(d.file("tiny.csv"), with_field(test::read_file(seq + "/truth.csv"), 1, 3, "1e-308"));
  const std::string bvh = d.file("motion.bvh");
  std::string err;
  EXPECT_EQ(test::run_handcap("export-bvh " + quoted(d.file("tiny.csv")) + " --out " + quoted(bvh), nullptr, &err),
            exit_code::kInput)
      << err;
  EXPECT_NE(err.find("frame 1"), std::string::npos) << err;
  EXPECT_EQ(test::run_handcap("export-bvh " + quoted(seq + "/truth.csv") + " --principal nan,nan --out " + quoted(bvh),
                              nullptr, &err),
            exit_code::kUsage)
      << err;
  EXPECT_FALSE(fs::exists(bvh));
}

TEST(CliSafety, TrackHelpHoldsNoControlBytes) {
  std::string out, err;
  ASSERT_EQ(test::run_handcap("track --help", &out, &err), 0) << err;
  for (const char c : out) {
    const auto u = static_cast<unsigned char>(c);
    EXPECT_TRUE(u >= 0x20 || c == '\n') << "byte " << static_cast<int>(u) << " in\n" << out;
    if (u < 0x20 && c != '\n') break;
  }
}

TEST(CliSafety, LearnSpaceOnSamplesThatSpanNoSpaceIsExit3) {
  test::TempDir d;
  std::string header = "subject,object,t_s";
  for (const auto& n : space::kGloveColumnNames) header += "," + std::string(n);
  header += "\n";
  auto row = [](int subject, double v) {
    std::string r = std::to_string(subject) + ",1,4.0";
    for (int k = 0; k < space::kGloveAngles; ++k) r += "," + std::to_string(v);
    return r + "\n";
  };
  std::string constant = header;
  for (int k = 0; k < 200; ++k) constant += row(1 + k % 2, 0.2);
  for (const auto& [name, text] : {std::pair<std::string, std::string>{"one_row", header + row(1, 0.2)},
                                   std::pair<std::string, std::string>{"constant", constant}}) {
    const std::string glove = d.file(name + ".csv");
    test::write_file(glove, text);
    std::string err;
    EXPECT_EQ(test::run_handcap("learn-space --glove " + quoted(glove) + " --out " + quoted(d.file(name + ".json")),
                                nullptr, &err),
              exit_code::kInput)
        << name << "\n" << err;
    EXPECT_EQ(err.find("internal error"), std::string::npos) << err;
    EXPECT_FALSE(fs::exists(d.file(name + ".json")));
  }
}

TEST(CliSafety, BenchSaysWhichOverloadPolicyItUsedAndOffersLive) {
  // A replay never drops: "dropped 0" under overload is the policy, not a fast tracker.
  for (const std::string policy : {"replay", "live"}) {
    std::string out, err;
    ASSERT_EQ(test::run_handcap("-q bench --frames 6 --rendered 3 --fps 300 --json --policy " + policy, &out, &err), 0)
        << err;
    EXPECT_NE(out.find("\"policy\": \"" + policy + "\""), std::string::npos) << out;
  }
}

}  // namespace
}  // namespace handcap
