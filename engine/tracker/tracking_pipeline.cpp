#include "engine/tracker/tracking_pipeline.hpp"

#include <algorithm>
#include <atomic>
#include <chrono>
#include <cmath>

#include <spdlog/spdlog.h>

#include "engine/pipeline/pipeline.hpp"
#include "engine/pipeline/tbb_worker_pinning.hpp"
#include "platform/clock/monotonic_clock.hpp"
#include "platform/errors.hpp"
#include "platform/thread/thread_util.hpp"

namespace handcap {

namespace {

using pipeline::CaptureStatus;
using pipeline::StageStatus;

// One frame slot: everything a frame needs on its way through the stages,
// sized once in configure.
struct TrackerFrame {
  kernels::GreyImage grey;
  std::vector<uint8_t> colour;      // the captured frame when keypoints run (RGB), else empty
  KeypointObservation keypoints;
  kernels::EdgeMaps edges;
  platform::FrameMeta meta;
  platform::FrameStatus capture = platform::FrameStatus::kOk;
  bool passes = false;  // the divide-and-conquer passes run for this frame
  FrameResult result;
};

// Shared by the stages: the tracker and the counters (each written by one stage thread).
struct TrackerContext {
  HandTracker tracker;
  kernels::EdgeParams edge_params;
  SceneParams scene;
  KeypointUse keypoints = KeypointUse::kOff;
  LandmarkerParams landmarker;
  int width = 0, height = 0;
  std::atomic<long long> frames{0}, ok{0}, lost{0}, no_hand{0}, bad{0}, searching{0}, pose_failed{0};
  std::atomic<bool> output_ok{true};
  std::atomic<bool> device_lost{false};
  std::atomic<bool> stalled{false};
  double track_ms_total = 0.0, track_ms_max = 0.0;  // output thread only
};

class CaptureSource final : public pipeline::Source<TrackerFrame> {
 public:
  CaptureSource(platform::FrameSource& source, TrackerContext& ctx, int stall_timeout_ms)
      : source_(source), ctx_(ctx), stall_ns_(int64_t{stall_timeout_ms} * 1'000'000) {}
  std::string_view name() const noexcept override { return "capture"; }
  StageStatus start() noexcept override {
    last_frame_ns_ = platform::steady_now_ns();
    return StageStatus::kOk;
  }
  CaptureStatus capture(pipeline::CaptureFrame<TrackerFrame>& f) noexcept override {
    for (;;) {
      if (interrupted_.load(std::memory_order_relaxed)) return CaptureStatus::kEndOfStream;
      uint8_t* dst = f.payload.colour.empty() ? f.payload.grey.data() : f.payload.colour.data();
      const platform::FrameStatus st = source_.read(dst, f.payload.meta);
      switch (st) {
        case platform::FrameStatus::kOk:
        case platform::FrameStatus::kBadFrame:
          f.payload.capture = st;
          f.capture_ns = f.payload.meta.capture_ns;
          last_frame_ns_ = platform::steady_now_ns();
          return CaptureStatus::kFrame;
        case platform::FrameStatus::kTimeout:
          // A live source stalled: keep waiting up to the stall timeout
          // (interrupt() ends the wait earlier), then end the run cleanly.
          if (stall_ns_ > 0 && platform::steady_now_ns() - last_frame_ns_ >= stall_ns_) {
            ctx_.stalled = true;
            return CaptureStatus::kEndOfStream;
          }
          continue;
        case platform::FrameStatus::kDeviceLost:
          ctx_.device_lost = true;
          return CaptureStatus::kEndOfStream;  // the run ends cleanly, every frame so far is output
        case platform::FrameStatus::kEndOfStream:
          return CaptureStatus::kEndOfStream;
      }
    }
  }
  void interrupt() noexcept override { interrupted_ = true; }

