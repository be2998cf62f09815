#include "engine/pose/palm_pose_estimator.hpp"

#include <array>
#include <cmath>
#include <stdexcept>
#include <utility>

namespace handcap {

namespace {
bool finite_pose(const Pose& p) {
  return p.R.allFinite() && std::isfinite(p.s) && std::isfinite(p.tx) && std::isfinite(p.ty);
}

// The other tilt branch of a pose: same s and t, rotation mirrored_tilt
// (planar_pose.hpp), so the palm plane projects exactly as before.
Pose mirrored_branch(const Pose& p) {
  Pose m = p;
  m.R = mirrored_tilt(p.R);
  return m;
}

// Index (0 or 1) of the planar candidate whose rotation is nearer to `R`.
int nearer_branch(const std::array<Pose, 2>& cand, const Eigen::Matrix3d& R) {
  return rotation_angle_between_deg(cand[1].R, R) < rotation_angle_between_deg(cand[0].R, R) ? 1 : 0;
}
}  // namespace

void PalmPoseEstimator::configure(const HandModel& model, int image_width, int image_height,
                                  const PalmPoseParams& params) {
  if (params.max_extra_points < 0) throw std::invalid_argument("max_extra_points must be >= 0");
  if (!(params.extra_weight >= 0.0)) throw std::invalid_argument("extra_weight must be >= 0");
  if (!(params.ambiguity_ratio >= 1.0)) throw std::invalid_argument("ambiguity_ratio must be >= 1");
  params_ = params;
  icp_.configure(model, image_width, image_height, params.icp);
  const std::size_t n = static_cast<std::size_t>(icp_.contour().size());
  usable_.assign(n, 1);
  const std::size_t cap = n + static_cast<std::size_t>(params.max_extra_points);
  model3_.assign(cap, Eigen::Vector3d::Zero());
  image2_.assign(cap, Eigen::Vector2d::Zero());
  weight_.assign(cap, 0.0);
  for (std::size_t j = 0; j < n; ++j)
    model3_[j] = Eigen::Vector3d(icp_.contour().points[j].x(), icp_.contour().points[j].y(), 0.0);
}

void PalmPoseEstimator::compute_usability(const kernels::DepthRaster& labels, const RasterWindow& window,
                                          const Pose& pose, uint8_t* out) const noexcept {
  contour_usability_from_labels(icp_.contour(), labels, window, pose, params_.usability_probe_px,
                                params_.usability_clearance_px, out);
}

PoseStatus PalmPoseEstimator::estimate(const kernels::EdgeMaps& edges, const Pose& prediction,
                                       const kernels::DepthRaster& labels, const RasterWindow& window,
                                       const ExtraPoint* extra, int n_extra, PoseResult& out) noexcept {
  // Not configured or a non-finite prediction: the main overload reports it.
  if (!configured() || !finite_pose(prediction)) return estimate(edges, prediction, nullptr, extra, n_extra, out);
  compute_usability(labels, window, prediction, usable_.data());
  return estimate(edges, prediction, usable_.data(), extra, n_extra, out);
}

PoseStatus PalmPoseEstimator::estimate(const kernels::EdgeMaps& edges, const Pose& prediction, const uint8_t* usable,
                                       const ExtraPoint* extra, int n_extra, PoseResult& out) noexcept {
  out = PoseResult{};
  // A non-finite prediction is not echoed back: the result stays a default pose.
  if (!finite_pose(prediction)) return out.status = PoseStatus::kNonFinite;
  out.pose = prediction;
  out.alternative = prediction;
  if (!configured()) return out.status = PoseStatus::kNotConfigured;
  if (n_extra < 0 || n_extra > params_.max_extra_points || (n_extra > 0 && extra == nullptr))
    return out.status = PoseStatus::kBadInput;

  // The extra points go behind the contour points in the refinement buffers
  // (checked before any work is done).
  const int n = icp_.contour().size();
  int used_extra = 0;
  for (int e = 0; e < n_extra; ++e) {
    const ExtraPoint& x = extra[e];
    const double w = params_.extra_weight * x.weight;
    if (std::isnan(w)) return out.status = PoseStatus::kNonFinite;
    if (!(w > 0.0)) continue;
    if (!x.model.allFinite() || !x.image.allFinite() || !std::isfinite(w)) return out.status = PoseStatus::kNonFinite;
    model3_[n + used_extra] = x.model;
    image2_[n + used_extra] = x.image;
    weight_[n + used_extra] = w;
    ++used_extra;
  }
  out.extra_used = used_extra;

  // 1. ICP on the palm contour (section 3.2).
  IcpReport& icp = icp_report_;
  const PoseStatus st = icp_.run(edges, prediction, usable, icp);
  out.matched = icp.matched;
  out.usable = icp.usable;
  out.iterations = icp.iterations;
  out.converged = icp.converged;
  if (st != PoseStatus::kOk) return out.status = st;
  out.mean_residual_px = icp.mean_residual_px;
  out.observability = icp.observability;

  // 2. Tilt branch by continuity: the candidate closest to the prediction.
  std::array<Pose, 2> cand = icp.solution.candidates;
  int branch = closest_candidate(cand, prediction.R);
  out.choice = BranchChoice::kContinuity;

  // 3. Extra points (section 5): refine both candidates on palm matches +
  // extra points; the lower extra-point cost decides if the gap is clear.
  double extra_cost[2] = {0.0, 0.0};
  if (used_extra > 0) {
    const Eigen::Vector2d* targets = icp_.targets();
    const double* w = icp_.weights();
    for (int j = 0; j < n; ++j) {
      image2_[j] = targets[j];
      weight_[j] = w[j];
    }
    const int total = n + used_extra;
    std::array<Pose, 2> refined = cand;
    bool ok[2] = {false, false};
    for (int k = 0; k < 2; ++k) {
      RefineReport rr;
      ok[k] = refine_pose(model3_.data(), image2_.data(), weight_.data(), total, params_.refine, refined[k], rr) ==
              PoseStatus::kOk;
      extra_cost[k] = reprojection_cost(model3_.data() + n, image2_.data() + n, weight_.data() + n, used_extra,
                                        ok[k] ? refined[k] : cand[k]);
    }
    if (ok[0] && ok[1]) {
      // The refinement is not confined to its branch: off-plane extra points
      // far from where one branch puts them pull it (through the frontal pose)
      // into the other branch's minimum, and both refined poses end up the same
      // pose. The branch that was left has no minimum that explains the extra
      // points; it is represented by the mirror of the pose that took its place
      // (same palm image), so the costs below still compare the two branches and
      // `alternative` stays the other tilt branch.
      const int home0 = nearer_branch(cand, refined[0].R), home1 = nearer_branch(cand, refined[1].R);
      if (home0 == home1) {
        const int home = home0;
        const int k = extra_cost[0] <= extra_cost[1] ? 0 : 1;  // the better of the two (both on `home`)
        refined[home] = refined[k];
        refined[1 - home] = mirrored_branch(refined[k]);
        extra_cost[home] = extra_cost[k];
        extra_cost[1 - home] = reprojection_cost(model3_.data() + n, image2_.data() + n, weight_.data() + n,
                                                 used_extra, refined[1 - home]);
      } else if (home0 == 1) {  // both crossed: swapped
        std::swap(refined[0], refined[1]);
        std::swap(extra_cost[0], extra_cost[1]);
      }
      cand = refined;
      const int better = extra_cost[1] < extra_cost[0] ? 1 : 0;
      const double lo = extra_cost[better], hi = extra_cost[1 - better];
      // Costs are weighted; compare them per unit weight (px^2).
      double wsum = 0.0;
      for (int e = 0; e < used_extra; ++e) wsum += weight_[n + e];
      const double gap_px2 = (hi - lo) / wsum;
      if (hi > params_.ambiguity_ratio * lo && gap_px2 > params_.ambiguity_min_px2) {
        branch = better;
        out.choice = BranchChoice::kExtraPoints;
      } else {
        branch = closest_candidate(cand, prediction.R);
      }
      out.extra_rms_px = std::sqrt(extra_cost[branch] / wsum);
      out.alternative_extra_rms_px = std::sqrt(extra_cost[1 - branch] / wsum);
    }
  }
  out.pose = cand[branch];
  out.alternative = cand[1 - branch];
  out.branch = branch;
  return out.status = PoseStatus::kOk;
}

}  // namespace handcap
