#include "engine/pose/pose_refine.hpp"

#include <cmath>

#include <Eigen/Cholesky>
#include <Eigen/Geometry>

namespace handcap {

namespace {

using Vector6d = Eigen::Matrix<double, 6, 1>;
using Matrix6d = Eigen::Matrix<double, 6, 6>;

// Normal equations of the linearised residuals at `pose`. Parameters:
// delta (3, rotation vector in the camera frame), ds, dtx, dty. With Y = R X,
// r = s Y.xy + t - m and R' = exp([delta]x) R, Y' ~ Y + delta x Y, so
// dr/ddelta = s * rows 0-1 of -[Y]x, dr/ds = Y.xy, dr/dt = I.
double accumulate(const Eigen::Vector3d* model, const Eigen::Vector2d* image, const double* weights, int n,
                  const Pose& pose, Matrix6d& JtJ, Vector6d& Jtr) noexcept {
  JtJ.setZero();
  Jtr.setZero();
  double cost = 0.0;
  for (int i = 0; i < n; ++i) {
    const double w = weights ? weights[i] : 1.0;
    if (!(w > 0.0)) continue;
    const Eigen::Vector3d Y = pose.R * model[i];
    const Eigen::Vector2d r(pose.s * Y.x() + pose.tx - image[i].x(), pose.s * Y.y() + pose.ty - image[i].y());
    Eigen::Matrix<double, 2, 6> J;
    J << 0.0, pose.s * Y.z(), -pose.s * Y.y(), Y.x(), 1.0, 0.0,  //
        -pose.s * Y.z(), 0.0, pose.s * Y.x(), Y.y(), 0.0, 1.0;
    JtJ.noalias() += w * J.transpose() * J;
    Jtr.noalias() += w * J.transpose() * r;
    cost += w * r.squaredNorm();
  }
  return cost;
}

Pose apply_step(const Pose& pose, const Vector6d& step) noexcept {
  Pose p = pose;
  const Eigen::Vector3d delta = step.head<3>();
  const double angle = delta.norm();
  if (angle > 0.0) p.R = Eigen::AngleAxisd(angle, delta / angle).toRotationMatrix() * pose.R;
  p.s = pose.s + step(3);
  p.tx = pose.tx + step(4);
  p.ty = pose.ty + step(5);
  return p;
}

}  // namespace

double reprojection_cost(const Eigen::Vector3d* model, const Eigen::Vector2d* image, const double* weights, int n,
                         const Pose& pose) noexcept {
  double cost = 0.0;
  for (int i = 0; i < n; ++i) {
    const double w = weights ? weights[i] : 1.0;
    if (!(w > 0.0)) continue;
    cost += w * (project(pose, model[i]) - image[i]).squaredNorm();
  }
  return cost;
}

PoseStatus refine_pose(const Eigen::Vector3d* model, const Eigen::Vector2d* image, const double* weights, int n,
                       const RefineParams& params, Pose& pose, RefineReport& report) noexcept {
  report = RefineReport{};
  if (!pose.R.allFinite() || !std::isfinite(pose.s) || !std::isfinite(pose.tx) || !std::isfinite(pose.ty))
    return PoseStatus::kNonFinite;
  int used = 0;
  for (int i = 0; i < n; ++i) {
    const double w = weights ? weights[i] : 1.0;
    if (std::isnan(w)) return PoseStatus::kNonFinite;
    if (!(w > 0.0)) continue;
    if (!std::isfinite(w) || !model[i].allFinite() || !image[i].allFinite()) return PoseStatus::kNonFinite;
    ++used;
  }
  if (used < 3) return PoseStatus::kTooFewPoints;

  Matrix6d JtJ;
  Vector6d Jtr;
  double cost = accumulate(model, image, weights, n, pose, JtJ, Jtr);
  report.initial_cost = cost;
  double lambda = params.initial_lambda * std::max(1e-12, JtJ.trace() / 6.0);
  for (int it = 0; it < params.max_iterations; ++it) {
    report.iterations = it + 1;
    // Marquardt damping on the diagonal: scale-aware in each parameter (radians,
    // px per mm, px have very different magnitudes), plus a small floor so the
    // gauge directions of a frontal palm (tilt unobservable to first order)
    // stay regular.
    Matrix6d H = JtJ;
    for (int k = 0; k < 6; ++k) H(k, k) += lambda * std::max(JtJ(k, k), 1e-9 * JtJ.trace());
    const Vector6d step = -H.ldlt().solve(Jtr);
    if (!step.allFinite()) break;
    const Pose trial = apply_step(pose, step);
    if (!(trial.s > 0.0)) {
      lambda *= 10.0;
      continue;
    }
    Matrix6d JtJ_t;
    Vector6d Jtr_t;
    const double trial_cost = accumulate(model, image, weights, n, trial, JtJ_t, Jtr_t);
    if (trial_cost < cost) {
      const double decrease = cost - trial_cost;
      pose = trial;
      JtJ = JtJ_t;
      Jtr = Jtr_t;
      cost = trial_cost;
      lambda = std::max(lambda * 0.1, 1e-15);
      if (decrease <= params.min_relative_decrease * (cost + 1e-300)) break;
    } else {
      lambda *= 10.0;
      if (lambda > 1e12) break;
    }
  }
  // Keep R exactly orthonormal after repeated products.
  pose.R = nearest_rotation(pose.R);
  report.cost = cost;
  return PoseStatus::kOk;
}

}  // namespace handcap
