#include "engine/model/pose.hpp"

#include <cmath>

#include <Eigen/SVD>

namespace handcap {

Eigen::Quaterniond quaternion_from_rotation(const Eigen::Matrix3d& R) {
  Eigen::Quaterniond q(R);
  q.normalize();
  if (q.w() < 0) q.coeffs() = -q.coeffs();
  return q;
}

Eigen::Matrix3d rotation_from_quaternion(const Eigen::Quaterniond& q) { return q.normalized().toRotationMatrix(); }

double in_plane_rotation_deg(const Eigen::Matrix3d& R) { return std::atan2(R(0, 1), -R(1, 1)) * kDegPerRad; }

double rotation_angle_between_deg(const Eigen::Matrix3d& Ra, const Eigen::Matrix3d& Rb) {
  const Eigen::Matrix3d D = Ra.transpose() * Rb;
  // Robust angle: atan2(|axis part|, cos part) avoids acos' loss of precision near 0.
  const Eigen::Vector3d axis(D(2, 1) - D(1, 2), D(0, 2) - D(2, 0), D(1, 0) - D(0, 1));
  const double c = (D.trace() - 1.0) * 0.5;
  return std::atan2(0.5 * axis.norm(), c) * kDegPerRad;
}

double wrap_deg(double a) {
  a = std::fmod(a, 360.0);
  if (a <= -180.0) a += 360.0;
  if (a > 180.0) a -= 360.0;
  return a;
}

Eigen::Matrix3d rotation_from_angles_deg(double psi, double tilt_x, double tilt_y) {
  const Eigen::Matrix3d Rz = Eigen::AngleAxisd(psi * kRadPerDeg, Eigen::Vector3d::UnitZ()).toRotationMatrix();
  const Eigen::Matrix3d Rx = Eigen::AngleAxisd(tilt_x * kRadPerDeg, Eigen::Vector3d::UnitX()).toRotationMatrix();
  const Eigen::Matrix3d Ry = Eigen::AngleAxisd(tilt_y * kRadPerDeg, Eigen::Vector3d::UnitY()).toRotationMatrix();
  return Rz * Rx * Ry * palm_facing_rotation();
}

Eigen::Matrix3d nearest_rotation(const Eigen::Matrix3d& M) {
  Eigen::JacobiSVD<Eigen::Matrix3d> svd(M, Eigen::ComputeFullU | Eigen::ComputeFullV);
  Eigen::Matrix3d U = svd.matrixU();
  const Eigen::Matrix3d V = svd.matrixV();
  if ((U * V.transpose()).determinant() < 0) U.col(2) = -U.col(2);
  return U * V.transpose();
}

}  // namespace handcap
