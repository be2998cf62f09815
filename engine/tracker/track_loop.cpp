#include "engine/tracker/track_loop.hpp"

#include <algorithm>
#include <chrono>

#include "platform/clock/monotonic_clock.hpp"
#include "platform/errors.hpp"
#include "platform/image/image_codecs.hpp"

namespace handcap {

kernels::EdgeParams edge_params_for(const TrackOptions& options) {
  kernels::EdgeParams p = options.params.edges;
  // --param sets each threshold on its own: the pairs stay ordered.
  p.edge_high_sigmas = std::max(p.edge_high_sigmas, p.edge_low_sigmas);
  p.edge_high_min = std::max(p.edge_high_min, p.edge_low_min);
  // Only the nearest-edge ICP reads the distance transform.
  p.distance_transform = options.params.pose.icp.matching == EdgeMatching::kNearestEdge;
  p.scene_edge_quantile = options.params.scene.edge_quantile;
  p.scene_low_ratio = options.params.scene.edge_low_ratio;
  p.colour_edge_contrast = options.params.scene.colour_edge_contrast;
  return p;
}

void KeypointFrontEnd::configure(int width, int height, const LandmarkerParams& params) {
  width_ = width;
  height_ = height;
  landmarker_.configure(width, height, params);
}

void KeypointFrontEnd::process(const uint8_t* rgb, uint8_t* grey, KeypointObservation& out) noexcept {
  platform::image::rgb_to_grey(rgb, width_, height_, grey);
  status_ = landmarker_.process({rgb, width_, height_, static_cast<std::ptrdiff_t>(width_) * 3}, landmarks_);
  to_observation(status_, landmarks_, out);
}

void require_colour_for_keypoints(const TrackOptions& options, const platform::SourceInfo& info) {
  if (options.keypoints != KeypointUse::kOff && info.layout != platform::FrameLayout::kRgb8)
    throw InputError("learned keypoints need colour frames: configure the source with FrameLayout::kRgb8");
}

void SequentialTracker::configure(const HandModel& model, const space::ConfigurationSpace& space, int width,
                                  int height, const TrackOptions& options, const std::optional<PoseRecord>& init) {
  use_ = options.keypoints;
  keypoints_ = use_ != KeypointUse::kOff;
  // Real scenes: the keypoints place the hand for the colour silhouette
  // when they are observations of every frame (kFull).
  observer_.configure(width, height, edge_params_for(options), options.params.scene, use_ == KeypointUse::kFull);
  observer_.prepare(maps_);
  grey_.allocate(width, height);
  colour_.assign(keypoints_ ? static_cast<size_t>(width) * static_cast<size_t>(height) * 3 : 0, 0);
  if (keypoints_) front_.configure(width, height, options.landmarker);
  tracker_.configure(model, space, width, height, options.params, options.threads);
  tracker_.set_given_poses(options.given_poses);
  init_ = init;
  inspect_ = options.inspect_maps;
  restart();
}

void SequentialTracker::restart() noexcept {
  observer_.restart();
  if (init_)
    tracker_.reset(init_->pose, init_->joints);
  else
    tracker_.start_searching();  // automatic initialisation
}

void SequentialTracker::process(uint64_t index, FrameResult& out) noexcept {
  if (keypoints_) {
    front_.process(colour_.data(), grey_.data(), observation_);
    tracker_.set_keypoints(&observation_, use_);
  }
  observer_.observe(colour_.data(), grey_.view(), &observation_, maps_);
  if (inspect_) inspect_(index, keypoints_ ? colour_.data() : nullptr, grey_.view(), maps_);
  tracker_.track(maps_, index, out);
}

void SequentialTracker::hold(uint64_t index, FrameResult& out) noexcept {
  tracker_.hold_frame(index, TrackStatus::kBadFrame, out);
}

TrackSummary track_sequential(TrackInput& in, const space::ConfigurationSpace& space, const TrackOptions& options,
                              ResultSink& writer) {
  require_colour_for_keypoints(options, in.info);
  SequentialTracker tracker;
  tracker.configure(in.model, space, in.info.width, in.info.height, options, in.init);

  TrackSummary sum;
  FrameResult result;
  platform::FrameMeta meta;
  const auto t0 = std::chrono::steady_clock::now();
  in.source->start();
  double total_ms = 0;
  int64_t last_frame_ns = platform::steady_now_ns();
  for (;;) {
    if (options.stop_requested && options.stop_requested()) {
      sum.interrupted = true;
      break;
    }
    const platform::FrameStatus st = in.source->read(tracker.input(), meta);
    if (st == platform::FrameStatus::kEndOfStream) break;
    if (st == platform::FrameStatus::kDeviceLost) {
      sum.device_lost = true;
      break;
    }
    if (st == platform::FrameStatus::kTimeout) {
      if (options.stall_timeout_ms > 0 &&
          platform::steady_now_ns() - last_frame_ns >= int64_t{options.stall_timeout_ms} * 1'000'000) {
        sum.stalled = true;
        break;
      }
      continue;
    }
    const int64_t start = platform::steady_now_ns();
    last_frame_ns = start;
    const auto index = static_cast<uint64_t>(meta.index + options.first_index);
    if (st == platform::FrameStatus::kBadFrame) {
      tracker.hold(index, result);
      ++sum.bad;
    } else {
      tracker.process(index, result);
    }
    const double ms = (platform::steady_now_ns() - start) * 1e-6;
    total_ms += ms;
    sum.track_ms_max = std::max(sum.track_ms_max, ms);
    switch (result.status) {
      case TrackStatus::kOk: ++sum.ok; break;
      case TrackStatus::kLost: ++sum.lost; break;
      case TrackStatus::kNoHand: ++sum.no_hand; break;
      case TrackStatus::kSearching: ++sum.searching; break;
      case TrackStatus::kPoseFailed: ++sum.pose_failed; break;
      case TrackStatus::kBadFrame: break;
    }
    const kernels::GreyView view = tracker.grey();
    if (!writer.write(result, st == platform::FrameStatus::kOk ? &view : nullptr, ms)) sum.output_ok = false;
    ++sum.frames;
    if (options.progress) options.progress(sum.frames, in.info.frame_count);
    if (!sum.output_ok) break;
  }
  in.source->stop();
  sum.wall_seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  sum.track_ms_mean = sum.frames ? total_ms / sum.frames : 0.0;
  return sum;
}

}  // namespace handcap
