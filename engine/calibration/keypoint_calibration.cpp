#include "engine/calibration/keypoint_calibration.hpp"

#include <algorithm>
#include <vector>

#include <Eigen/LU>
#include <Eigen/SVD>

#include "engine/pose/planar_pose.hpp"
#include "engine/tracker/keypoint_fit.hpp"

namespace handcap::calibration {

namespace {

constexpr int kPalm = static_cast<int>(kPalmKeypoints.size());

std::array<Eigen::Vector2d, kPalm> palm_points(const HandModel& m) {
  std::array<Eigen::Vector2d, kPalm> p;
  for (int i = 0; i < kPalm; ++i) {
    const int k = kPalmKeypoints[static_cast<size_t>(i)];
    p[static_cast<size_t>(i)] = k == 0 ? m.wrist : m.fingers[static_cast<size_t>((k - 1) / 4)].base;
  }
  return p;
}

void set_palm_points(HandModel& m, const std::array<Eigen::Vector2d, kPalm>& p) {
  // The affine map old -> new palm points moves the outline with them.
  const auto old = palm_points(m);
  AffineFit fit;
  if (fit_planar_affine(old.data(), p.data(), nullptr, kPalm, Factorization::kKnownShape, fit) == PoseStatus::kOk)
    for (Eigen::Vector2d& v : m.palm_polygon) v = fit.B * (v - fit.model_centroid) + fit.image_centroid;
  for (int i = 0; i < kPalm; ++i) {
    const int k = kPalmKeypoints[static_cast<size_t>(i)];
    if (k == 0)
      m.wrist = p[static_cast<size_t>(i)];
    else
      m.fingers[static_cast<size_t>((k - 1) / 4)].base = p[static_cast<size_t>(i)];
  }
}

double median(std::vector<double>& v) {
  std::sort(v.begin(), v.end());
  const size_t n = v.size();
  return n % 2 ? v[n / 2] : 0.5 * (v[n / 2 - 1] + v[n / 2]);
}

}  // namespace

bool KeypointCalibration::add(const KeypointObservation& kp, double min_weight) noexcept {
  if (count_ >= kCapacity || !kp.hand) return false;
  for (const double w : kp.weight)
    if (!(w >= min_weight)) return false;
  for (const auto& p : kp.uv)
    if (!p.allFinite()) return false;
  frames_[static_cast<size_t>(count_++)] = kp;
  return true;
}

HandModel KeypointCalibration::fit() const {
  HandModel m = start_;
  if (count_ < 3) return m;
  // Palm points, two rounds.
  for (int round = 0; round < 2; ++round) {
    const auto model_pts = palm_points(m);
    std::array<Eigen::Vector2d, kPalm> sum;
    sum.fill(Eigen::Vector2d::Zero());
    double wsum = 0;
    for (int f = 0; f < count_; ++f) {
      const KeypointObservation& kp = frames_[static_cast<size_t>(f)];
      std::array<Eigen::Vector2d, kPalm> img;
      for (int i = 0; i < kPalm; ++i) img[static_cast<size_t>(i)] = kp.uv[static_cast<size_t>(kPalmKeypoints[static_cast<size_t>(i)])];
      AffineFit fit;
      if (fit_planar_affine(model_pts.data(), img.data(), nullptr, kPalm, Factorization::kKnownShape, fit) != PoseStatus::kOk)
        continue;
      // Conditioning: ratio of B's singular values (1: the palm faces the camera).
      const Eigen::JacobiSVD<Eigen::Matrix2d> svd(fit.B);
      const double s0 = svd.singularValues()(0), s1 = svd.singularValues()(1);
      if (!(s0 > 0) || s1 / s0 < 0.3) continue;
      const double w = s1 / s0;
      const Eigen::Matrix2d inv = fit.B.inverse();
      for (int i = 0; i < kPalm; ++i)
        sum[static_cast<size_t>(i)] += w * (inv * (img[static_cast<size_t>(i)] - fit.image_centroid) + fit.model_centroid);
      wsum += w;
    }
    if (wsum <= 0) break;
    for (auto& p : sum) p /= wsum;
    set_palm_points(m, sum);
  }
  // Segment lengths.
  for (int f = 0; f < kFingers; ++f) {
    for (int k = 0; k < 3; ++k) {
      std::vector<double> lengths;
      for (int i = 0; i < count_; ++i) {
        const KeypointObservation& kp = frames_[static_cast<size_t>(i)];
        KeypointPose pose;
        if (pose_from_keypoints(m, kp, pose) != PoseStatus::kOk || !(pose.pose.s > 0)) continue;
        const int a = 1 + 4 * f + k, b = a + 1;
        const Eigen::Vector2d duv = kp.uv[static_cast<size_t>(b)] - kp.uv[static_cast<size_t>(a)];
        const double dz = kp.depth[static_cast<size_t>(b)] - kp.depth[static_cast<size_t>(a)];
        lengths.push_back(std::sqrt(duv.squaredNorm() + dz * dz) / pose.pose.s);
      }
      if (lengths.size() < 3) continue;
      double& len = m.fingers[static_cast<size_t>(f)].lengths[static_cast<size_t>(k)];
      const double base = start_.fingers[static_cast<size_t>(f)].lengths[static_cast<size_t>(k)];
      len = std::clamp(median(lengths), 0.6 * base, 1.6 * base);
    }
  }
  return m;
}

}  // namespace handcap::calibration
