// Global hand pose and the scaled orthographic camera (formats.md section 1;
// paper section 3.1 writes it as t3 m = A x + t with s = 1 / t3).
#pragma once

#include <Eigen/Core>
#include <Eigen/Geometry>

namespace handcap {

struct Pose {
  Eigen::Matrix3d R = Eigen::Vector3d(1.0, -1.0, -1.0).asDiagonal();  // hand -> camera, proper rotation
  double tx = 0.0;  // px, image of the palm centre
  double ty = 0.0;  // px
  double s = 1.0;   // px per mm
};

// R of a palm facing the camera with the fingers up in the image.
inline Eigen::Matrix3d palm_facing_rotation() { return Eigen::Vector3d(1.0, -1.0, -1.0).asDiagonal(); }

// (u, v) = s * (R Xh).xy + (tx, ty)
inline Eigen::Vector2d project(const Pose& pose, const Eigen::Vector3d& xh) {
  const Eigen::Vector3d xc = pose.R * xh;
  return {pose.s * xc.x() + pose.tx, pose.s * xc.y() + pose.ty};
}

// depth = (R Xh).z, larger is farther from the camera.
inline double depth(const Pose& pose, const Eigen::Vector3d& xh) { return pose.R.row(2).dot(xh); }

// Unit quaternion (Hamilton, w first) of a rotation matrix, with w >= 0.
Eigen::Quaterniond quaternion_from_rotation(const Eigen::Matrix3d& R);
// Rotation matrix of a quaternion; the quaternion is normalised first.
Eigen::Matrix3d rotation_from_quaternion(const Eigen::Quaterniond& q);

// psi = atan2(R[0][1], -R[1][1]) in degrees: image direction of the hand's +y.
double in_plane_rotation_deg(const Eigen::Matrix3d& R);
// Angle of the rotation Ra^T Rb in degrees (the spec's 3-D rotation error).
double rotation_angle_between_deg(const Eigen::Matrix3d& Ra, const Eigen::Matrix3d& Rb);
// Wraps an angle in degrees to (-180, 180].
double wrap_deg(double a);

// R = Rz(psi) * Rx(tilt_x) * Ry(tilt_y) * palm_facing_rotation(): an in-plane turn
// by psi (positive toward the image's right, formats.md) after tilts about the
// camera x and y axes.
Eigen::Matrix3d rotation_from_angles_deg(double psi, double tilt_x, double tilt_y);

// Nearest proper rotation (SVD projection) of a 3x3 matrix.
Eigen::Matrix3d nearest_rotation(const Eigen::Matrix3d& M);

inline constexpr double kDegPerRad = 57.295779513082320876798154814105;
inline constexpr double kRadPerDeg = 0.017453292519943295769236907684886;

}  // namespace handcap
