#include "engine/tracker/track_loop.hpp"

#include <algorithm>
#include <chrono>

#include "platform/clock/monotonic_clock.hpp"
#include "platform/errors.hpp"
#include "platform/image/image_codecs.hpp"

namespace handcap {

kernels::EdgeParams edge_params_for(const TrackOptions& options) {
  kernels::EdgeParams p = options.edges;
  // Only the nearest-edge ICP reads the distance transform.
  p.distance_transform = options.params.pose.icp.matching == EdgeMatching::kNearestEdge;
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

TrackSummary track_sequential(TrackInput& in, const space::ConfigurationSpace& space, const TrackOptions& options,
                              ResultWriter& writer) {
  const int w = in.info.width, h = in.info.height;
  kernels::EdgeExtractor extractor;
  extractor.configure(w, h, edge_params_for(options));
  kernels::EdgeMaps maps;
  extractor.prepare(maps);
  kernels::GreyImage frame;
  frame.allocate(w, h);
  require_colour_for_keypoints(options, in.info);
  const bool keypoints = options.keypoints != KeypointUse::kOff;
  std::vector<uint8_t> colour(keypoints ? in.info.frame_bytes() : 0);
  KeypointFrontEnd front;
  if (keypoints) front.configure(w, h, options.landmarker);
  KeypointObservation observation;
  HandTracker tracker;
  tracker.configure(in.model, space, w, h, options.params, options.threads);
  tracker.set_given_poses(options.given_poses);
  if (in.init)
    tracker.reset(in.init->pose, in.init->joints);
  else
    tracker.start_searching();  // automatic initialisation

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
    const platform::FrameStatus st = in.source->read(keypoints ? colour.data() : frame.data(), meta);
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
    if (st == platform::FrameStatus::kBadFrame) {
      tracker.hold_frame(static_cast<uint64_t>(meta.index + options.first_index), TrackStatus::kBadFrame, result);
      ++sum.bad;
    } else {
      if (keypoints) {
        front.process(colour.data(), frame.data(), observation);
        tracker.set_keypoints(&observation, options.keypoints);
      }
      extractor.process(frame.view(), maps);
      tracker.track(maps, static_cast<uint64_t>(meta.index + options.first_index), result);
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
    const kernels::GreyView view = frame.view();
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
