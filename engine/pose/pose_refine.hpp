// Refinement of a global pose on 3-D <-> 2-D correspondences (paper section 5:
// the palm contour plus "extra feature points such as the fingertip locations").
// Levenberg-Marquardt on the weighted reprojection error of the scaled
// orthographic camera (docs/formats.md section 1) over (R, s, tx, ty). Unlike
// the planar solution (planar_pose.hpp), off-plane points make the two tilt
// candidates project differently, so the lower final cost picks the branch.
#pragma once

#include <Eigen/Core>

#include "engine/model/pose.hpp"
#include "engine/pose/planar_pose.hpp"

namespace handcap {

struct RefineParams {
  int max_iterations = 8;       // LM steps (accepted or not): bounded latency
  double initial_lambda = 1e-3;  // damping, relative to the mean diagonal of J^T J
  double min_relative_decrease = 1e-10;  // stop when the cost stops improving
};

struct RefineReport {
  double initial_cost = 0.0;  // sum w |r|^2 (px^2) before
  double cost = 0.0;          // after
  int iterations = 0;
};

// Weighted cost  sum_i w_i |P(pose, X_i) - m_i|^2  (w_i <= 0 skipped).
double reprojection_cost(const Eigen::Vector3d* model, const Eigen::Vector2d* image, const double* weights, int n,
                         const Pose& pose) noexcept;

// Refines `pose` in place. R is updated multiplicatively, R <- exp([delta]x) R,
// so it stays a proper rotation; s stays > 0. Returns kTooFewPoints when fewer
// than 3 points have weight > 0, kNonFinite on NaN input (pose unchanged).
// No allocation.
PoseStatus refine_pose(const Eigen::Vector3d* model, const Eigen::Vector2d* image, const double* weights, int n,
                       const RefineParams& params, Pose& pose, RefineReport& report) noexcept;

}  // namespace handcap
