// Automatic initialisation (beyond the paper, which initialises by hand and
// names automatic initialisation as future work; section 7).
//
// On a clean background, the frame's silhouette is compared with the model's
// open hand facing the camera: its area gives the scale, its centroid the
// position and its principal axis the in-plane rotation (two candidates,
// fingers up or down); a small local search on the likelihood of the open
// hand and the palm ICP of section 3 refine the pose, and the hand is
// accepted when the fitted open hand explains the silhouette (IoU).
#pragma once

#include <cstdint>

#include "engine/filter/hand_likelihood.hpp"
#include "engine/model/hand_model.hpp"
#include "engine/model/hand_raster.hpp"
#include "engine/model/pose.hpp"
#include "kernels/edges/edge_maps.hpp"

namespace handcap {

struct AutoInitParams {
  double min_iou = 0.80;          // the open hand must explain the silhouette this well
  double reacquire_iou = 0.55;    // after a loss: the last good posture placed this well is tried
  double accept_iou = 0.70;       // a search succeeds when the tracked estimate explains this much
  double search_psi_deg = 12.0;   // local search around the moment estimate
  double search_scale = 0.08;
  int search_rounds = 3;
};

struct FoundHand {
  Pose pose;
  double iou = 0.0;
};

class HandFinder {
 public:
  // Sizes the model raster (allocates).
  void configure(const HandModel& model, const JointAngles& open_joints, const AutoInitParams& params);
  // Places the hand with posture `joints`, facing the camera, on the frame's
  // silhouette (the likelihood must have prepare_frame()d these maps); true
  // when the fitted hand explains the silhouette (IoU >= min_iou). With the
  // open posture this is the automatic initialisation; with the last good
  // posture, the re-acquisition after a loss. No allocation.
  bool fit(const kernels::EdgeMaps& maps, const JointAngles& joints, HandLikelihood& likelihood, int slot,
           FoundHand& out) noexcept;
  bool find_open_hand(const kernels::EdgeMaps& maps, HandLikelihood& likelihood, int slot, FoundHand& out) noexcept {
    return fit(maps, open_, likelihood, slot, out);
  }
  const JointAngles& open_joints() const noexcept { return open_; }

 private:
  struct ModelMoments {
    double area_mm2 = 0.0;
    Eigen::Vector2d centroid_mm = Eigen::Vector2d::Zero();
    double axis_deg = 0.0;  // major axis of the silhouette, from +y toward +x
  };
  ModelMoments model_moments(const JointAngles& joints) noexcept;

  HandModel model_;
  JointAngles open_{};
  AutoInitParams params_;
  HandRasterizer rasterizer_;
  kernels::DepthRaster raster_;  // the hand facing the camera at kModelScale px/mm
  Pose raster_pose_;
  std::vector<uint8_t> mask_;
};

// Silhouette moments of a byte mask within a box: area, centroid, major axis
// angle (degrees, image coordinates: from "up" (-v) toward +u, in (-90, 90]).
struct SilhouetteMoments {
  double area = 0.0;
  Eigen::Vector2d centroid = Eigen::Vector2d::Zero();
  double axis_deg = 0.0;
  double elongation = 1.0;  // sqrt of the eigenvalue ratio (>= 1)
};
SilhouetteMoments silhouette_moments(const uint8_t* mask, int stride, const kernels::PixelBox& box) noexcept;

}  // namespace handcap
