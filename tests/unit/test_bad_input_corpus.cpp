// The bad-input corpus (tests/data/bad/, listed in tests/data/bad/cases.tsv):
// malformed hand.json, sequence.json, pose CSV and 2-D keypoint files must
// each be refused with one line naming the file and the reason, by the readers
// and by the program (`handcap track`, `handcap eval --labels`: exit code 3);
// bad frames must each give kBadFrame with their reason
// from the sequence source while the stream goes on, and `handcap track` must
// write a row for every frame of a sequence with bad frames in it. Also checks
// that the fuzz seed corpora (tests/fuzz/corpus/) hold valid inputs.
#include <gtest/gtest.h>

#include <algorithm>
#include <filesystem>
#include <fstream>
#include <functional>
#include <map>
#include <set>
#include <sstream>

#include <fmt/format.h>
#include <opencv2/core.hpp>

#include "engine/io/format_error.hpp"
#include "engine/io/hand_json.hpp"
#include "engine/io/keypoint_csv.hpp"
#include "engine/io/pose_csv.hpp"
#include "engine/io/sequence_json.hpp"
#include "engine/model/hand_model.hpp"
#include "engine/synth/synth.hpp"
#include "platform/errors.hpp"
#include "platform/sources/bad_frame_reasons.hpp"
#include "platform/image/image_codecs.hpp"
#include "platform/sources/image_decoder.hpp"
#include "platform/sources/image_header.hpp"
#include "platform/sources/image_list_source.hpp"
#include "tests/support/test_support.hpp"
#include "tests/unit/test_image_encoders.hpp"

using namespace handcap;
namespace fs = std::filesystem;

namespace {

const std::string kCorpus = std::string(HANDCAP_SOURCE_DIR) + "/tests/data/bad";
const std::string kFuzzSeeds = std::string(HANDCAP_SOURCE_DIR) + "/tests/fuzz/corpus";
constexpr int kW = 32, kH = 24;  // the frame size of the stream the frame cases meet

struct Case {
  std::string kind;      // hand_json, sequence_json, pose_csv, keypoint_csv, frames
  std::string path;      // absolute
  std::string relative;  // as listed
  std::string expected;  // message fragment (readers) or the exact reason (frames)
};

// cases.tsv: "<kind>/<file>\t<expected>" per line; '#' starts a comment line.
std::vector<Case> load_cases() {
  std::ifstream in(kCorpus + "/cases.tsv");
  EXPECT_TRUE(in.good()) << kCorpus << "/cases.tsv";
  std::vector<Case> cases;
  std::string line;
  while (std::getline(in, line)) {
    if (line.empty() || line[0] == '#') continue;
    const size_t tab = line.find('\t');
    EXPECT_NE(tab, std::string::npos) << "cases.tsv: no tab in: " << line;
    if (tab == std::string::npos) continue;
    Case c;
    c.relative = line.substr(0, tab);
    c.expected = line.substr(tab + 1);
    c.kind = c.relative.substr(0, c.relative.find('/'));
    c.path = kCorpus + "/" + c.relative;
    cases.push_back(std::move(c));
  }
  return cases;
}

std::vector<Case> cases_of(const std::string& kind) {
  std::vector<Case> out;
  for (auto& c : load_cases())
    if (c.kind == kind) out.push_back(c);
  return out;
}

// One line naming the file: "<file>: <where>: <reason>", no control byte.
void expect_one_line_naming(const std::string& what, const std::string& file, const std::string& fragment,
                            const std::string& name) {
  EXPECT_EQ(what.rfind(file + ": ", 0), 0u) << name << ": does not start with the file: " << what;
  EXPECT_NE(what.find(fragment), std::string::npos) << name << ": expected \"" << fragment << "\" in: " << what;
  EXPECT_LT(what.size(), 1024u) << name;
  EXPECT_TRUE(std::none_of(what.begin(), what.end(), [](char c) { return static_cast<unsigned char>(c) < 0x20; }))
      << name << ": not one line: " << what;
}

template <typename Read>
void expect_reader_refuses(const Case& c, Read read) {
  try {
    read(c.path);
    ADD_FAILURE() << c.relative << ": accepted";
  } catch (const FormatError& e) {
    expect_one_line_naming(e.what(), c.path, c.expected, c.relative);
  } catch (const std::exception& e) {
    ADD_FAILURE() << c.relative << ": not a FormatError: " << e.what();
  }
}

std::string grey_png(int seed) {
  cv::Mat m(kH, kW, CV_8UC1);
  for (int y = 0; y < kH; ++y)
    for (int x = 0; x < kW; ++x) m.at<uint8_t>(y, x) = static_cast<uint8_t>(x * 5 + y * 3 + seed * 17);
  return test::encode_image(m, ".png");
}

std::vector<std::string> files_in(const std::string& dir) {
  std::vector<std::string> names;
  for (const auto& e : fs::directory_iterator(dir))
    if (e.is_regular_file()) names.push_back(e.path().filename().string());
  std::sort(names.begin(), names.end());
  return names;
}

}  // namespace

