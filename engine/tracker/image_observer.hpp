// The image observations of one frame (the pipeline's edge stage): what the
// palm ICP (paper 3.2) and the likelihood (4.2, eq. 8) read, in
// kernels::EdgeMaps.
//   - Clean background (the paper's setting, 6.1), or no hand found by the
//     learned keypoints: the silhouette against the frame border's
//     background and Canny from its noise (EdgeExtractor::process).
//   - Real scenes (beyond the paper; colour frames and keypoints in use):
//     the keypoints place the hand (kernels::HandRegion), a hand-colour model
//     learned there and kept up to date gives P(hand) per pixel, the
//     silhouette is its majority cut at the wrist, and the edges are found
//     in the hand's box with thresholds from that box alone
//     (EdgeExtractor::process_scene). The model learns from frames where the
//     network is sure of the hand (presence >= learn_min_presence) and holds
//     still otherwise; the tracker's own state is not used, so that the
//     stage can run ahead of it in the pipeline.
// Lifecycle: configure() (allocates), prepare() per EdgeMaps, observe() per
// frame in frame order (no allocation, never throws), restart() forgets the
// colour model. One observer per stream.
#pragma once

#include "engine/filter/keypoint_observation.hpp"
#include "kernels/colour/hand_colour.hpp"
#include "kernels/edges/edge_extractor.hpp"

namespace handcap {

struct SceneParams {
  bool colour_silhouette = true;  // false: the clean-background path on every frame
  kernels::HandColourParams colour;
  double learn_min_presence = 0.8;  // hand presence (the keypoints' weight) a frame needs to teach the colour model
  float region_margin = 0.35f;      // roi around the keypoints' hull, in hand sizes (wrist to middle MCP)
  // Canny in the hand's box (kernels::EdgeParams::scene_edge_quantile, scene_low_ratio).
  float edge_quantile = 0.85f;
  float edge_low_ratio = 0.5f;
  int colour_edge_contrast = 64;  // kernels::EdgeParams::colour_edge_contrast
};

class ImageObserver {
 public:
  // `colour_frames`: observe() gets RGB frames (the keypoints run).
  void configure(int width, int height, const kernels::EdgeParams& edges, const SceneParams& scene, bool colour_frames);
  void prepare(kernels::EdgeMaps& maps) const { extractor_.prepare(maps); }
  void restart() noexcept { colour_.reset(); }
  // `rgb`: the frame (width * height * 3, contiguous), read only when
  // configured for colour; `keypoints`: this frame's (or null), read only
  // then too.
  kernels::EdgeStatus observe(const uint8_t* rgb, const kernels::GreyView& grey, const KeypointObservation* keypoints,
                              kernels::EdgeMaps& out) noexcept;
  const kernels::HandColourModel& colour_model() const noexcept { return colour_; }
  const kernels::HandRegion& region() const noexcept { return region_; }  // of the last scene frame

 private:
  kernels::EdgeExtractor extractor_;
  kernels::HandColourModel colour_;
  kernels::HandRegion region_;
  SceneParams scene_;
  bool colour_frames_ = false;
};

}  // namespace handcap
