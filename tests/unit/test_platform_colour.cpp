// Colour mode (SourceOptions::layout = kRgb8) of the file and memory sources:
// dir: sequences of PNG, JPEG, PPM and BMP colour files give the stored RGB,
// the grey of each RGB frame equals the grey-mode frame (PNG/PNM/BMP; JPEG
// within a level), bad frames stay bad frames, file: video gives the encoded
// colours, and MemorySource keeps and replays RGB frames. The decoders' RGB
// targets are checked in test_platform_image.cpp, the cameras' in
// test_platform_v4l2.cpp and test_platform_libcamera.cpp.
#include <gtest/gtest.h>

#include <filesystem>

#include <fmt/format.h>
#include <opencv2/core.hpp>
#include <opencv2/imgproc.hpp>

#include "platform/image/image_codecs.hpp"
#include "platform/sources/bad_frame_reasons.hpp"
#include "platform/sources/image_list_source.hpp"
#include "platform/sources/memory_source.hpp"
#include "platform/video/video_io.hpp"
#include "tests/support/test_support.hpp"
#include "tests/unit/test_image_encoders.hpp"

using namespace handcap;
using namespace handcap::platform;

namespace {

constexpr int kW = 33, kH = 21;  // odd width: BMP rows carry padding

// Frame `i` (< 10) in BGR: every channel varies differently with x, y and i,
// smoothly (no wrap-around) so that JPEG keeps it within a few levels.
cv::Mat colour_frame(int i, int w = kW, int h = kH) {
  cv::Mat m(h, w, CV_8UC3);
  for (int y = 0; y < h; ++y)
    for (int x = 0; x < w; ++x)
      m.at<cv::Vec3b>(y, x) = cv::Vec3b(static_cast<uint8_t>(200 - 3 * x + i), static_cast<uint8_t>(30 + 5 * y + 2 * i),
                                        static_cast<uint8_t>(60 + 3 * x + 2 * y + 5 * i));
  return m;
}

cv::Mat to_rgb(const cv::Mat& bgr) {
  cv::Mat rgb;
  cv::cvtColor(bgr, rgb, cv::COLOR_BGR2RGB);
  return rgb;
}

// A frame buffer of `info` as a Mat header (grey or RGB).
cv::Mat as_mat(std::vector<uint8_t>& frame, const SourceInfo& info) {
  return cv::Mat(info.height, info.width, info.layout == FrameLayout::kRgb8 ? CV_8UC3 : CV_8UC1, frame.data());
}

int max_difference(const cv::Mat& a, const cv::Mat& b) {
  cv::Mat diff;
  cv::absdiff(a, b, diff);
  double worst = 0;
  cv::minMaxLoc(diff.reshape(1), nullptr, &worst);
  return static_cast<int>(worst);
}

cv::Mat grey_of_rgb(const cv::Mat& rgb) {
  cv::Mat grey(rgb.rows, rgb.cols, CV_8UC1);
  image::rgb_to_grey(rgb.data, rgb.cols, rgb.rows, grey.data);
  return grey;
}

// Every frame of a source as statuses, reasons and (good frames) copies.
struct Drained {
  SourceInfo info;
  std::vector<FrameStatus> statuses;
  std::vector<std::string> reasons;
  std::vector<cv::Mat> frames;  // one per status; empty Mat for bad frames
};

Drained drain(FrameSource& src) {
  Drained d;
  d.info = src.configure();
  src.start();
  std::vector<uint8_t> frame(d.info.frame_bytes());
  for (int i = 0; i < 1000; ++i) {
    FrameMeta meta;
    const FrameStatus s = src.read(frame.data(), meta);
    if (s == FrameStatus::kEndOfStream) break;
    d.statuses.push_back(s);
    d.reasons.emplace_back(meta.reason);
    d.frames.push_back(s == FrameStatus::kOk ? as_mat(frame, d.info).clone() : cv::Mat());
  }
  src.stop();
  return d;
}

SourceOptions rgb_options() {
  SourceOptions o;
  o.layout = FrameLayout::kRgb8;
  return o;
}

}  // namespace

TEST(PlatformColour, SourceInfoStatesTheLayoutAndTheFrameSize) {
  SourceInfo info;
  info.width = 640;
  info.height = 480;
  EXPECT_EQ(info.layout, FrameLayout::kGrey8);
  EXPECT_EQ(info.frame_bytes(), 640u * 480u);
  info.layout = FrameLayout::kRgb8;
  EXPECT_EQ(info.frame_bytes(), 3u * 640u * 480u);
  EXPECT_EQ(bytes_per_pixel(FrameLayout::kRgb8), 3);
  EXPECT_STREQ(to_string(FrameLayout::kRgb8), "rgb8");
  EXPECT_STREQ(to_string(FrameLayout::kGrey8), "grey8");
}

