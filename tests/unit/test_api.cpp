// The public API (include/handcap/handcap.hpp) through libhandcap.so, as a
// program linking the installed package uses it. tests/install builds such a
// program from outside and compares it with `handcap track`.
#include <gtest/gtest.h>

#include <cstring>
#include <vector>

#include "handcap/handcap.hpp"
#include "tests/support/test_support.hpp"

namespace {

using handcap::Error;
using handcap::HandResult;
using handcap::HandStatus;
using handcap::PixelFormat;
using handcap::ReadStatus;

handcap::TrackerSettings small_settings() {
  handcap::TrackerSettings s;
  s.width = 64;
  s.height = 48;
  s.keypoints = handcap::Keypoints::kOff;
  return s;
}

Error::Kind configure_error(const handcap::TrackerSettings& s) {
  handcap::Tracker t;
  try {
    t.configure(s);
  } catch (const Error& e) {
    EXPECT_NE(std::strlen(e.what()), 0u);
    EXPECT_EQ(std::strchr(e.what(), '\n'), nullptr) << e.what();
    EXPECT_FALSE(t.configured());
    return e.kind();
  }
  ADD_FAILURE() << "configure() accepted the settings";
  return Error::Kind::kInternal;
}

// Every frame of `input` through Source and Tracker, rows as the CSV's text
// would hold them compared field by field.
std::vector<HandResult> track_all(const std::string& input, PixelFormat format, int threads) {
  handcap::Source source;
  source.open(input, format);
  handcap::TrackerSettings s = source.tracker_settings();
  s.threads = threads;
  handcap::Tracker tracker;
  tracker.configure(s);
  std::vector<HandResult> out;
  handcap::Frame frame;
  HandResult r;
  for (ReadStatus st; (st = source.read(frame)) != ReadStatus::kEnd;) {
    EXPECT_EQ(st, ReadStatus::kFrame);
    EXPECT_TRUE(tracker.process(frame, r));
    out.push_back(r);
  }
  return out;
}

void expect_same(const std::vector<HandResult>& a, const std::vector<HandResult>& b) {
  ASSERT_EQ(a.size(), b.size());
  for (size_t i = 0; i < a.size(); ++i) {
    SCOPED_TRACE(i);
    EXPECT_EQ(a[i].frame, b[i].frame);
    EXPECT_EQ(a[i].status, b[i].status);
    EXPECT_EQ(a[i].pose.tx, b[i].pose.tx);
    EXPECT_EQ(a[i].pose.s, b[i].pose.s);
    EXPECT_EQ(a[i].pose.qw, b[i].pose.qw);
    EXPECT_EQ(a[i].joints_deg, b[i].joints_deg);
    EXPECT_EQ(a[i].keypoints_px, b[i].keypoints_px);
  }
}

}  // namespace

TEST(Api, ConfigureRefusesEveryBadSettingWithTheInputExitCode) {
  handcap::TrackerSettings s = small_settings();
  s.width = 8;
  EXPECT_EQ(configure_error(s), Error::Kind::kInput);
  s = small_settings();
  s.height = 9000;
  EXPECT_EQ(configure_error(s), Error::Kind::kInput);
  s = small_settings();
  s.method = "gradient";
  EXPECT_EQ(configure_error(s), Error::Kind::kInput);
  s = small_settings();
  s.threads = 0;
  EXPECT_EQ(configure_error(s), Error::Kind::kInput);
  s = small_settings();
  s.iterations = 9;
  EXPECT_EQ(configure_error(s), Error::Kind::kInput);
  s = small_settings();
  s.params = {"no_such_param=1"};
  EXPECT_EQ(configure_error(s), Error::Kind::kInput);
  s = small_settings();
  s.keypoints = static_cast<handcap::Keypoints>(7);
  EXPECT_EQ(configure_error(s), Error::Kind::kInput);
  s = small_settings();
  s.hand_model = "/nonexistent/hand.json";
  EXPECT_EQ(configure_error(s), Error::Kind::kInput);
  s = small_settings();
  s.has_start = true;
  s.start_pose.tx = 1e9;  // the hand far out of view
  EXPECT_EQ(configure_error(s), Error::Kind::kInput);
  EXPECT_EQ(Error(Error::Kind::kInput, "x").exit_code(), 3);
  EXPECT_EQ(Error(Error::Kind::kDevice, "x").exit_code(), 4);
  EXPECT_EQ(Error(Error::Kind::kOutput, "x").exit_code(), 5);
}

