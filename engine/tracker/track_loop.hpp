// Tracking a whole input, one frame after another on the calling thread:
// decode, edges, divide-and-conquer tracker, outputs. This is the reference
// the streaming pipeline (engine/pipeline) must reproduce exactly, and the
// mode for debugging (`handcap track --sequential`).
#pragma once

#include <functional>
#include <optional>
#include <vector>

#include "engine/keypoints/hand_landmarker.hpp"
#include "engine/space/configuration_space.hpp"
#include "engine/tracker/hand_tracker.hpp"
#include "engine/tracker/image_observer.hpp"
#include "engine/tracker/result_sink.hpp"
#include "engine/tracker/track_input.hpp"
#include "kernels/edges/edge_extractor.hpp"

namespace handcap {

struct TrackSummary {
  long long frames = 0;   // rows written
  long long ok = 0, lost = 0, no_hand = 0, bad = 0, searching = 0, pose_failed = 0;
  double wall_seconds = 0;
  // Per frame: edges + tracker (sequential), or capture to output (pipeline).
  double track_ms_mean = 0;
  double track_ms_max = 0;
  bool output_ok = true;
  bool interrupted = false;
  // How a live run ended early: the device went away (FrameStatus::kDeviceLost),
  // or gave no frame for TrackOptions::stall_timeout_ms. Every frame read before
  // is output either way.
  bool device_lost = false;
  bool stalled = false;
};

struct TrackOptions {
  TrackerParams params;  // the edge stage's too (params.edges, params.scene)
  int threads = 2;
  const std::vector<PoseRecord>* given_poses = nullptr;  // borrowed; see HandTracker::set_given_poses
  // Polled between frames; true stops the run (SIGINT / SIGTERM).
  std::function<bool()> stop_requested;
  // A live source that gives no frame for this long ends the run as stalled
  // (its reads return FrameStatus::kTimeout every SourceOptions::timeout_ms
  // meanwhile). 0: wait for frames until stopped.
  int stall_timeout_ms = 10000;
  std::function<void(long long done, long long total)> progress;
  // Learned keypoints (HandTracker::set_keypoints): anything but kOff runs
  // the hand networks on every frame and needs a source configured for
  // colour (platform::FrameLayout::kRgb8).
  KeypointUse keypoints = KeypointUse::kOff;
  LandmarkerParams landmarker;
  // Added to every frame index written (a folder of stills run one image at
  // a time: the image's index in the folder). Sequential runs only.
  long long first_index = 0;
  // Sequential runs only: called after each frame's edge stage with what the
  // tracker is about to see (`rgb` null for grey input); for pictures of the
  // observations (handcap track --debug-maps). Must not throw.
  std::function<void(uint64_t index, const uint8_t* rgb, const kernels::GreyView& grey, const kernels::EdgeMaps& maps)>
      inspect_maps;
};

// The learned front end of one frame: the colour frame's grey plane for the
// edge stage and the network's keypoints for the tracker. Sized in
// configure(); process() allocates nothing.
class KeypointFrontEnd {
 public:
  void configure(int width, int height, const LandmarkerParams& params);
  void process(const uint8_t* rgb, uint8_t* grey, KeypointObservation& out) noexcept;
  const HandLandmarks& landmarks() const noexcept { return landmarks_; }
  LandmarkerStatus status() const noexcept { return status_; }

 private:
  int width_ = 0, height_ = 0;
  HandLandmarker landmarker_;
  HandLandmarks landmarks_;
  LandmarkerStatus status_ = LandmarkerStatus::kNoHand;
};

// One frame after another as track_sequential runs them: the learned front
// end (when options.keypoints is not kOff), the edge extraction and the
// divide-and-conquer tracker. Sized in configure(); process() and hold()
// allocate nothing. The caller writes each frame into input() first.
class SequentialTracker {
 public:
  // `space` and options.given_poses are borrowed (must outlive the object);
  // `model` is copied. `init` empty: automatic initialisation.
  void configure(const HandModel& model, const space::ConfigurationSpace& space, int width, int height,
                 const TrackOptions& options, const std::optional<PoseRecord>& init);
  // Back to the configured start.
  void restart() noexcept;
  // Where the next frame goes, contiguous: RGB (width * height * 3 bytes)
  // when keypoints run, else grey (width * height).
  uint8_t* input() noexcept { return keypoints_ ? colour_.data() : grey_.data(); }
  bool colour_input() const noexcept { return keypoints_; }
  // Tracks the frame in input().
  void process(uint64_t index, FrameResult& out) noexcept;
  // A frame that could not be read: the estimate is held (TrackStatus::kBadFrame).
  void hold(uint64_t index, FrameResult& out) noexcept;
  // The grey frame last processed.
  kernels::GreyView grey() const noexcept { return grey_.view(); }

 private:
  ImageObserver observer_;
  kernels::EdgeMaps maps_;
  kernels::GreyImage grey_;
  std::vector<uint8_t> colour_;
  bool keypoints_ = false;
  KeypointUse use_ = KeypointUse::kOff;
  KeypointFrontEnd front_;
  KeypointObservation observation_;
  HandTracker tracker_;
  std::optional<PoseRecord> init_;
  std::function<void(uint64_t, const uint8_t*, const kernels::GreyView&, const kernels::EdgeMaps&)> inspect_;
};

// The edge stage's settings for a tracker configuration.
kernels::EdgeParams edge_params_for(const TrackOptions& options);

// Throws InputError when options ask for keypoints and `info` is not colour.
void require_colour_for_keypoints(const TrackOptions& options, const platform::SourceInfo& info);

// Runs `input` to its end through `writer`. `input.init` must be set (or the
// automatic initialisation takes over, engine/tracker/auto_init.hpp).
TrackSummary track_sequential(TrackInput& input, const space::ConfigurationSpace& space, const TrackOptions& options,
                              ResultSink& writer);

}  // namespace handcap
