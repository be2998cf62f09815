// File and memory sources: dir: (printf pattern, glob, folder), explicit image
// lists, file: video through the video plug-in, MemorySource, open_source
// errors, and the monotonic clock helpers.
#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <filesystem>
#include <functional>
#include <thread>

#include <fmt/format.h>
#include <opencv2/core.hpp>

#include "platform/clock/monotonic_clock.hpp"
#include "platform/errors.hpp"
#include "platform/image/image_files.hpp"
#include "platform/sources/bad_frame_reasons.hpp"
#include "platform/sources/image_list_source.hpp"
#include "platform/sources/memory_source.hpp"
#include "platform/sources/video_file_source.hpp"
#include "platform/video/video_io.hpp"
#include "tests/support/test_support.hpp"
#include "tests/unit/test_platform_alloc.hpp"

using namespace handcap;
using namespace handcap::platform;

namespace {

constexpr int kW = 32, kH = 24;

// Frame `i` of a test sequence: a gradient shifted by i, so frames differ.
cv::Mat test_frame(int i, int w = kW, int h = kH) {
  cv::Mat m(h, w, CV_8UC1);
  for (int y = 0; y < h; ++y)
    for (int x = 0; x < w; ++x) m.at<uint8_t>(y, x) = static_cast<uint8_t>(x * 4 + y * 2 + i * 9);
  return m;
}

void write_png(const std::string& path, const cv::Mat& image) { platform::image::write_png_file(path, image); }

bool same(const std::vector<uint8_t>& frame, const cv::Mat& expected) {
  return std::equal(frame.begin(), frame.end(), expected.data);
}

// Reads the whole stream; returns the statuses, fills `frames` with the good ones.
std::vector<FrameStatus> drain(FrameSource& src, const SourceInfo& info, std::vector<std::vector<uint8_t>>* frames,
                               int limit = 1000) {
  std::vector<FrameStatus> statuses;
  std::vector<uint8_t> frame(static_cast<size_t>(info.width) * info.height);
  for (int i = 0; i < limit; ++i) {
    FrameMeta meta;
    const FrameStatus s = src.read(frame.data(), meta);
    if (s == FrameStatus::kEndOfStream) break;
    statuses.push_back(s);
    if (s == FrameStatus::kOk && frames) frames->push_back(frame);
  }
  return statuses;
}

std::string input_error(const std::function<void()>& f) {
  try {
    f();
  } catch (const InputError& e) {
    return e.what();
  }
  return "(no InputError)";
}

}  // namespace

TEST(PlatformSources, DirPatternReadsThePngSequenceInOrderThenEnds) {
  test::TempDir tmp;
  std::filesystem::create_directories(tmp.file("frames"));
  for (int i = 0; i < 5; ++i) write_png(tmp.file("frames/" + fmt::format("{:06d}", i) + ".png"), test_frame(i));
  SourceOptions o;
  o.fps = 25;
  auto src = open_source("dir:" + tmp.file("frames/%06d.png"), o);
  const SourceInfo info = src->configure();
  EXPECT_EQ(info.width, kW);
  EXPECT_EQ(info.height, kH);
  EXPECT_EQ(info.frame_count, 5);
  EXPECT_DOUBLE_EQ(info.fps, 25);
  EXPECT_FALSE(info.live);
  src->start();
  std::vector<uint8_t> frame(kW * kH);
  for (int i = 0; i < 5; ++i) {
    FrameMeta meta;
    ASSERT_EQ(src->read(frame.data(), meta), FrameStatus::kOk) << meta.reason;
    EXPECT_EQ(meta.index, i);
    EXPECT_TRUE(same(frame, test_frame(i))) << "frame " << i;
  }
  FrameMeta meta;
  EXPECT_EQ(src->read(frame.data(), meta), FrameStatus::kEndOfStream);
  EXPECT_EQ(src->read(frame.data(), meta), FrameStatus::kEndOfStream);
}

TEST(PlatformSources, DirPatternStopsAtTheFirstMissingIndexAndMayStartAtOne) {
  test::TempDir tmp;
  for (int i : {0, 1, 2, 4}) write_png(tmp.file(fmt::format("f{}.png", i)), test_frame(i));
  EXPECT_EQ(expand_frame_spec(tmp.file("f%d.png")).size(), 3u);
  test::TempDir ffmpeg_style;
  for (int i = 1; i <= 3; ++i) write_png(ffmpeg_style.file(fmt::format("{:04d}.png", i)), test_frame(i));
  const auto paths = expand_frame_spec(ffmpeg_style.file("%04d.png"));
  ASSERT_EQ(paths.size(), 3u);
  EXPECT_EQ(paths.front(), ffmpeg_style.file("0001.png"));
}