TEST(PlatformColour, DirSequencesGiveTheStoredRgbInEveryFormat) {
  for (const char* ext : {".png", ".ppm", ".bmp", ".jpg"}) {
    SCOPED_TRACE(ext);
    test::TempDir tmp;
    std::filesystem::create_directories(tmp.file("frames"));
    // Frames 0..3 in colour, frame 4 a grey file of the same size (replicated in RGB).
    for (int i = 0; i < 4; ++i)
      test::write_file(tmp.file(fmt::format("frames/{:04d}{}", i, ext)), test::encode_image(colour_frame(i), ext));
    cv::Mat grey_file;
    cv::cvtColor(colour_frame(9), grey_file, cv::COLOR_BGR2GRAY);
    test::write_file(tmp.file(fmt::format("frames/{:04d}{}", 4, ext)),
                     test::encode_image(grey_file, std::string(ext) == ".ppm" ? ".pgm" : ext));
    const std::string spec = "dir:" + tmp.file(std::string("frames/%04d") + ext);
    auto rgb_source = open_source(spec, rgb_options());
    const Drained rgb = drain(*rgb_source);
    auto grey_source = open_source(spec);
    const Drained grey = drain(*grey_source);
    EXPECT_EQ(rgb.info.layout, FrameLayout::kRgb8);
    EXPECT_EQ(rgb.info.frame_bytes(), 3u * kW * kH);
    EXPECT_EQ(grey.info.layout, FrameLayout::kGrey8);
    ASSERT_EQ(rgb.statuses, std::vector<FrameStatus>(5, FrameStatus::kOk));
    ASSERT_EQ(grey.statuses, rgb.statuses);
    const bool lossy = std::string(ext) == ".jpg";
    for (int i = 0; i < 5; ++i) {
      cv::Mat expected = i < 4 ? to_rgb(colour_frame(i)) : cv::Mat();
      if (i == 4) cv::cvtColor(grey_file, expected, cv::COLOR_GRAY2RGB);
      EXPECT_LE(max_difference(rgb.frames[i], expected), lossy ? 8 : 0) << "frame " << i;
      // The grey of the RGB frame is the grey-mode frame (JPEG: libjpeg's luma
      // plane against the grey of its RGB).
      EXPECT_LE(max_difference(grey_of_rgb(rgb.frames[i]), grey.frames[i]), lossy ? 1 : 0) << "frame " << i;
    }
    if (lossy) {
      // A grey JPEG is replicated by libjpeg: exactly the grey-mode frame in every channel.
      cv::Mat replicated;
      cv::cvtColor(grey.frames[4], replicated, cv::COLOR_GRAY2RGB);
      EXPECT_EQ(max_difference(rgb.frames[4], replicated), 0);
    }
  }
}

TEST(PlatformColour, BadFramesStayBadFramesInRgb) {
  test::TempDir tmp;
  const std::string png = test::encode_image(colour_frame(0), ".png");
  const std::string jpg = test::encode_image(colour_frame(1), ".jpg");
  test::write_file(tmp.file("0.png"), png);
  test::write_file(tmp.file("1.png"), png.substr(0, png.size() / 2));                     // truncated
  test::write_file(tmp.file("2.jpg"), jpg.substr(0, 40));                                  // cut in the header
  test::write_file(tmp.file("3.png"), test::encode_image(colour_frame(0, kW + 1), ".png"));  // other size
  test::write_file(tmp.file("4.ppm"), "P6\n33 21\n255\n" + std::string(100, '\x10'));        // short pixels
  test::write_file(tmp.file("5.png"), "not an image");
  test::write_file(tmp.file("7.bmp"), test::encode_image(colour_frame(7), ".bmp"));
  std::vector<std::string> paths;
  for (const char* name : {"0.png", "1.png", "2.jpg", "3.png", "4.ppm", "5.png", "6.png", "7.bmp"})
    paths.push_back(tmp.file(name));
  ImageListSource rgb_source(paths, 30.0, rgb_options());
  const Drained rgb = drain(rgb_source);
  ImageListSource grey_source(paths, 30.0);
  const Drained grey = drain(grey_source);
  std::vector<FrameStatus> expected(8, FrameStatus::kBadFrame);
  expected.front() = expected.back() = FrameStatus::kOk;
  ASSERT_EQ(rgb.statuses, expected);
  EXPECT_EQ(rgb.reasons, grey.reasons) << "the same reason in both layouts";
  EXPECT_EQ(rgb.reasons[1], reason::kTruncatedPng);
  EXPECT_EQ(rgb.reasons[3], reason::kOtherSize);
  EXPECT_EQ(rgb.reasons[6], reason::kMissingFile);
  EXPECT_EQ(max_difference(rgb.frames[0], to_rgb(colour_frame(0))), 0);
  EXPECT_EQ(max_difference(rgb.frames[7], to_rgb(colour_frame(7))), 0) << "the stream goes on after bad frames";
}