TEST(BadInputCorpus, ListsEveryFileAndHasEveryKind) {
  const std::vector<Case> cases = load_cases();
  EXPECT_GE(cases.size(), 20u);
  std::map<std::string, int> per_kind;
  std::set<std::string> listed;
  for (const auto& c : cases) {
    ++per_kind[c.kind];
    EXPECT_TRUE(listed.insert(c.relative).second) << "listed twice: " << c.relative;
    EXPECT_FALSE(c.expected.empty()) << c.relative;
    // Only the "missing file" cases are absent on purpose.
    EXPECT_EQ(fs::exists(c.path), c.expected != platform::reason::kMissingFile) << c.relative;
  }
  for (const char* kind : {"hand_json", "sequence_json", "pose_csv", "keypoint_csv", "frames"}) {
    EXPECT_GE(per_kind[kind], 5) << kind;
    for (const auto& name : files_in(kCorpus + "/" + kind))
      EXPECT_TRUE(listed.count(std::string(kind) + "/" + name)) << "not in cases.tsv: " << kind << "/" << name;
  }
}

TEST(BadInputCorpus, HandJsonReaderRefusesEveryCase) {
  for (const auto& c : cases_of("hand_json")) expect_reader_refuses(c, [](const std::string& p) { read_hand_json(p); });
}

TEST(BadInputCorpus, SequenceJsonReaderRefusesEveryCase) {
  for (const auto& c : cases_of("sequence_json"))
    expect_reader_refuses(c, [](const std::string& p) { read_sequence_json(p); });
}

TEST(BadInputCorpus, PoseCsvReaderRefusesEveryCase) {
  for (const auto& c : cases_of("pose_csv")) expect_reader_refuses(c, [](const std::string& p) { read_pose_csv(p); });
}

TEST(BadInputCorpus, KeypointCsvReaderRefusesEveryCase) {
  for (const auto& c : cases_of("keypoint_csv"))
    expect_reader_refuses(c, [](const std::string& p) { read_keypoint_csv(p); });
}

TEST(BadInputCorpus, SequenceSourceReportsEveryBadFrameAndGoesOn) {
  // One stream: good, case 0, good, case 1, ..., good (the image list
  // open_track_input builds from sequence.json).
  test::TempDir tmp;
  const std::vector<Case> cases = cases_of("frames");
  ASSERT_GE(cases.size(), 10u);
  std::vector<std::string> paths;
  for (size_t i = 0; i <= cases.size(); ++i) {
    paths.push_back(tmp.file(fmt::format("good{:03d}.png", i)));
    test::write_file(paths.back(), grey_png(static_cast<int>(i)));
    if (i < cases.size()) paths.push_back(cases[i].path);
  }
  platform::ImageListSource src(paths, 30);
  const platform::SourceInfo info = src.configure();
  ASSERT_EQ(info.width, kW);
  ASSERT_EQ(info.height, kH);
  EXPECT_EQ(info.frame_count, static_cast<long long>(paths.size()));
  src.start();
  std::vector<uint8_t> frame(static_cast<size_t>(kW) * kH);
  for (size_t i = 0; i <= cases.size(); ++i) {
    platform::FrameMeta meta;
    ASSERT_EQ(src.read(frame.data(), meta), platform::FrameStatus::kOk)
        << "good frame after " << (i ? cases[i - 1].relative : "start") << ": " << meta.reason;
    if (i == cases.size()) break;
    const Case& c = cases[i];
    EXPECT_EQ(src.read(frame.data(), meta), platform::FrameStatus::kBadFrame) << c.relative;
    EXPECT_EQ(meta.status, platform::FrameStatus::kBadFrame) << c.relative;
    EXPECT_EQ(meta.index, static_cast<long long>(2 * i + 1)) << c.relative;
    EXPECT_STREQ(meta.reason, c.expected.c_str()) << c.relative;
  }
  platform::FrameMeta meta;
  EXPECT_EQ(src.read(frame.data(), meta), platform::FrameStatus::kEndOfStream);
}

