#include "engine/model/kinematics.hpp"

#include <cmath>

namespace handcap {

void forward_kinematics_finger(const HandModel& model, const JointAngles& joints, int f, HandGeometry& out) {
  const Eigen::Vector3d z(0, 0, 1);
  const FingerModel& fm = model.fingers[f];
  // formats.md section 2, "Forward kinematics (must match exactly)".
  const double a = (fm.rest_angle_deg + joints[joint_index(f, kAbd)]) * kRadPerDeg;
  const Eigen::Vector3d u(std::sin(a), std::cos(a), 0.0);
  const Eigen::Vector3d l = u.cross(z);  // (cos a, -sin a, 0)
  const double tw = fm.twist_deg * kRadPerDeg;
  const Eigen::Vector3d n = std::cos(tw) * z + std::sin(tw) * l;
  const Eigen::Vector3d w = u.cross(n);
  const double T1 = joints[joint_index(f, kFlex1)] * kRadPerDeg;
  const double T2 = T1 + joints[joint_index(f, kFlex2)] * kRadPerDeg;
  const double T3 = T2 + joints[joint_index(f, kFlex3)] * kRadPerDeg;
  const double T[3] = {T1, T2, T3};
  Eigen::Vector3d p(fm.base.x(), fm.base.y(), 0.0);
  out.keypoints[1 + 4 * f] = p;
  for (int k = 0; k < 3; ++k) {
    const double c = std::cos(T[k]), sn = std::sin(T[k]);
    const Eigen::Vector3d d = c * u + sn * n;
    const Eigen::Vector3d q = p + fm.lengths[k] * d;
    PatchGeometry& patch = out.patches[patch_index(f, k)];
    patch.start = p;
    patch.end = q;
    patch.direction = d;
    patch.width_axis = w;
    patch.normal = -sn * u + c * n;
    patch.width = fm.widths[k];
    const Eigen::Vector3d half = 0.5 * fm.widths[k] * w;
    patch.corners = {p - half, q - half, q + half, p + half};
    out.keypoints[2 + 4 * f + k] = q;
    p = q;
  }
}

void forward_kinematics(const HandModel& model, const JointAngles& joints, HandGeometry& out) {
  out.keypoints[0] = Eigen::Vector3d(model.wrist.x(), model.wrist.y(), 0.0);
  for (int f = 0; f < kFingers; ++f) forward_kinematics_finger(model, joints, f, out);
}

HandGeometry forward_kinematics(const HandModel& model, const JointAngles& joints) {
  HandGeometry g;
  forward_kinematics(model, joints, g);
  return g;
}

std::array<Eigen::Vector2d, kKeypoints> project_keypoints(const HandModel& model, const Pose& pose,
                                                          const JointAngles& joints) {
  const HandGeometry g = forward_kinematics(model, joints);
  std::array<Eigen::Vector2d, kKeypoints> out;
  for (int i = 0; i < kKeypoints; ++i) out[i] = project(pose, g.keypoints[i]);
  return out;
}

}  // namespace handcap
