// Faults around the tracker (issue 9), with fake sources in place of a camera:
// a source that stalls, one that disconnects mid-stream, a slow sink, and a
// hand the estimate loses. Both run modes (sequential, pipelined) must end
// cleanly and write a row for every frame they read.
#include <gtest/gtest.h>

#include <chrono>
#include <thread>

#include "engine/io/pose_csv.hpp"
#include "engine/model/hand_model.hpp"
#include "engine/space/configuration_space.hpp"
#include "engine/synth/synth.hpp"
#include "platform/sinks/result_writer.hpp"
#include "engine/tracker/tracking_pipeline.hpp"
#include "kernels/random/counter_rng.hpp"
#include "platform/sources/memory_source.hpp"
#include "tests/support/test_support.hpp"

namespace handcap {
namespace {

constexpr int kW = 320, kH = 240;

// A short synthetic clip in memory (and its ground truth).
struct Clip {
  std::vector<PoseRecord> truth;
  std::vector<cv::Mat> frames;
};

const Clip& clip() {
  static const Clip c = [] {
    Clip out;
    synth::MotionOptions mo;
    mo.frames = 12;
    mo.seed = 4;
    mo.width = kW;
    mo.height = kH;
    out.truth = synth::make_motion(default_hand_model(), mo);
    synth::FrameRenderer renderer(default_hand_model(), kW, kH, synth::RenderOptions{});
    for (int f = 0; f < mo.frames; ++f)
      out.frames.push_back(renderer.render(out.truth[static_cast<size_t>(f)], kernels::stream_key(mo.seed, f, 7)).clone());
    return out;
  }();
  return c;
}

// A live source over the clip that, after `good` frames, either stalls
// (kTimeout after `timeout_ms` of waiting, forever) or reports the device
// lost (once, then end of stream) - what V4L2/libcamera sources do.
class FaultySource final : public platform::FrameSource {
 public:
  enum class Fault { kStall, kDisconnect };
  FaultySource(Fault fault, int good, int timeout_ms = 20) : fault_(fault), good_(good), timeout_ms_(timeout_ms) {}
  platform::SourceInfo configure() override {
    memory_ = std::make_unique<platform::MemorySource>(kW, kH, 30.0);
    for (const cv::Mat& f : clip().frames) memory_->add_frame(f.data);
    platform::SourceInfo info = memory_->configure();
    info.live = true;
    info.frame_count = -1;
    return info;
  }
  void start() override {
    memory_->start();
    delivered_ = 0;
    lost_reported_ = false;
  }
  platform::FrameStatus read(uint8_t* dst, platform::FrameMeta& meta) noexcept override {
    if (delivered_ < good_) {
      ++delivered_;
      return memory_->read(dst, meta);
    }
    ++reads_after_fault_;
    if (fault_ == Fault::kStall) {
      std::this_thread::sleep_for(std::chrono::milliseconds(timeout_ms_));
      meta.status = platform::FrameStatus::kTimeout;
      return meta.status;
    }
    meta.status = lost_reported_ ? platform::FrameStatus::kEndOfStream : platform::FrameStatus::kDeviceLost;
    lost_reported_ = true;
    return meta.status;
  }
  void stop() noexcept override {
    if (memory_) memory_->stop();
  }
  int reads_after_fault() const { return reads_after_fault_; }