TEST(Api, AFrameThatDoesNotMatchTheConfigurationIsABadFrame) {
  handcap::Tracker tracker;
  HandResult r;
  std::vector<uint8_t> grey(64 * 48, 40), rgb(64 * 48 * 3, 40);
  // Before configure(): refused, not a crash.
  EXPECT_FALSE(tracker.process({grey.data(), 64, 48, 64, PixelFormat::kGrey8}, 3, r));
  EXPECT_EQ(r.status, HandStatus::kBadFrame);
  EXPECT_EQ(r.frame, 3u);

  tracker.configure(small_settings());
  EXPECT_TRUE(tracker.process({grey.data(), 64, 48, 64, PixelFormat::kGrey8}, 0, r));
  EXPECT_NE(r.status, HandStatus::kBadFrame);
  EXPECT_TRUE(tracker.process({rgb.data(), 64, 48, 64 * 3, PixelFormat::kRgb8}, 1, r));
  EXPECT_NE(r.status, HandStatus::kBadFrame);
  const std::pair<handcap::ImageView, const char*> bad[] = {
      {{grey.data(), 32, 48, 64, PixelFormat::kGrey8}, "narrower"},
      {{grey.data(), 64, 47, 64, PixelFormat::kGrey8}, "shorter"},
      {{nullptr, 64, 48, 64, PixelFormat::kGrey8}, "no pixels"},
      {{grey.data(), 64, 48, 63, PixelFormat::kGrey8}, "short stride"},
      {{rgb.data(), 64, 48, 64 * 2, PixelFormat::kRgb8}, "short RGB stride"},
      {{grey.data(), 64, 48, 64, static_cast<PixelFormat>(9)}, "unknown format"},
  };
  for (const auto& [view, what] : bad) {
    EXPECT_FALSE(tracker.process(view, 7, r)) << what;
    EXPECT_EQ(r.status, HandStatus::kBadFrame) << what;
    EXPECT_EQ(r.frame, 7u) << what;
  }
  // The networks see colour: with keypoints on, a grey frame is refused.
  handcap::TrackerSettings colour = small_settings();
  colour.keypoints = handcap::Keypoints::kOn;
  tracker.configure(colour);
  EXPECT_FALSE(tracker.process({grey.data(), 64, 48, 64, PixelFormat::kGrey8}, 0, r));
  EXPECT_EQ(r.status, HandStatus::kBadFrame);
}

TEST(Api, TracksASequenceAlikeWhateverTheFormatStrideAndThreads) {
  handcap::test::TempDir dir;
  const std::string seq = handcap::test::make_sequence(dir, 6, 160, 120);
  const std::vector<HandResult> grey = track_all(seq, PixelFormat::kGrey8, 2);
  ASSERT_EQ(grey.size(), 6u);
  int ok = 0;
  for (const HandResult& r : grey) ok += r.status == HandStatus::kOk;
  EXPECT_GE(ok, 5);
  EXPECT_GT(grey.back().pose.s, 0.0);
  EXPECT_NEAR(grey.back().pose.qw * grey.back().pose.qw + grey.back().pose.qx * grey.back().pose.qx +
                  grey.back().pose.qy * grey.back().pose.qy + grey.back().pose.qz * grey.back().pose.qz,
              1.0, 1e-9);
  expect_same(grey, track_all(seq, PixelFormat::kRgb8, 2));
  expect_same(grey, track_all(seq, PixelFormat::kGrey8, 1));
  expect_same(grey, track_all(seq, PixelFormat::kGrey8, 3));

  // The same frames pushed by the caller from a padded buffer, after a restart.
  handcap::Source source;
  source.open(seq, PixelFormat::kGrey8);
  EXPECT_EQ(source.width(), 160);
  EXPECT_EQ(source.frame_count(), 6);
  handcap::Tracker tracker;
  tracker.configure(source.tracker_settings());
  std::vector<uint8_t> padded(200 * 120);
  handcap::Frame frame;
  HandResult r;
  std::vector<HandResult> pushed;
  for (int pass = 0; pass < 2; ++pass) {
    pushed.clear();
    source.open(seq, PixelFormat::kGrey8);
    tracker.restart();
    while (source.read(frame) == ReadStatus::kFrame) {
      for (int y = 0; y < 120; ++y) std::memcpy(&padded[y * 200], frame.image.data + y * frame.image.stride, 160);
      ASSERT_TRUE(tracker.process({padded.data(), 160, 120, 200, PixelFormat::kGrey8}, frame.index, r));
      pushed.push_back(r);
    }
  }
  expect_same(grey, pushed);
  EXPECT_STREQ(handcap::to_string(HandStatus::kPoseFailed), "pose_failed");
  EXPECT_STREQ(handcap::joint_name(0), "thumb_cmc_flex");
  EXPECT_EQ(handcap::joint_name(20), nullptr);
  EXPECT_STREQ(handcap::version(), HANDCAP_VERSION_STRING);
}

TEST(Api, OpeningAMissingInputIsAnInputError) {
  handcap::Source source;
  try {
    source.open("/nonexistent/seq", PixelFormat::kRgb8);
    ADD_FAILURE() << "opened";
  } catch (const Error& e) {
    EXPECT_EQ(e.kind(), Error::Kind::kInput) << e.what();
  }
  EXPECT_FALSE(source.is_open());
  handcap::Frame frame;
  EXPECT_EQ(source.read(frame), ReadStatus::kEnd);
  EXPECT_THROW(source.tracker_settings(), Error);
}