TEST(PlatformSources, DirGlobAndFolderAreSortedByName) {
  test::TempDir tmp;
  write_png(tmp.file("b.png"), test_frame(1));
  write_png(tmp.file("a.png"), test_frame(0));
  write_png(tmp.file("c.png"), test_frame(2));
  test::write_file(tmp.file("notes.txt"), "not a frame");
  for (const std::string& spec : {"dir:" + tmp.file("*.png"), "dir:" + tmp.path()}) {
    auto src = open_source(spec);
    const SourceInfo info = src->configure();
    EXPECT_EQ(info.frame_count, 3) << spec;
    src->start();
    std::vector<std::vector<uint8_t>> frames;
    const auto statuses = drain(*src, info, &frames);
    ASSERT_EQ(frames.size(), 3u) << spec;
    for (int i = 0; i < 3; ++i) EXPECT_TRUE(same(frames[i], test_frame(i))) << spec << " frame " << i;
  }
}

TEST(PlatformSources, DirSpecErrorsNameTheSpecAndTheReason) {
  test::TempDir tmp;
  EXPECT_NE(input_error([] { open_source("dir:"); }).find("expected dir:PATTERN"), std::string::npos);
  const std::string missing = input_error([&] { open_source("dir:" + tmp.file("%06d.png")); });
  EXPECT_NE(missing.find("dir:" + tmp.file("%06d.png") + ": no file matches"), std::string::npos) << missing;
  EXPECT_NE(input_error([&] { open_source("dir:" + tmp.file("%s.png")); }).find("conversions"), std::string::npos);
  EXPECT_NE(input_error([&] { open_source("dir:" + tmp.file("%d_%d.png")); }).find("exactly one"), std::string::npos);
  EXPECT_NE(input_error([&] { open_source("dir:" + tmp.file("*.png")); }).find("no file matches"), std::string::npos);
  EXPECT_NE(input_error([&] { open_source("dir:" + tmp.path()); }).find("no PNG"), std::string::npos);
  const std::string unknown = input_error([] { open_source("camera0"); });
  EXPECT_NE(unknown.find("unknown source"), std::string::npos) << unknown;
  EXPECT_NE(unknown.find("v4l2:/dev/videoN"), std::string::npos) << unknown;
}

TEST(PlatformSources, ImageListLearnsTheSizeFromTheFirstReadableFrame) {
  test::TempDir tmp;
  write_png(tmp.file("1.png"), test_frame(1));
  write_png(tmp.file("2.png"), test_frame(2));
  ImageListSource src({tmp.file("0.png"), tmp.file("1.png"), tmp.file("2.png")}, 30);
  const SourceInfo info = src.configure();
  EXPECT_EQ(info.width, kW);
  src.start();
  std::vector<uint8_t> frame(kW * kH);
  FrameMeta meta;
  EXPECT_EQ(src.read(frame.data(), meta), FrameStatus::kBadFrame);
  EXPECT_STREQ(meta.reason, reason::kMissingFile);
  EXPECT_EQ(src.read(frame.data(), meta), FrameStatus::kOk);
  EXPECT_TRUE(same(frame, test_frame(1)));

  ImageListSource none({tmp.file("x.png"), tmp.file("y.png")}, 30, {}, "seq/frames/%06d.png");
  const std::string what = input_error([&] { none.configure(); });
  EXPECT_NE(what.find("seq/frames/%06d.png: none of the first 2 frames is a readable image"), std::string::npos) << what;
  EXPECT_NE(what.find("missing file"), std::string::npos) << what;
  EXPECT_THROW(ImageListSource({}, 30).configure(), InputError);
}