TEST(PlatformColour, VideoFileGivesTheEncodedColours) {
  test::TempDir tmp;
  const std::string path = tmp.file("clip.mp4");
  const int w = 96, h = 64, frames = 6;
  // Flat colours far from grey (B, G, R), different per frame.
  const auto colour = [](int i) { return cv::Scalar(200 - 10 * i, 120, 40 + 10 * i); };
  {
    auto writer = video::make_video_writer();
    std::string error;
    ASSERT_TRUE(writer->open(path, 30.0, w, h, error)) << "the video plug-in cannot write mp4v here: " << error;
    for (int i = 0; i < frames; ++i) {
      const cv::Mat bgr(h, w, CV_8UC3, colour(i));
      ASSERT_TRUE(writer->write_bgr(bgr.data, static_cast<std::ptrdiff_t>(bgr.step[0])));
    }
    ASSERT_TRUE(writer->close());
  }
  auto rgb_source = open_source("file:" + path, rgb_options());
  const Drained rgb = drain(*rgb_source);
  auto grey_source = open_source("file:" + path);
  const Drained grey = drain(*grey_source);
  EXPECT_EQ(rgb.info.layout, FrameLayout::kRgb8);
  EXPECT_EQ(rgb.info.frame_bytes(), 3u * w * h);
  ASSERT_EQ(rgb.statuses, std::vector<FrameStatus>(frames, FrameStatus::kOk));
  ASSERT_EQ(grey.statuses, rgb.statuses);
  for (int i = 0; i < frames; ++i) {
    const cv::Scalar mean = cv::mean(rgb.frames[i]);  // R, G, B
    const cv::Scalar bgr = colour(i);
    // mp4v's YUV 4:2:0 round trip moves flat colours by a few levels.
    EXPECT_NEAR(mean[0], bgr[2], 6) << "R of frame " << i;
    EXPECT_NEAR(mean[1], bgr[1], 6) << "G of frame " << i;
    EXPECT_NEAR(mean[2], bgr[0], 6) << "B of frame " << i;
    // The same decoded frame through cvtColor BGR2RGB and BGR2GRAY.
    EXPECT_LE(max_difference(grey_of_rgb(rgb.frames[i]), grey.frames[i]), 0) << "frame " << i;
  }
}

TEST(PlatformColour, MemorySourceKeepsAndReplaysRgbFrames) {
  MemorySource mem(kW, kH, 30.0, FrameLayout::kRgb8);
  const cv::Mat f0 = to_rgb(colour_frame(0)), f2 = to_rgb(colour_frame(2));
  mem.add_frame(f0.data);
  mem.add_bad_frame(reason::kCorruptData);
  mem.add_frame(f2.data);
  const Drained d = drain(mem);
  EXPECT_EQ(d.info.layout, FrameLayout::kRgb8);
  ASSERT_EQ(d.statuses, (std::vector<FrameStatus>{FrameStatus::kOk, FrameStatus::kBadFrame, FrameStatus::kOk}));
  EXPECT_EQ(max_difference(d.frames[0], f0), 0);
  EXPECT_EQ(max_difference(d.frames[2], f2), 0);

  // preload() keeps the source's layout.
  test::TempDir tmp;
  std::vector<std::string> paths;
  for (int i = 0; i < 3; ++i) {
    paths.push_back(tmp.file(fmt::format("{}.png", i)));
    test::write_file(paths.back(), test::encode_image(colour_frame(i), ".png"));
  }
  ImageListSource files(paths, 30.0, rgb_options());
  auto preloaded = MemorySource::preload(files);
  EXPECT_EQ(preloaded->layout(), FrameLayout::kRgb8);
  const Drained replay = drain(*preloaded);
  EXPECT_EQ(replay.info.frame_bytes(), 3u * kW * kH);
  ASSERT_EQ(replay.frames.size(), 3u);
  for (int i = 0; i < 3; ++i) EXPECT_EQ(max_difference(replay.frames[i], to_rgb(colour_frame(i))), 0) << i;
}