TEST(BadInputCorpus, AbsurdHeadersAreRefusedBeforeAnyAllocation) {
  // The header probe alone refuses them: no frame buffer, no decoder.
  for (const auto& c : cases_of("frames")) {
    if (c.expected != platform::reason::kAbsurdDimensions) continue;
    const std::string bytes = test::read_file(c.path);
    platform::ImageHeader h;
    EXPECT_STREQ(platform::probe_image_header(reinterpret_cast<const uint8_t*>(bytes.data()), bytes.size(), h),
                 platform::reason::kAbsurdDimensions)
        << c.relative;
    EXPECT_EQ(h.width, 0) << c.relative;
  }
}

TEST(BadInputCorpus, FuzzSeedCorporaHoldValidInputs) {
  // Seeds are valid examples; regress-* files are inputs that once were
  // findings and must now be refused cleanly.
  auto regression = [](const std::string& name) { return name.rfind("regress-", 0) == 0; };
  struct Reader {
    const char* dir;
    std::function<void(const std::string&)> read;
  };
  const std::vector<Reader> readers = {
      {"hand_json", [](const std::string& p) { read_hand_json(p); }},
      {"sequence_json", [](const std::string& p) { read_sequence_json(p); }},
      {"pose_csv", [](const std::string& p) { read_pose_csv(p); }},
      {"keypoint_csv", [](const std::string& p) { read_keypoint_csv(p); }},
  };
  for (const auto& r : readers) {
    const auto names = files_in(kFuzzSeeds + "/" + r.dir);
    EXPECT_GE(names.size(), 3u) << r.dir;
    for (const auto& name : names) {
      const std::string path = kFuzzSeeds + "/" + r.dir + "/" + name;
      if (regression(name)) {
        EXPECT_THROW(r.read(path), FormatError) << path;
      } else {
        EXPECT_NO_THROW(r.read(path)) << path;
      }
    }
  }
  const auto images = files_in(kFuzzSeeds + "/grey_decoder");
  EXPECT_GE(images.size(), 10u);
  for (const auto& name : images) {
    const std::string bytes = test::read_file(kFuzzSeeds + "/grey_decoder/" + name);
    const auto* data = reinterpret_cast<const uint8_t*>(bytes.data());
    platform::ImageHeader h;
    const char* why = platform::probe_image_header(data, bytes.size(), h);
    if (regression(name)) continue;  // replayed by the fuzz target; here only the valid ones
    ASSERT_EQ(why, nullptr) << name;
    platform::GreyFrameDecoder decoder;
    decoder.configure(h.width, h.height, false);
    std::vector<uint8_t> frame(static_cast<size_t>(h.width) * h.height);
    const char* reason = nullptr;
    EXPECT_EQ(decoder.decode_memory(data, bytes.size(), frame.data(), reason), platform::FrameStatus::kOk)
        << name << ": " << reason;
    // The same seed as an RGB frame (colour mode); but for JPEG (luma plane
    // against libjpeg's RGB) its grey is the grey frame.
    platform::GreyFrameDecoder rgb_decoder;
    rgb_decoder.configure(h.width, h.height, false, platform::FrameLayout::kRgb8);
    std::vector<uint8_t> rgb(3 * frame.size()), grey_of_rgb(frame.size());
    EXPECT_EQ(rgb_decoder.decode_memory(data, bytes.size(), rgb.data(), reason), platform::FrameStatus::kOk)
        << name << " as RGB: " << reason;
    platform::image::rgb_to_grey(rgb.data(), h.width, h.height, grey_of_rgb.data());
    if (platform::image::detect_format(data, bytes.size()) != platform::image::ImageFormat::kJpeg) {
      EXPECT_EQ(grey_of_rgb, frame) << name << ": the grey of the RGB frame differs from the grey frame";
    }
  }
}

