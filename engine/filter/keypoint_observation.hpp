// Learned keypoints of one frame as observations for the tracker (issue
// "Real hands in real video"): the 21 points of the landmark network
// (engine/keypoints/hand_landmarker.hpp) with a weight each. The tracker uses
// them three ways (HandTracker::set_keypoints):
//   - the palm's point correspondences (wrist, thumb base, four finger bases)
//     for the pose by factorization and the Appendix (paper section 3.1);
//   - extra points in the likelihood beside edges and silhouette (eq. 8, as
//     section 5 uses the fingertips);
//   - a start, and a restart after a loss, from any posture
//     (engine/tracker/keypoint_fit.hpp).
#pragma once

#include <array>

#include <Eigen/Core>

#include "engine/model/hand_model.hpp"

namespace handcap {

struct KeypointObservation {
  bool hand = false;  // the network found a hand; false: the other fields mean nothing
  std::array<Eigen::Vector2d, kKeypoints> uv = zero_vectors<Eigen::Vector2d, kKeypoints>();  // px, docs/formats.md image frame
  // Depth relative to the other keypoints, in px of the image scale (larger
  // is farther), the network's estimate: only differences are meaningful.
  std::array<double, kKeypoints> depth{};
  std::array<double, kKeypoints> weight{};  // >= 0; 0: not observed
  // The network's metric 3-D keypoints (mm), axes as the camera's (x right,
  // y down, z away), origin anywhere: the hand's shape and orientation
  // without the projection. Valid when `world_valid`.
  std::array<Eigen::Vector3d, kKeypoints> world = zero_vectors<Eigen::Vector3d, kKeypoints>();
  bool world_valid = false;
};

}  // namespace handcap