 private:
  platform::FrameSource& source_;
  TrackerContext& ctx_;
  const int64_t stall_ns_;   // 0: no limit
  int64_t last_frame_ns_ = 0;  // capture thread only
  std::atomic<bool> interrupted_{false};
};

// The learned front end (KeypointFrontEnd): grey plane and keypoints. Its
// landmarker follows the hand from frame to frame, which the stage's one
// thread and the frames' order allow.
class KeypointStage final : public pipeline::Stage<TrackerFrame> {
 public:
  explicit KeypointStage(TrackerContext& ctx) : ctx_(ctx) {}
  std::string_view name() const noexcept override { return "keypoints"; }
  void configure(pipeline::StageSetup<TrackerFrame>&) override {
    front_.configure(ctx_.width, ctx_.height, ctx_.landmarker);
  }
  StageStatus process(pipeline::Frame<TrackerFrame>& f) noexcept override {
    TrackerFrame& t = f.payload;
    t.keypoints.hand = false;
    if (t.capture == platform::FrameStatus::kOk) front_.process(t.colour.data(), t.grey.data(), t.keypoints);
    return StageStatus::kOk;
  }

 private:
  TrackerContext& ctx_;
  KeypointFrontEnd front_;
};

class EdgeStage final : public pipeline::Stage<TrackerFrame> {
 public:
  explicit EdgeStage(TrackerContext& ctx) : ctx_(ctx) {}
  std::string_view name() const noexcept override { return "edges"; }
  void configure(pipeline::StageSetup<TrackerFrame>& setup) override {
    observer_.configure(ctx_.width, ctx_.height, ctx_.edge_params, ctx_.scene, ctx_.keypoints == KeypointUse::kFull);
    setup.for_each_payload([&](TrackerFrame& f) { observer_.prepare(f.edges); });
  }
  StageStatus process(pipeline::Frame<TrackerFrame>& f) noexcept override {
    TrackerFrame& t = f.payload;
    if (t.capture == platform::FrameStatus::kOk) observer_.observe(t.colour.data(), t.grey.view(), &t.keypoints, t.edges);
    return StageStatus::kOk;
  }

 private:
  TrackerContext& ctx_;
  ImageObserver observer_;
};

class PoseStage final : public pipeline::Stage<TrackerFrame> {
 public:
  explicit PoseStage(TrackerContext& ctx) : ctx_(ctx) {}
  std::string_view name() const noexcept override { return "palm-pose"; }
  StageStatus process(pipeline::Frame<TrackerFrame>& f) noexcept override {
    TrackerFrame& t = f.payload;
    if (f.iteration == 0) {
      const uint64_t index = static_cast<uint64_t>(t.meta.index);
      if (t.capture != platform::FrameStatus::kOk) {
        ctx_.tracker.hold_frame(index, TrackStatus::kBadFrame, t.result);
        t.passes = false;
      } else {
        if (ctx_.keypoints != KeypointUse::kOff) ctx_.tracker.set_keypoints(&t.keypoints, ctx_.keypoints);
        t.passes = ctx_.tracker.start_frame(t.edges, index, t.result);
      }
    }
    if (t.passes) ctx_.tracker.pose_step(t.edges);
    return StageStatus::kOk;
  }

 private:
  TrackerContext& ctx_;
};

class WeightingStage final : public pipeline::Stage<TrackerFrame> {
 public:
  explicit WeightingStage(TrackerContext& ctx) : ctx_(ctx) {}
  std::string_view name() const noexcept override { return "weighting"; }
  StageStatus process(pipeline::Frame<TrackerFrame>& f) noexcept override {
    if (f.payload.passes) ctx_.tracker.weighting_step();
    return StageStatus::kOk;
  }

 private:
  TrackerContext& ctx_;
};

class ResamplingStage final : public pipeline::Stage<TrackerFrame> {
 public:
  explicit ResamplingStage(TrackerContext& ctx) : ctx_(ctx) {}
  std::string_view name() const noexcept override { return "resampling"; }
  StageStatus process(pipeline::Frame<TrackerFrame>& f) noexcept override {
    TrackerFrame& t = f.payload;
    if (!t.passes) return StageStatus::kLeaveLoop;
    if (ctx_.tracker.resampling_step()) return StageStatus::kOk;  // another pass
    ctx_.tracker.end_frame(t.result);
    t.passes = false;
    return StageStatus::kLeaveLoop;
  }

