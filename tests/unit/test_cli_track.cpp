// `handcap track` (and bench, compare, devices) as a user runs them: live UDP output,
// an MP4 replay, missing cameras, a full disk, SIGINT/SIGTERM mid-run.
#include <gtest/gtest.h>

#include <algorithm>
#include <array>
#include <cerrno>
#include <csignal>
#include <cstring>
#include <filesystem>
#include <map>
#include <optional>

#include <arpa/inet.h>
#include <netinet/in.h>
#include <sys/socket.h>
#include <unistd.h>

#include <nlohmann/json.hpp>
#include <opencv2/imgproc.hpp>

#include "engine/filter/articulation_filter.hpp"
#include "engine/io/pose_csv.hpp"
#include "engine/space/configuration_space.hpp"
#include "engine/io/sequence_json.hpp"
#include "engine/model/hand_model.hpp"
#include "engine/synth/synth.hpp"
#include "platform/errors.hpp"
#include "platform/image/image_files.hpp"
#include "platform/video/video_io.hpp"
#include "tests/support/test_support.hpp"

namespace handcap {
namespace {

namespace fs = std::filesystem;

using test::make_sequence;
using test::quoted;

int count_lines(const std::string& text) {
  int n = 0;
  for (char c : text) n += c == '\n';
  return n;
}

// A UDP socket bound to a free IPv4 loopback port.
class UdpReceiver {
 public:
  UdpReceiver() {
    fd_ = ::socket(AF_INET, SOCK_DGRAM | SOCK_CLOEXEC, 0);
    int size = 4 << 20;  // room for every datagram of a run (the kernel caps it at rmem_max)
    ::setsockopt(fd_, SOL_SOCKET, SO_RCVBUF, &size, sizeof size);
    sockaddr_in a{};
    a.sin_family = AF_INET;
    a.sin_addr.s_addr = htonl(INADDR_LOOPBACK);
    socklen_t len = sizeof a;
    if (::bind(fd_, reinterpret_cast<sockaddr*>(&a), len) != 0 ||
        ::getsockname(fd_, reinterpret_cast<sockaddr*>(&a), &len) != 0) {
      ::close(fd_);
      fd_ = -1;
    }
    port_ = ntohs(a.sin_port);
  }
  ~UdpReceiver() {
    if (fd_ >= 0) ::close(fd_);
  }
  bool ok() const { return fd_ >= 0; }
  int port() const { return port_; }
  // The datagrams already queued (the sender has exited when this is called).
  std::vector<std::string> drain() {
    std::vector<std::string> got;
    static char buf[70000];
    for (;;) {
      const ssize_t n = ::recv(fd_, buf, sizeof buf, MSG_DONTWAIT);
      if (n < 0) break;
      got.emplace_back(buf, static_cast<size_t>(n));
    }
    return got;
  }