namespace {

// A small synthetic sequence folder to run the program on.
void write_sequence(const std::string& dir, int frames) {
  synth::SynthOptions o;
  o.motion.frames = frames;
  o.motion.seed = 11;
  o.motion.width = 160;
  o.motion.height = 120;
  synth::write_sequence(dir, default_hand_model(), o);
}

int count_lines(const std::string& s) { return static_cast<int>(std::count(s.begin(), s.end(), '\n')); }

}  // namespace

TEST(BadInputCorpus, TrackWritesARowForEveryFrameAndAStatusForTheBadOnes) {
  test::TempDir seq;
  constexpr int kFrames = 8;
  write_sequence(seq.path(), kFrames);
  const SequenceSpec spec = read_sequence_json(seq.path());
  // Frame 2: zero bytes; frame 4: cut in half; frame 5: missing.
  test::write_file(spec.frame_path(2), "");
  const std::string png = test::read_file(spec.frame_path(4));
  test::write_file(spec.frame_path(4), png.substr(0, png.size() / 2));
  fs::remove(spec.frame_path(5));
  const std::string out = seq.file("est.csv");
  std::string err;
  ASSERT_EQ(test::run_handcap("-q track '" + seq.path() + "' --out '" + out + "'", nullptr, &err), exit_code::kOk)
      << err;
  const std::vector<PoseRecord> rows = read_pose_csv(out);
  ASSERT_EQ(rows.size(), static_cast<size_t>(kFrames));
  for (int i = 0; i < kFrames; ++i) {
    EXPECT_EQ(rows[i].frame, i);
    const bool bad = i == 2 || i == 4 || i == 5;
    if (bad) {
      EXPECT_EQ(rows[i].status, "bad_frame") << "frame " << i;
    } else {
      EXPECT_NE(rows[i].status, "bad_frame") << "frame " << i;
    }
  }
}

TEST(BadInputCorpus, ProgramExitsWithCodeThreeAndOneLineForEveryMalformedFile) {
  test::TempDir seq;
  write_sequence(seq.path(), 2);
  auto expect_refused = [&](const std::string& command, const Case& c, const std::string& file) {
    std::string err;
    const int code = test::run_handcap(command, nullptr, &err);
    EXPECT_EQ(code, exit_code::kInput) << c.relative << ": " << err;
    EXPECT_EQ(count_lines(err), 1) << c.relative << ": " << err;
    const std::string prefix = "error: ";
    EXPECT_EQ(err.rfind(prefix, 0), 0u) << c.relative << ": " << err;
    if (err.size() > prefix.size() && err.back() == '\n')
      expect_one_line_naming(err.substr(prefix.size(), err.size() - prefix.size() - 1), file, c.expected, c.relative);
  };
  auto run = [&](const std::string& args, const Case& c, const std::string& file) {
    expect_refused("-q track " + args + " --out '" + seq.file("out.csv") + "'", c, file);
  };
  for (const auto& c : cases_of("hand_json")) run("'" + seq.path() + "' --hand '" + c.path + "'", c, c.path);
  for (const auto& c : cases_of("pose_csv")) run("'" + seq.path() + "' --init '" + c.path + "'", c, c.path);
  for (const auto& c : cases_of("sequence_json")) {
    // A sequence folder whose sequence.json is the case.
    test::TempDir dir;
    fs::copy_file(c.path, dir.file("sequence.json"));
    run("'" + dir.path() + "'", c, dir.file("sequence.json"));
  }
  // `handcap eval --labels`: the case as the labels, and as the estimate.
  const std::string good = seq.file("good_keypoints.csv");
  test::write_file(good, "frame,kp,u,v\n0,4,10,20\n");
  auto run_eval = [&](const std::string& labels, const std::string& est, const Case& c) {
    expect_refused("-q eval --labels '" + labels + "' '" + est + "'", c, c.path);
  };
  for (const auto& c : cases_of("keypoint_csv")) {
    run_eval(c.path, good, c);
    // As an estimate a file is told apart by its header; one without frame,kp,u,v is read as a pose CSV.
    if (has_keypoint_csv_header(test::read_file(c.path))) run_eval(good, c.path, c);
  }
  // Pose CSV estimates: the keypoint-column cases and one other (the reader is the one track uses above).
  for (const auto& c : cases_of("pose_csv"))
    if (c.relative.find("keypoint") != std::string::npos || c.relative == "pose_csv/non_number.csv")
      run_eval(good, c.path, c);
}