 private:
  TrackerContext& ctx_;
};

class OutputStage final : public pipeline::Stage<TrackerFrame> {
 public:
  OutputStage(TrackerContext& ctx, const PipelineRunOptions& run, const std::function<void(long long)>& progress)
      : ctx_(ctx), run_(run), progress_(progress) {}
  std::string_view name() const noexcept override { return "output"; }
  StageStatus process(pipeline::Frame<TrackerFrame>& f) noexcept override {
    TrackerFrame& t = f.payload;
    const double latency_ms = (platform::steady_now_ns() - f.info.capture_ns) * 1e-6;
    const kernels::GreyView view = t.grey.view();
    const bool good = t.capture == platform::FrameStatus::kOk;
    if (run_.writer && !run_.writer->write(t.result, good ? &view : nullptr, latency_ms)) ctx_.output_ok = false;
    if (run_.sink) run_.sink(t.result, view, latency_ms);
    ctx_.track_ms_total += latency_ms;
    ctx_.track_ms_max = std::max(ctx_.track_ms_max, latency_ms);
    switch (t.result.status) {
      case TrackStatus::kOk: ++ctx_.ok; break;
      case TrackStatus::kLost: ++ctx_.lost; break;
      case TrackStatus::kNoHand: ++ctx_.no_hand; break;
      case TrackStatus::kSearching: ++ctx_.searching; break;
      case TrackStatus::kPoseFailed: ++ctx_.pose_failed; break;
      case TrackStatus::kBadFrame: ++ctx_.bad; break;
    }
    const long long n = ++ctx_.frames;
    if (progress_) progress_(n);
    return StageStatus::kOk;
  }
  void stop() noexcept override {
    if (run_.writer && !run_.writer->flush()) ctx_.output_ok = false;
  }