 private:
  Fault fault_;
  int good_, timeout_ms_;
  int delivered_ = 0;
  bool lost_reported_ = false;
  int reads_after_fault_ = 0;
  std::unique_ptr<platform::MemorySource> memory_;
};

struct FaultRun {
  TrackSummary summary;
  std::vector<PoseRecord> rows;
  uint64_t dropped = 0;
};

// Tracks `source` from the clip's first true state into a CSV and reads it back.
FaultRun track(platform::FrameSource& source, bool pipelined, TrackOptions options, const FrameSink& sink = {},
          pipeline::OverloadPolicy policy = pipeline::OverloadPolicy::kReplay,
          std::optional<PoseRecord> init = clip().truth.front()) {
  test::TempDir dir;
  TrackInput in;
  in.info = source.configure();
  in.model = default_hand_model();
  in.init = init;
  ResultWriter writer;
  writer.open(dir.file("est.csv"), "", in.model, in.info.width, in.info.height, in.info.fps);
  FaultRun out;
  if (pipelined) {
    PipelineRunOptions run;
    run.writer = &writer;
    run.sink = sink;
    run.policy = policy;
    const PipelineRunResult r = track_pipelined(source, in.info, in.model, in.init, space::default_space(), options, run);
    out.summary = r.summary;
    out.dropped = r.report.frames_dropped;
  } else {
    // track_sequential owns the source through TrackInput: lend it.
    struct Borrowed final : platform::FrameSource {
      explicit Borrowed(platform::FrameSource& s) : s_(s) {}
      platform::SourceInfo configure() override { return {}; }
      void start() override { s_.start(); }
      platform::FrameStatus read(uint8_t* d, platform::FrameMeta& m) noexcept override { return s_.read(d, m); }
      void stop() noexcept override { s_.stop(); }
      platform::FrameSource& s_;
    };
    in.source = std::make_unique<Borrowed>(source);
    out.summary = track_sequential(in, space::default_space(), options, writer);
  }
  EXPECT_TRUE(writer.close());
  out.rows = read_pose_csv(dir.file("est.csv"));
  return out;
}

void expect_rows_zero_to(const std::vector<PoseRecord>& rows, int n, const std::string& what) {
  ASSERT_EQ(rows.size(), static_cast<size_t>(n)) << what;
  for (int i = 0; i < n; ++i) EXPECT_EQ(rows[static_cast<size_t>(i)].frame, i) << what;
}

TEST(TrackerFaults, StalledSourceEndsTheRunAfterTheStallTimeoutWithEveryRowWritten) {
  for (const bool pipelined : {false, true}) {
    FaultySource source(FaultySource::Fault::kStall, 5);
    TrackOptions o;
    o.stall_timeout_ms = 150;  // the source reports a timeout every 20 ms meanwhile
    const FaultRun r = track(source, pipelined, o);
    const std::string mode = pipelined ? "pipelined" : "sequential";
    EXPECT_TRUE(r.summary.stalled) << mode;
    EXPECT_FALSE(r.summary.device_lost) << mode;
    EXPECT_FALSE(r.summary.interrupted) << mode;
    EXPECT_EQ(r.summary.frames, 5) << mode;
    expect_rows_zero_to(r.rows, 5, mode);
    // It waited through several timeouts before giving up, not at the first.
    EXPECT_GE(source.reads_after_fault(), 2) << mode;
  }
}

TEST(TrackerFaults, WithoutAStallTimeoutAStalledSourceWaitsUntilStopped) {
  for (const bool pipelined : {false, true}) {
    FaultySource source(FaultySource::Fault::kStall, 4);
    TrackOptions o;
    o.stall_timeout_ms = 0;
    // Stop once the source has been stalling for a while (the SIGINT path).
    o.stop_requested = [&] { return source.reads_after_fault() >= 10; };
    const FaultRun r = track(source, pipelined, o);
    const std::string mode = pipelined ? "pipelined" : "sequential";
    EXPECT_FALSE(r.summary.stalled) << mode;
    EXPECT_TRUE(r.summary.interrupted) << mode;
    expect_rows_zero_to(r.rows, 4, mode);
  }
}

TEST(TrackerFaults, DisconnectMidStreamEndsCleanlyWithEveryFrameReadWritten) {
  for (const bool pipelined : {false, true}) {
    FaultySource source(FaultySource::Fault::kDisconnect, 7);
    const FaultRun r = track(source, pipelined, TrackOptions{});
    const std::string mode = pipelined ? "pipelined" : "sequential";
    EXPECT_TRUE(r.summary.device_lost) << mode;
    EXPECT_FALSE(r.summary.stalled) << mode;
    EXPECT_TRUE(r.summary.output_ok) << mode;
    EXPECT_EQ(r.summary.frames, 7) << mode;
    expect_rows_zero_to(r.rows, 7, mode);
    for (const auto& row : r.rows) EXPECT_EQ(row.status, "ok") << mode << " frame " << row.frame;
  }
}

TEST(TrackerFaults, SlowSinkInReplayDelaysButDropsNothing) {
  // The sink takes far longer than a frame period: replay back-pressures the
  // source instead of dropping, the run ends, every frame reaches the sink
  // and the CSV in order.
  platform::MemorySource source(kW, kH, 30.0);
  for (const cv::Mat& f : clip().frames) source.add_frame(f.data);
  std::vector<uint64_t> seen;
  seen.reserve(64);
  const FrameSink slow = [&](const FrameResult& r, const kernels::GreyView&, double) {
    std::this_thread::sleep_for(std::chrono::milliseconds(40));
    seen.push_back(r.frame);
  };
  const FaultRun r = track(source, true, TrackOptions{}, slow, pipeline::OverloadPolicy::kReplay);
  const int n = static_cast<int>(clip().frames.size());
  EXPECT_EQ(r.dropped, 0u);
  expect_rows_zero_to(r.rows, n, "slow sink");
  ASSERT_EQ(seen.size(), static_cast<size_t>(n));
  for (int i = 0; i < n; ++i) EXPECT_EQ(seen[static_cast<size_t>(i)], static_cast<uint64_t>(i));
}

TEST(TrackerFaults, DivergenceIsReportedAsLostOnEveryFrame) {
  // Bright clutter as large as five hands beside the hand (a sleeve, a lamp):
  // the palm pose is still found, but no hand estimate explains the
  // silhouette any more (IoU far below lost_iou, the likelihood's silhouette
  // term collapses). Without the re-search every frame must say "lost",
  // never "ok", whichever mode runs.
  TrackOptions o;
  o.params.search_after_lost = 0;
  for (const bool pipelined : {false, true}) {
    platform::MemorySource source(kW, kH, 30.0);
    for (const cv::Mat& f : clip().frames) {
      cv::Mat cluttered = f.clone();
      cluttered.colRange(0, 60).setTo(220);
      cluttered.colRange(kW - 60, kW).setTo(220);
      source.add_frame(cluttered.data);
    }
    const FaultRun r = track(source, pipelined, o, {}, pipeline::OverloadPolicy::kReplay);
    const std::string mode = pipelined ? "pipelined" : "sequential";
    expect_rows_zero_to(r.rows, static_cast<int>(clip().frames.size()), mode);
    for (const auto& row : r.rows) {
      EXPECT_EQ(row.status, "lost") << mode << " frame " << row.frame << " score " << row.score;
      EXPECT_LT(row.score, o.params.lost_iou) << mode << " frame " << row.frame;
    }
    EXPECT_EQ(r.summary.lost, static_cast<long long>(clip().frames.size())) << mode;
    EXPECT_EQ(r.summary.ok, 0) << mode;
  }
}

}  // namespace
}  // namespace handcap