 private:
  int fd_ = -1;
  int port_ = 0;
};

TEST(CliTrack, UdpSendsOneJsonDatagramPerFrameMirroringTheCsvRow) {
  test::TempDir d;
  const std::string seq = make_sequence(d, 10);
  // Pipelined with HOST:PORT, then sequential with the port alone (loopback).
  for (const bool sequential : {false, true}) {
    UdpReceiver rx;
    ASSERT_TRUE(rx.ok());
    const std::string target = sequential ? std::to_string(rx.port()) : "127.0.0.1:" + std::to_string(rx.port());
    const std::string csv = d.file(sequential ? "seq.csv" : "pipe.csv");
    std::string err;
    ASSERT_EQ(test::run_handcap("-q track " + quoted(seq) + " --out " + quoted(csv) + " --udp " + target +
                                    (sequential ? " --sequential" : ""),
                                nullptr, &err),
              0)
        << err;
    const auto rows = read_pose_csv(csv);
    ASSERT_EQ(rows.size(), 10u);
    const std::vector<std::string> datagrams = rx.drain();
    ASSERT_EQ(datagrams.size(), rows.size()) << "one datagram per frame (" << target << ")";
    for (size_t i = 0; i < rows.size(); ++i) {
      const std::string& text = datagrams[i];
      ASSERT_EQ(text.back(), '\n') << "a JSON line";
      EXPECT_EQ(count_lines(text), 1);
      const auto j = nlohmann::json::parse(text);  // throws (fails the test) when not JSON
      const PoseRecord& row = rows[i];
      EXPECT_EQ(j.at("frame").get<int>(), row.frame);
      EXPECT_EQ(j.at("status").get<std::string>(), row.status);
      const auto& pose = j.at("pose");
      EXPECT_NEAR(pose.at("tx").get<double>(), row.pose.tx, 1e-4) << "frame " << i;
      EXPECT_NEAR(pose.at("ty").get<double>(), row.pose.ty, 1e-4);
      EXPECT_NEAR(pose.at("s").get<double>(), row.pose.s, 1e-6);
      const Eigen::Quaterniond q = quaternion_from_rotation(row.pose.R);
      EXPECT_NEAR(pose.at("qw").get<double>(), q.w(), 1e-7);
      EXPECT_NEAR(pose.at("qx").get<double>(), q.x(), 1e-7);
      EXPECT_NEAR(pose.at("qy").get<double>(), q.y(), 1e-7);
      EXPECT_NEAR(pose.at("qz").get<double>(), q.z(), 1e-7);
      ASSERT_EQ(j.at("joints").size(), static_cast<size_t>(kJoints));
      for (int k = 0; k < kJoints; ++k)
        EXPECT_NEAR(j.at("joints").at(std::string(kJointColumns[k])).get<double>(), row.joints[k], 1e-4)
            << kJointColumns[k] << " frame " << i;
      ASSERT_EQ(j.at("keypoints").size(), static_cast<size_t>(kKeypoints));
      for (const auto& k : j.at("keypoints")) {
        ASSERT_EQ(k.size(), 2u);
        EXPECT_TRUE(k[0].is_number() && k[1].is_number());
      }
      EXPECT_NEAR(j.at("score").get<double>(), row.score, 1e-4);
      EXPECT_GE(j.at("latency_ms").get<double>(), 0.0);
    }
  }
}

TEST(CliTrack, Mp4ReplayOfSixtyFramesGivesSixtyRows) {
  test::TempDir d;
  const std::string seq = make_sequence(d, 60);
  const SequenceSpec spec = read_sequence_json(seq);
  const std::string mp4 = d.file("clip.mp4");
  {
    auto writer = platform::video::make_video_writer();
    std::string error;
    ASSERT_TRUE(writer->open(mp4, spec.fps, 320, 240, error)) << "the video plug-in cannot write mp4 here: " << error;
    cv::Mat bgr;
    for (int i = 0; i < spec.count; ++i) {
      cv::cvtColor(platform::image::read_grey_image_file(spec.frame_path(i)), bgr, cv::COLOR_GRAY2BGR);
      ASSERT_TRUE(writer->write_bgr(bgr.data, static_cast<std::ptrdiff_t>(bgr.step[0])));
    }
    ASSERT_TRUE(writer->close());
  }
  std::string err;
  ASSERT_EQ(test::run_handcap("-q track --source " + quoted("file:" + mp4) + " --hand " + quoted(seq + "/hand.json") +
                                  " --init " + quoted(seq + "/init.csv") + " --out " + quoted(d.file("est.csv")),
                              nullptr, &err),
            0)
      << err;
  const auto rows = read_pose_csv(d.file("est.csv"));
  ASSERT_EQ(rows.size(), 60u);
  for (int i = 0; i < 60; ++i) {
    EXPECT_EQ(rows[static_cast<size_t>(i)].frame, i);
    EXPECT_NE(rows[static_cast<size_t>(i)].status, "bad_frame") << "frame " << i << " did not decode";
  }
}

TEST(CliDevices, MissingCamerasFailWithOneLineNamingWhatIsMissing) {
  std::string out, err;
  ASSERT_EQ(test::run_handcap("devices --json", &out, &err), 0) << err;
  const auto devices = nlohmann::json::parse(out);
  test::TempDir d;
  if (!fs::exists("/dev/video99")) {
    EXPECT_EQ(test::run_handcap("track --source v4l2:/dev/video99 --out " + quoted(d.file("a.csv")), nullptr, &err), 4);
    EXPECT_EQ(count_lines(err), 1) << err;
    EXPECT_NE(err.find("v4l2:/dev/video99: no such device"), std::string::npos) << err;
  }
  bool has_libcamera = false;
  for (const auto& dev : devices) has_libcamera |= dev.at("kind") == "libcamera";
  if (!has_libcamera) {
    EXPECT_EQ(test::run_handcap("track --source libcamera --out " + quoted(d.file("b.csv")), nullptr, &err), 4);
    EXPECT_EQ(count_lines(err), 1) << err;
    EXPECT_NE(err.find("libcamera"), std::string::npos) << err;
    EXPECT_NE(err.find("no cameras found"), std::string::npos) << err;
  }
}

TEST(CliFaults, FullDiskIsExitCodeFiveWithOneLine) {
  if (!fs::exists("/dev/full")) GTEST_SKIP() << "no /dev/full";
  test::TempDir d;
  const std::string seq = make_sequence(d, 12);
  for (const char* mode : {"", " --sequential"}) {
    std::string err;
    EXPECT_EQ(test::run_handcap("-q track " + quoted(seq) + " --out /dev/full" + mode, nullptr, &err), 5) << mode;
    EXPECT_EQ(count_lines(err), 1) << err;
    EXPECT_NE(err.find("/dev/full: write failed: No space left on device"), std::string::npos) << err;
  }
}

// Rows 0..n-1, each complete (read_pose_csv refuses a cut row), n in [1, total).
void expect_complete_prefix(const std::string& csv, int total, const std::string& what) {
  const std::string text = test::read_file(csv);
  ASSERT_FALSE(text.empty()) << what;
  EXPECT_EQ(text.back(), '\n') << what << ": the last row is cut";
  const auto rows = read_pose_csv(csv);
  ASSERT_GE(rows.size(), 1u) << what;
  EXPECT_LT(rows.size(), static_cast<size_t>(total)) << what << ": the run was not interrupted";
  for (size_t i = 0; i < rows.size(); ++i) EXPECT_EQ(rows[i].frame, static_cast<int>(i)) << what;
}

TEST(CliFaults, SigintSigtermAndSighupDuringTrackFlushEveryFinishedRowAndExit130) {
  test::TempDir d;
  constexpr int kFrames = 100;
  const std::string seq = make_sequence(d, kFrames);
  for (const int sig : {SIGINT, SIGTERM, SIGHUP}) {
    for (const bool sequential : {false, true}) {
      const std::string what = std::string(strsignal(sig)) + (sequential ? " sequential" : " pipelined");
      const std::string csv = d.file(std::to_string(sig) + (sequential ? "s" : "p") + ".csv");  // a fresh file each run
      std::vector<std::string> args{"-q", "track", seq, "--out", csv, "--method", "random", "--particles", "3000"};
      if (sequential) args.push_back("--sequential");
      test::RunningHandcap p(args, d.file("out"), d.file("err"));
      ASSERT_TRUE(p.started());
      // Rows reach the run's temporary file in 4 kB blocks: once one is there, tracking runs.
      ASSERT_TRUE(test::wait_until([&] { return test::partial_output_size(csv) > 0; }, 120)) << what;
      p.signal(sig);
      const int code = p.wait(60);
      ASSERT_NE(code, -1) << what << ": still running 60 s after the signal";
      EXPECT_EQ(code, 130) << what << "\n" << test::read_file(d.file("err"));
      expect_complete_prefix(csv, kFrames, what);
    }
  }
}

TEST(CliFaults, SigintAndSigtermDuringBenchExit130WithTheFiguresSoFar) {
  test::TempDir d;
  for (const int sig : {SIGINT, SIGTERM}) {
    const std::string what = strsignal(sig);
    const std::string err = d.file(std::to_string(sig) + ".err");  // a fresh file each run
    test::RunningHandcap p({"bench", "--frames", "100000", "--fps", "30", "--rendered", "10", "--json"}, d.file("out"),
                           err);
    ASSERT_TRUE(p.started());
    // The replay has started (and the handlers are in place long before).
    ASSERT_TRUE(test::wait_until([&] { return test::read_file(err).find("replaying") != std::string::npos; }, 120))
        << what;
    p.signal(sig);
    const int code = p.wait(60);
    ASSERT_NE(code, -1) << what << ": still running 60 s after the signal";
    EXPECT_EQ(code, 130) << what << "\n" << test::read_file(err);
    const auto j = nlohmann::json::parse(test::read_file(d.file("out")));
    EXPECT_LT(j.at("frames").get<long long>(), 100000) << what;
  }
}


// --param is checked while the command line is parsed: a bad one is a usage
// error (exit 2) naming the assignment, before any input is opened.
TEST(CliTrack, BadParamIsAUsageErrorNamingIt) {
  test::TempDir d;
  const std::string base = "track " + quoted(d.file("none")) + " --out " + quoted(d.file("a.csv")) + " --param ";
  std::string err;
  for (const std::string bad : {"particles=0", "no_such_parameter=1", "particles=abc", "particles", "sigma_e="}) {
    EXPECT_EQ(test::run_handcap(base + quoted(bad), nullptr, &err), exit_code::kUsage) << bad;
    EXPECT_NE(err.find("--param: " + bad + ": "), std::string::npos) << err;
  }
  EXPECT_NE(err.find("not a number"), std::string::npos) << err;
  // A good one passes the parser: the missing sequence is then an input error.
  EXPECT_EQ(test::run_handcap(base + "particles=60", nullptr, &err), exit_code::kInput) << err;
}

TEST(CliCompare, ParticlesSetTheManifoldMethodsCountAndMethodIsNotAnOption) {
  // compare runs all three samplers: --particles is the manifold method's
  // count (the baselines stay at the paper's 3000 and 5000), and --method,
  // which it would silently override, is refused.
  test::TempDir d;
  const std::string seq = make_sequence(d, 2);
  std::string out, err;
  ASSERT_EQ(test::run_handcap("compare " + quoted(seq) + " --json --no-refine --particles 12", &out, &err), 0) << err;
  const auto j = nlohmann::json::parse(out);
  ASSERT_EQ(j.size(), 3u);
  for (const auto& m : j) {
    const std::string name = m.at("method");
    const int expected = name == "manifold" ? 12 : name == "condensation" ? 3000 : 5000;
    EXPECT_EQ(m.at("particles").get<int>(), expected) << name;
    // The factorised manifold sampler draws that many per finger and sweep.
    const int samples = name == "manifold" ? kFingers * 12 * FilterParams{}.sweeps : expected;
    EXPECT_EQ(m.at("samples").get<int>(), samples) << name;
    EXPECT_EQ(m.at("accuracy").at("frames").get<int>(), 2) << name;
  }
  EXPECT_EQ(test::run_handcap("compare " + quoted(seq) + " --method random", nullptr, &err), exit_code::kUsage);
  EXPECT_NE(err.find("--method"), std::string::npos) << err;
}

TEST(CliCompare, EachMethodRunsWithoutAndWithTheRefinementAndNoRefineKeepsTheFirstThree) {
  // The table shows what the sampler and what the refinement contribute:
  // each of the three samplers without, then with the refinement; the
  // refined runs' joints differ from the unrefined ones (the flag reaches
  // the tracker). --no-refine runs the unrefined three alone, the same runs.
  test::TempDir d;
  const std::string seq = make_sequence(d, 3);
  auto run = [&](const std::string& extra, const std::string& out_dir) {
    std::string out, err;
    EXPECT_EQ(test::run_handcap("compare " + quoted(seq) + " --json --particles 12 --out-dir " + quoted(out_dir) + extra,
                                &out, &err),
              0)
        << err;
    return nlohmann::json::parse(out);
  };
  const std::string both = d.path() + "/both", none = d.path() + "/none";
  const auto all = run("", both);
  ASSERT_EQ(all.size(), 6u);
  const std::array<std::string, 3> methods = {"random", "condensation", "manifold"};
  for (size_t k = 0; k < 6; ++k) {
    EXPECT_EQ(all[k].at("method"), methods[k % 3]) << k;
    EXPECT_EQ(all[k].at("refined").get<bool>(), k >= 3) << k;
  }
  const auto off = run(" --no-refine", none);
  ASSERT_EQ(off.size(), 3u);
  for (const auto& m : off) EXPECT_FALSE(m.at("refined").get<bool>());
  auto joints = [](const std::string& csv) {
    std::vector<JointAngles> j;
    for (const auto& r : read_pose_csv(csv)) j.push_back(r.joints);
    return j;
  };
  for (const auto& m : methods) {
    EXPECT_NE(joints(both + "/" + m + ".csv"), joints(both + "/" + m + "-refined.csv")) << m;
    EXPECT_EQ(joints(both + "/" + m + ".csv"), joints(none + "/" + m + ".csv")) << m;
  }
}

TEST(CliLikelihoodCheck, TheTruthItselfIsNeverOffAndAFingerMovedFarScoresBelowIt) {
  // Known answers: the truth as the estimate leaves no finger off; with the
  // index finger curled 40 deg more in every frame it is off in every
  // frame, and on these clean frames the true finger scores higher.
  test::TempDir d;
  const std::string seq = make_sequence(d, 4, 640, 480);
  std::string out, err;
  ASSERT_EQ(test::run_handcap("likelihood-check " + quoted(seq) + " " + quoted(seq + "/truth.csv") + " --json", &out,
                              &err),
            0)
      << err;
  auto j = nlohmann::json::parse(out);
  EXPECT_EQ(j.at("frames").get<int>(), 4);
  for (const char* f : {"thumb", "index", "middle", "ring", "little"}) EXPECT_EQ(j.at(f).at("frames_off").get<int>(), 0) << f;
  auto rows = read_pose_csv(seq + "/truth.csv");
  for (auto& r : rows) {
    r.joints[joint_index(kIndex, kFlex1)] += 40.0;
    r.joints[joint_index(kIndex, kFlex2)] += 40.0;
  }
  const std::string moved = d.file("moved.csv");
  write_pose_csv(moved, rows);
  ASSERT_EQ(test::run_handcap("likelihood-check " + quoted(seq) + " " + quoted(moved) + " --json", &out, &err), 0) << err;
  j = nlohmann::json::parse(out);
  EXPECT_EQ(j.at("index").at("frames_off").get<int>(), 4);
  EXPECT_EQ(j.at("index").at("truth_scores_higher").get<int>(), 4);
  EXPECT_GT(j.at("index").at("median_margin_nats").get<double>(), 0.0);
  EXPECT_EQ(j.at("middle").at("frames_off").get<int>(), 0);
}

TEST(CliSpaceFit, APostureOnAFingerSegmentIsOnItAndTheSpaceReportsEveryApproximation) {
  // Every finger at its extended state (the open basis posture with DIP =
  // 2/3 PIP) lies on the factorised sampler's segments: no error there but
  // the CSV's rounding, while the PCA space (DIP = 0.234 PIP) loses some.
  test::TempDir d;
  const space::ConfigurationSpace& sp = space::default_space();
  ArticulationFilter f;
  FilterParams fp;
  f.configure(sp, default_hand_model(), fp, nullptr, nullptr);
  PoseRecord r;
  r.frame = 0;
  r.pose.tx = 320;
  r.pose.ty = 240;
  r.pose.s = 1;
  for (int finger = 0; finger < kFingers; ++finger)
    for (int k = 0; k < kJointsPerFinger; ++k)
      r.joints[joint_index(finger, k)] = f.finger_states(finger)[0][static_cast<size_t>(k)];
  const std::string csv = d.file("open.csv");
  write_pose_csv(csv, {r});
  std::string out, err;
  ASSERT_EQ(test::run_handcap("space-fit " + quoted(csv) + " --json", &out, &err), 0) << err;
  const auto j = nlohmann::json::parse(out);
  EXPECT_EQ(j.at("postures").get<int>(), 1);
  EXPECT_NEAR(j.at("finger").at("joints_mean_abs_deg").at("mean").get<double>(), 0.0, 1e-3);  // the CSV rounds the angles
  EXPECT_GT(j.at("recon").at("joints_mean_abs_deg").at("mean").get<double>(), 0.01);
  for (const char* k : {"recon", "manifold", "basis", "finger"})
    for (const char* q : {"index_pip", "middle_mcp", "ring_pip", "ring_abd"}) EXPECT_TRUE(j.at(k).contains(q)) << k << q;
  EXPECT_NE(test::run_handcap("space-fit", nullptr, &err), 0);
}

TEST(CliCompare, TwoRunsAtOnceKeepTheirFilesApartAndLeaveNoneBehind) {
  // Without --out-dir each run writes its pose files to a temporary folder
  // of its own and removes it (a shared fixed folder mixed the files of runs
  // at once: "expected 73 fields, got 50").
  test::TempDir d;
  const std::string seq = make_sequence(d, 6);
  const std::string tmp = d.file("tmp");
  std::filesystem::create_directories(tmp);
  std::vector<std::unique_ptr<test::RunningHandcap>> runs;
  {
    const test::ScopedEnv env("TMPDIR", tmp);
    for (int k = 0; k < 2; ++k)
      runs.push_back(std::make_unique<test::RunningHandcap>(
          std::vector<std::string>{"compare", seq, "--json", "--particles", "12", "--threads", "1"},
          d.file("out" + std::to_string(k)), d.file("err" + std::to_string(k))));
  }
  for (int k = 0; k < 2; ++k) {
    ASSERT_TRUE(runs[k]->started());
    EXPECT_EQ(runs[k]->wait(300), 0) << test::read_file(d.file("err" + std::to_string(k)));
    const auto j = nlohmann::json::parse(test::read_file(d.file("out" + std::to_string(k))));
    ASSERT_EQ(j.size(), 6u);
    for (const auto& m : j) EXPECT_EQ(m.at("accuracy").at("frames").get<int>(), 6) << m.at("method");
  }
  EXPECT_TRUE(std::filesystem::is_empty(tmp));
}

TEST(CliCompare, NoTemporaryFolderIsAnOutputErrorPointingToOutDir) {
  // Without --out-dir the pose files need a temporary folder; a TMPDIR that
  // does not exist is one line naming it (exit 5), not an internal error.
  test::TempDir d;
  const std::string seq = make_sequence(d, 2);
  std::optional<test::RunningHandcap> run;
  {
    const test::ScopedEnv env("TMPDIR", d.file("no-such-folder"));
    run.emplace(std::vector<std::string>{"compare", seq, "--particles", "12"}, d.file("out"), d.file("err"));
  }
  ASSERT_TRUE(run->started());
  const int code = run->wait(120);
  const std::string err = test::read_file(d.file("err"));
  EXPECT_EQ(code, exit_code::kOutput) << err;
  EXPECT_NE(err.find("TMPDIR"), std::string::npos) << err;
  EXPECT_NE(err.find("--out-dir"), std::string::npos) << err;
  EXPECT_EQ(std::count(err.begin(), err.end(), '\n'), 1) << err;
}

}  // namespace
}  // namespace handcap