TEST(PlatformSources, PacedReplayStampsFramesWithTheirDueTimes) {
  test::TempDir tmp;
  std::vector<std::string> paths;
  for (int i = 0; i < 4; ++i) {
    paths.push_back(tmp.file(fmt::format("{}.png", i)));
    write_png(paths.back(), test_frame(i));
  }
  SourceOptions o;
  o.paced = true;
  ImageListSource src(paths, 200.0, o);
  src.configure();
  const int64_t start = steady_now_ns();
  src.start();
  std::vector<uint8_t> frame(kW * kH);
  std::vector<int64_t> stamps;
  for (int i = 0; i < 4; ++i) {
    FrameMeta meta;
    ASSERT_EQ(src.read(frame.data(), meta), FrameStatus::kOk);
    stamps.push_back(meta.capture_ns);
  }
  for (int i = 1; i < 4; ++i) EXPECT_EQ(stamps[i] - stamps[0], i * 5'000'000LL) << "frame i is due at i / fps";
  EXPECT_GE(steady_now_ns() - start, 15'000'000) << "the reader waited for frame 3's due time";
}

TEST(PlatformSources, Mp4ThroughFileSpecGivesEveryFrameInOrder) {
  for (const int frames : {10, 60}) {
    test::TempDir tmp;
    const std::string path = tmp.file("clip.mp4");
    const int w = 96, h = 64;
    {
      auto writer = video::make_video_writer();
      std::string error;
      ASSERT_TRUE(writer->open(path, 30.0, w, h, error)) << "the video plug-in cannot write mp4v here: " << error;
      for (int i = 0; i < frames; ++i) {
        // Colour frames whose grey level encodes the index (4 levels apart).
        cv::Mat bgr(h, w, CV_8UC3, cv::Scalar(20 + 3 * i, 20 + 3 * i, 20 + 3 * i));
        ASSERT_TRUE(writer->write_bgr(bgr.data, static_cast<std::ptrdiff_t>(bgr.step[0])));
      }
      ASSERT_TRUE(writer->close());
    }
    auto src = open_source("file:" + path);
    const SourceInfo info = src->configure();
    EXPECT_EQ(info.width, w);
    EXPECT_EQ(info.height, h);
    EXPECT_NEAR(info.fps, 30.0, 1e-6);
    EXPECT_EQ(info.frame_count, frames);
    src->start();
    std::vector<std::vector<uint8_t>> decoded;
    const auto statuses = drain(*src, info, &decoded);
    ASSERT_EQ(statuses.size(), static_cast<size_t>(frames));
    ASSERT_EQ(decoded.size(), static_cast<size_t>(frames)) << "every frame decodes";
    // mp4v's YUV round trip shifts levels by a grey level or two; the steps of
    // 3 between frames show every frame came once and in order.
    std::vector<double> means;
    for (const auto& f : decoded) {
      double mean = 0;
      for (uint8_t v : f) mean += v;
      means.push_back(mean / static_cast<double>(f.size()));
    }
    for (int i = 0; i < frames; ++i) {
      EXPECT_NEAR(means[i], 20 + 3 * i, 3.5) << "frame " << i << " of " << frames;
      if (i > 0) {
        EXPECT_GT(means[i] - means[i - 1], 1.5) << "frame " << i << " repeats frame " << i - 1;
        EXPECT_LT(means[i] - means[i - 1], 4.5) << "a frame is missing before frame " << i;
      }
    }
    src->stop();
  }
}

TEST(PlatformSources, FileSpecErrorsNameTheFile) {
  test::TempDir tmp;
  EXPECT_EQ(input_error([&] { VideoFileSource(tmp.file("none.mp4")).configure(); }),
            "file:" + tmp.file("none.mp4") + ": no such file");
  test::write_file(tmp.file("text.mp4"), "this is not a video file at all, just some text\n");
  const std::string garbage = input_error([&] { VideoFileSource(tmp.file("text.mp4")).configure(); });
  EXPECT_EQ(garbage.rfind("file:" + tmp.file("text.mp4") + ": ", 0), 0u) << garbage;
  EXPECT_NE(input_error([&] { VideoFileSource(tmp.path()).configure(); }).find("not a regular file"),
            std::string::npos);
  test::write_file(tmp.file("empty.mp4"), "");
  EXPECT_NE(input_error([&] { VideoFileSource(tmp.file("empty.mp4")).configure(); }).find("empty file"),
            std::string::npos);
  EXPECT_NE(input_error([] { open_source("file:"); }).find("expected file:PATH"), std::string::npos);
}

