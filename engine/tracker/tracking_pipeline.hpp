// The tracker as a streaming pipeline (engine/pipeline): each stage a
// long-lived thread, frames in a fixed pool of slots, bounded latency.
//
//   capture -> edges -> palm pose -> particle weighting -> resampling -> output
//                          ^------------- feedback (pass 2..n) ------|
//                          |------ sequential section (window 1) ----|
//
// - capture: a platform::FrameSource decoded into the slot's grey image;
// - edges: kernels::EdgeExtractor into the slot's EdgeMaps;
// - palm pose: HandTracker::start_frame / pose_step (ICP + factorization);
// - weighting: HandTracker::weighting_step (particles in TBB blocks);
// - resampling: HandTracker::resampling_step (estimate, resample, refine,
//   fingertips), sending the frame back to the pose stage for the next
//   divide-and-conquer pass, then end_frame;
// - output: the result sink (engine/tracker/result_sink.hpp; the program's
//   writes CSV, overlay, UDP, MQTT) and the optional FrameSink.
// The tracker state flows from frame to frame, so its three stages form a
// sequential section: frame k+1 enters the pose stage once frame k left the
// resampling stage; capture, edges and output overlap with it.
// Results are identical to track_sequential() (tests/unit/test_tracking_pipeline.cpp).
#pragma once

#include <functional>
#include <optional>
#include <span>
#include <vector>

#include "engine/pipeline/pipeline_runtime.hpp"
#include "engine/tracker/track_loop.hpp"

namespace handcap {

// Extra consumer of every finished frame, called on the output thread
// (e.g. the UDP sink). Must not allocate or block for long.
using FrameSink = std::function<void(const FrameResult& result, const kernels::GreyView& image, double latency_ms)>;

// Where the pipelined commands put their threads (`--pin`).
enum class PinThreads : uint8_t {
  kAuto,  // pinned for a paced source (a camera, a paced replay), else not
  kOn,    // pinned whenever at least two CPUs are allowed
  kOff,   // left to the scheduler
};

// The placement chosen: every stage thread (the source included) on one CPU,
// the tracker's TBB workers on the others. The stages of one frame run one
// after another, so one core serves them all, and a hand-off between stages
// is a switch on that core instead of a wake-up on another; the workers keep
// the second core for the parallel weighting and refinement. The
// measurement behind it: docs/pipeline.md, "Pinning the threads".
struct ThreadLayout {
  bool pinned = false;
  int stage_cpu = -1;
  std::vector<int> worker_cpus;
};

// kAuto pins a paced source only: an unpaced file replay is about throughput,
// and there the decoder and the stages do better sharing the cores as the
// scheduler sees fit. With fewer than two allowed CPUs nothing is pinned.
// `cpus`: the allowed CPUs (platform::allowed_cpus()). Allocates.
ThreadLayout thread_layout_for(PinThreads pin, const platform::SourceInfo& source, std::span<const int> cpus);

const char* to_string(PinThreads pin) noexcept;  // "auto", "on", "off" (the values of --pin)

struct PipelineRunOptions {
  pipeline::OverloadPolicy policy = pipeline::OverloadPolicy::kReplay;  // live for cameras
  // Frames a link between two stages holds. One is enough to keep every
  // stage busy (a stage takes the next frame as soon as it finishes one), and
  // each extra one costs the pool one slot per stage (slots_needed), about
  // 3 MB each at 640x480, which configure allocates and touches (capacity 1
  // against 2, time and memory: docs/pipeline.md, "Frame pool sizing").
  // Live: at most one frame waits.
  int ring_capacity = 1;
  // PipelineConfig::idle_spin_ns in microseconds (the longest poll; stages
  // poll only while a frame is in flight). kAutoSpin: for a paced source (a
  // camera, a paced replay) two frame intervals; 0 for a file read as fast
  // as it decodes (polling stages would take the cores from the decoder:
  // docs/pipeline.md, "Waiting: sleeping and polling").
  static constexpr int kAutoSpin = -1;
  int idle_spin_us = kAutoSpin;
  PinThreads pin = PinThreads::kAuto;
  FrameSink sink;                  // optional
  ResultSink* writer = nullptr;  // optional (borrowed)
};

struct PipelineRunResult {
  TrackSummary summary;
  pipeline::PipelineReport report;
  ThreadLayout layout;  // as applied
};

// The poll time PipelineRunOptions::idle_spin_us asks for, in ns, for `source`.
int64_t idle_spin_ns_for(int idle_spin_us, const platform::SourceInfo& source) noexcept;

// Runs `input` through the pipeline to its end (or until options.stop_requested).
PipelineRunResult track_pipelined(TrackInput& input, const space::ConfigurationSpace& space,
                                  const TrackOptions& options, const PipelineRunOptions& run);

// The same on any frame source already configured (benchmarks: a MemorySource).
PipelineRunResult track_pipelined(platform::FrameSource& source, const platform::SourceInfo& info,
                                  const HandModel& model, const std::optional<PoseRecord>& init,
                                  const space::ConfigurationSpace& space, const TrackOptions& options,
                                  const PipelineRunOptions& run);

}  // namespace handcap
