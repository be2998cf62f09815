#include "engine/tracker/keypoint_fit.hpp"

#include <algorithm>
#include <cmath>

#include <Eigen/Geometry>

namespace handcap {

const char* to_string(KeypointUse use) noexcept {
  switch (use) {
    case KeypointUse::kOff: return "off";
    case KeypointUse::kInit: return "init";
    case KeypointUse::kFull: return "on";
  }
  return "?";
}

namespace {

Eigen::Vector2d palm_point(const HandModel& model, int keypoint) noexcept {
  return keypoint == 0 ? model.wrist : model.fingers[static_cast<size_t>((keypoint - 1) / 4)].base;
}

// Sum of squared differences between the centred depths a pose predicts for
// the palm points (px) and the observed ones.
double depth_mismatch(const HandModel& model, const Pose& pose, const KeypointObservation& kp) noexcept {
  double pred[6], obs[6], wsum = 0, pm = 0, om = 0;
  for (int i = 0; i < 6; ++i) {
    const int k = kPalmKeypoints[static_cast<size_t>(i)];
    const Eigen::Vector2d x = palm_point(model, k);
    pred[i] = pose.s * depth(pose, Eigen::Vector3d(x.x(), x.y(), 0.0));
    obs[i] = kp.depth[static_cast<size_t>(k)];
    const double w = kp.weight[static_cast<size_t>(k)];
    wsum += w;
    pm += w * pred[i];
    om += w * obs[i];
  }
  if (wsum <= 0) return 0;
  pm /= wsum;
  om /= wsum;
  double e = 0;
  for (int i = 0; i < 6; ++i) {
    const double d = (pred[i] - pm) - (obs[i] - om);
    e += kp.weight[static_cast<size_t>(kPalmKeypoints[static_cast<size_t>(i)])] * d * d;
  }
  return e;
}

double wrap_rad(double a) noexcept { return std::remainder(a, 2 * 3.14159265358979323846); }

// The similarity that takes the model's palm points (hand frame, z = 0) onto
// the network's metric ones: world = c R x + t (Umeyama's least squares).
// False when the palm points do not span the plane.
bool palm_to_world(const HandModel& model, const KeypointObservation& kp, Eigen::Matrix4d& T) noexcept {
  Eigen::Matrix<double, 3, 6> src, dst;
  for (int i = 0; i < 6; ++i) {
    const int k = kPalmKeypoints[static_cast<size_t>(i)];
    const Eigen::Vector2d x = palm_point(model, k);
    src.col(i) = Eigen::Vector3d(x.x(), x.y(), 0.0);
    dst.col(i) = kp.world[static_cast<size_t>(k)];
  }
  if (!dst.allFinite()) return false;
  T = Eigen::umeyama(src, dst, true);
  return T.allFinite() && T.topLeftCorner<3, 3>().determinant() > 1e-9;
}

}  // namespace

PoseStatus pose_from_keypoints(const HandModel& model, const KeypointObservation& kp, KeypointPose& out) noexcept {
  std::array<Eigen::Vector2d, 6> m, im;
  std::array<double, 6> w{};
  for (size_t i = 0; i < kPalmKeypoints.size(); ++i) {
    const int k = kPalmKeypoints[i];
    m[i] = palm_point(model, k);
    im[i] = kp.uv[static_cast<size_t>(k)];
    w[i] = kp.hand ? kp.weight[static_cast<size_t>(k)] : 0.0;
  }
  PlanarPoseSolution sol;
  const PoseStatus st = solve_planar_pose(m.data(), im.data(), w.data(), 6, sol);
  if (st != PoseStatus::kOk) return st;
  // The tilt branch: the one nearer the rotation of the network's metric
  // palm, else the one whose depths agree better with the network's.
  out.metric = kp.world_valid && palm_to_world(model, kp, out.world_from_palm);
  bool second;
  if (out.metric) {
    const Eigen::Matrix3d cR = out.world_from_palm.topLeftCorner<3, 3>();
    second = closest_candidate(sol.candidates, cR / std::cbrt(cR.determinant())) == 1;
  } else {
    second = depth_mismatch(model, sol.candidates[1], kp) < depth_mismatch(model, sol.candidates[0], kp);
  }
  out.pose = sol.candidates[second ? 1 : 0];
  out.alternative = sol.candidates[second ? 0 : 1];
  return PoseStatus::kOk;
}

JointAngles joints_from_keypoints(const HandModel& model, const KeypointPose& fit,
                                  const KeypointObservation& kp) noexcept {
  JointAngles joints{};
  const Pose& pose = fit.pose;
  if (!kp.hand || !(pose.s > 0)) return clamp_to_limits(model, joints);
  // Keypoint k in the hand frame: from the network's metric keypoints through
  // the palm's similarity; without them, the image offset from the palm
  // centre over s and the depth relative to the wrist's model depth.
  const bool metric = fit.metric;
  const Eigen::Matrix4d& T = fit.world_from_palm;
  const Eigen::Matrix3d to_hand =
      metric ? Eigen::Matrix3d(T.topLeftCorner<3, 3>().inverse()) : Eigen::Matrix3d::Identity();
  const Eigen::Vector3d wrist(model.wrist.x(), model.wrist.y(), 0.0);
  const double wrist_depth = depth(pose, wrist);
  auto lift = [&](int k) {
    if (metric) return Eigen::Vector3d(to_hand * (kp.world[static_cast<size_t>(k)] - T.topRightCorner<3, 1>()));
    const Eigen::Vector2d& uv = kp.uv[static_cast<size_t>(k)];
    const Eigen::Vector3d c((uv.x() - pose.tx) / pose.s, (uv.y() - pose.ty) / pose.s,
                            (kp.depth[static_cast<size_t>(k)] - kp.depth[0]) / pose.s + wrist_depth);
    return Eigen::Vector3d(pose.R.transpose() * c);
  };
  const Eigen::Vector3d z(0, 0, 1);
  for (int f = 0; f < kFingers; ++f) {
    const FingerModel& fm = model.fingers[static_cast<size_t>(f)];
    const Eigen::Vector3d base(fm.base.x(), fm.base.y(), 0.0);
    std::array<Eigen::Vector3d, 3> d;
    Eigen::Vector3d prev = base;
    bool ok = true;
    for (int k = 0; k < 3; ++k) {
      const Eigen::Vector3d p = lift(2 + 4 * f + k);
      d[static_cast<size_t>(k)] = p - prev;
      const double n = d[static_cast<size_t>(k)].norm();
      if (!(n > 1e-6)) ok = false;
      else d[static_cast<size_t>(k)] /= n;
      prev = p;
    }
    if (!ok) continue;
    // Abduction: the one whose flexion plane holds the first segment best.
    const JointLimit abd_lim = fm.limits[kAbd];
    double best_abd = 0, best_res = 1e300;
    const double tw = fm.twist_deg * kRadPerDeg;
    auto plane = [&](double abd_deg, Eigen::Vector3d& u, Eigen::Vector3d& n) {
      const double a = (fm.rest_angle_deg + abd_deg) * kRadPerDeg;
      u = Eigen::Vector3d(std::sin(a), std::cos(a), 0.0);
      const Eigen::Vector3d l = u.cross(z);
      n = std::cos(tw) * z + std::sin(tw) * l;
    };
    for (double abd = abd_lim.lo; abd <= abd_lim.hi + 1e-9; abd += 0.5) {
      Eigen::Vector3d u, n;
      plane(abd, u, n);
      const double off = std::abs(d[0].dot(u.cross(n)));
      // Prefer flexions within range: a segment pointing backwards (cos < 0) is penalised.
      const double res = off + (d[0].dot(u) < 0 ? 1.0 : 0.0);
      if (res < best_res) {
        best_res = res;
        best_abd = abd;
      }
    }
    Eigen::Vector3d u, n;
    plane(best_abd, u, n);
    double total[3];  // T_k of the forward kinematics
    for (int k = 0; k < 3; ++k)
      total[k] = std::atan2(d[static_cast<size_t>(k)].dot(n), d[static_cast<size_t>(k)].dot(u));
    joints[static_cast<size_t>(joint_index(f, kFlex1))] = total[0] * kDegPerRad;
    joints[static_cast<size_t>(joint_index(f, kAbd))] = best_abd;
    joints[static_cast<size_t>(joint_index(f, kFlex2))] = wrap_rad(total[1] - total[0]) * kDegPerRad;
    joints[static_cast<size_t>(joint_index(f, kFlex3))] = wrap_rad(total[2] - total[1]) * kDegPerRad;
  }
  return clamp_to_limits(model, joints);
}

}  // namespace handcap