TEST(PlatformSources, MemorySourceReplaysFramesAndBadFramesWithoutAllocating) {
  MemorySource mem(kW, kH, 60);
  mem.add_frame(test_frame(0).data);
  mem.add_bad_frame(reason::kCorruptData);
  mem.add_frame(test_frame(2).data);
  mem.set_repeat(3);
  const SourceInfo info = mem.configure();
  EXPECT_EQ(info.frame_count, 9);
  mem.start();
  std::vector<uint8_t> frame(kW * kH);
  std::vector<FrameStatus> statuses;
  std::vector<long long> indices;
  statuses.reserve(16);
  indices.reserve(16);
  bool contents_ok = true;
  const cv::Mat expected[3] = {test_frame(0), test_frame(1), test_frame(2)};
  FrameMeta meta;
  const bool counting = test::allocation_counting_works();
  test::begin_counting_allocations();
  while (mem.read(frame.data(), meta) != FrameStatus::kEndOfStream) {
    statuses.push_back(meta.status);
    indices.push_back(meta.index);
    if (meta.status == FrameStatus::kOk) contents_ok &= same(frame, expected[meta.index % 3]);
  }
  const long long allocations = test::end_counting_allocations();
  if (counting) {
    EXPECT_EQ(allocations, 0);
  } else {
    std::printf("[   NOTE   ] allocation count not checked: no counter in effect (test_platform_alloc.hpp)\n");
  }
  ASSERT_EQ(statuses.size(), 9u);
  EXPECT_TRUE(contents_ok);
  for (int i = 0; i < 9; ++i) {
    EXPECT_EQ(indices[i], i);
    EXPECT_EQ(statuses[i], i % 3 == 1 ? FrameStatus::kBadFrame : FrameStatus::kOk) << i;
  }
}

TEST(PlatformSources, MemorySourcePreloadsAnotherSourceAndPaces) {
  test::TempDir tmp;
  std::vector<std::string> paths;
  for (int i = 0; i < 3; ++i) {
    paths.push_back(tmp.file(fmt::format("{}.png", i)));
    write_png(paths.back(), test_frame(i));
  }
  paths.insert(paths.begin() + 1, tmp.file("missing.png"));
  ImageListSource files(paths, 100.0);
  auto mem = MemorySource::preload(files);
  ASSERT_EQ(mem->size(), 4u);
  mem->set_paced(true);
  const SourceInfo info = mem->configure();
  EXPECT_DOUBLE_EQ(info.fps, 100.0);
  mem->start();
  const int64_t start = steady_now_ns();
  std::vector<std::vector<uint8_t>> frames;
  const auto statuses = drain(*mem, info, &frames);
  EXPECT_GE(steady_now_ns() - start, 30'000'000 - 1'000'000) << "4 frames at 100 fps: the last is due at 30 ms";
  ASSERT_EQ(statuses.size(), 4u);
  EXPECT_EQ(statuses[1], FrameStatus::kBadFrame);
  ASSERT_EQ(frames.size(), 3u);
  for (int i = 0; i < 3; ++i) EXPECT_TRUE(same(frames[i], test_frame(i)));
}

TEST(PlatformClock, SteadyClockIsClockMonotonic) {
  // V4L2 and libcamera stamp buffers with CLOCK_MONOTONIC; FrameMeta uses
  // steady_clock: they must be one clock for latencies to mean anything.
  const int64_t a = clock_monotonic_ns();
  const int64_t b = steady_now_ns();
  const int64_t c = clock_monotonic_ns();
  EXPECT_LE(a, b);
  EXPECT_LE(b, c);
}

TEST(PlatformClock, ImplausibleDeviceTimestampsFallBackToNow) {
  const int64_t now = 100'000'000'000;
  EXPECT_EQ(plausible_timestamp_ns(now - 1'000'000, now), now - 1'000'000);
  EXPECT_EQ(plausible_timestamp_ns(0, now), now);                      // not stamped
  EXPECT_EQ(plausible_timestamp_ns(now + 1, now), now);                // in the future
  EXPECT_EQ(plausible_timestamp_ns(now - 6'000'000'000, now), now);    // another clock (older than 5 s)
}

TEST(PlatformClock, PacerSchedulesFramesAtOneOverFps) {
  FramePacer pacer(50.0);
  ASSERT_TRUE(pacer.paced());
  const int64_t start = steady_now_ns();
  pacer.restart(start);
  EXPECT_EQ(pacer.wait(0), start);
  EXPECT_EQ(pacer.wait(2), start + 40'000'000);
  EXPECT_GE(steady_now_ns(), start + 40'000'000);
  FramePacer unpaced(0.0);
  EXPECT_FALSE(unpaced.paced());
  const int64_t before = steady_now_ns();
  EXPECT_GE(unpaced.wait(1000), before);
}