 private:
  TrackerContext& ctx_;
  const PipelineRunOptions& run_;
  const std::function<void(long long)>& progress_;
};

}  // namespace

int64_t idle_spin_ns_for(int idle_spin_us, const platform::SourceInfo& source) noexcept {
  if (idle_spin_us >= 0) return int64_t{idle_spin_us} * 1000;
  if (!source.paced) return 0;
  // Two frame intervals, at most 200 ms (a source of unknown rate: 30 fps).
  const double fps = source.fps;
  const double interval_s = 1.0 / (fps > 0.0 && std::isfinite(fps) ? std::max(fps, 10.0) : 30.0);
  return static_cast<int64_t>(2.0 * interval_s * 1e9);
}

ThreadLayout thread_layout_for(PinThreads pin, const platform::SourceInfo& source, std::span<const int> cpus) {
  ThreadLayout layout;
  const bool wanted = pin == PinThreads::kOn || (pin == PinThreads::kAuto && source.paced);
  if (!wanted || cpus.size() < 2) return layout;
  layout.pinned = true;
  layout.stage_cpu = cpus[0];
  layout.worker_cpus.assign(cpus.begin() + 1, cpus.end());
  return layout;
}

const char* to_string(PinThreads pin) noexcept {
  switch (pin) {
    case PinThreads::kAuto: return "auto";
    case PinThreads::kOn: return "on";
    case PinThreads::kOff: return "off";
  }
  return "auto";
}

PipelineRunResult track_pipelined(platform::FrameSource& source, const platform::SourceInfo& info,
                                  const HandModel& model, const std::optional<PoseRecord>& init,
                                  const space::ConfigurationSpace& space, const TrackOptions& options,
                                  const PipelineRunOptions& run) {
  auto ctx = std::make_unique<TrackerContext>();
  ctx->width = info.width;
  ctx->height = info.height;
  ctx->edge_params = edge_params_for(options);
  ctx->scene = options.params.scene;
  require_colour_for_keypoints(options, info);
  ctx->keypoints = options.keypoints;
  ctx->landmarker = options.landmarker;
  ctx->tracker.configure(model, space, info.width, info.height, options.params, options.threads);
  ctx->tracker.set_given_poses(options.given_poses);
  if (init)
    ctx->tracker.reset(init->pose, init->joints);
  else
    ctx->tracker.start_searching();

  const std::function<void(long long)> progress = [&](long long n) {
    if (options.progress) options.progress(n, info.frame_count);
  };
  pipeline::Pipeline<TrackerFrame> p;
  p.set_source(std::make_unique<CaptureSource>(source, *ctx, options.stall_timeout_ms));
  if (options.keypoints != KeypointUse::kOff) p.add_stage(std::make_unique<KeypointStage>(*ctx));
  p.add_stage(std::make_unique<EdgeStage>(*ctx));
  const int pose = p.add_stage(std::make_unique<PoseStage>(*ctx));
  p.add_stage(std::make_unique<WeightingStage>(*ctx));
  const int resample = p.add_stage(std::make_unique<ResamplingStage>(*ctx));
  p.add_stage(std::make_unique<OutputStage>(*ctx, run, progress));

  pipeline::PipelineConfig cfg;
  cfg.policy = run.policy;
  cfg.ring_capacity = std::max(1, run.ring_capacity);
  cfg.feedback = pipeline::FeedbackEdge{resample, pose, options.params.iterations};
  cfg.section = pipeline::SequentialSection{pose, resample, 1};
  cfg.idle_spin_ns = idle_spin_ns_for(run.idle_spin_us, info);
  cfg.arena_threads = 1;  // the tracker owns the weighting arena (options.threads)
  const std::vector<int> cpus = platform::allowed_cpus();
  const ThreadLayout layout = thread_layout_for(run.pin, info, cpus);
  if (layout.pinned) {
    cfg.cpu_affinity.assign(static_cast<std::size_t>(p.stage_count()) + 1, layout.stage_cpu);
    const pipeline::WorkerPinning w = pipeline::pin_tbb_workers(layout.worker_cpus);
    if (w.applied < w.workers)
      spdlog::warn("pipeline: {} of {} TBB worker threads could not be pinned", w.workers - w.applied, w.workers);
  }
  const bool colour = options.keypoints != KeypointUse::kOff;
  p.configure(cfg, [&](TrackerFrame& f) {
    f.grey.allocate(info.width, info.height);
    if (colour) f.colour.assign(info.frame_bytes(), 0);
  });

  const auto t0 = std::chrono::steady_clock::now();
  source.start();
  p.start();
  bool interrupted = false;
  bool output_failed = false;
  while (!p.wait_for(std::chrono::milliseconds(50))) {
    if (!interrupted && options.stop_requested && options.stop_requested()) {
      interrupted = true;
      p.stop();  // flushes the frames in flight
    }
    if (!interrupted && !output_failed && !ctx->output_ok) {
      // Disk full, closed pipe: the rows cannot go anywhere, so stop tracking
      // (the sequential loop stops at the same point).
      output_failed = true;
      p.stop();
    }
  }
  p.wait();
  source.stop();

  PipelineRunResult out;
  out.report = p.report();
  out.layout = layout;
  // The workers serve the whole process: give them their CPUs back.
  if (layout.pinned) pipeline::pin_tbb_workers(cpus);
  if (out.report.status == pipeline::RunStatus::kFailed)
    throw std::runtime_error("pipeline stage failed: " + out.report.failed_stage);
  TrackSummary& s = out.summary;
  s.frames = ctx->frames;
  s.ok = ctx->ok;
  s.lost = ctx->lost;
  s.no_hand = ctx->no_hand;
  s.bad = ctx->bad;
  s.searching = ctx->searching;
  s.pose_failed = ctx->pose_failed;
  s.output_ok = ctx->output_ok;
  s.interrupted = interrupted;
  s.device_lost = ctx->device_lost;
  s.stalled = ctx->stalled;
  s.wall_seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  s.track_ms_mean = s.frames ? ctx->track_ms_total / s.frames : 0.0;
  s.track_ms_max = ctx->track_ms_max;
  return out;
}

PipelineRunResult track_pipelined(TrackInput& in, const space::ConfigurationSpace& space, const TrackOptions& options,
                                  const PipelineRunOptions& run) {
  return track_pipelined(*in.source, in.info, in.model, in.init, space, options, run);
}

}  // namespace handcap
