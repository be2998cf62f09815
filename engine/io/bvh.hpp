// BVH motion export of a pose CSV (formats.md sections 1-3) for animation tools
// (Blender's BVH importer, MotionBuilder). docs/sources.md, "BVH export",
// describes the skeleton and the conventions; in short:
//
// World frame: the camera frame turned to the BVH/OpenGL convention, x right,
// y up, z toward the viewer (W = C * camera, C = diag(1, -1, -1)), millimetres.
// A palm facing the camera with the fingers up (R = diag(1,-1,-1)) is then the
// identity: the BVH rest pose is the hand frame of formats.md.
//
// Skeleton (rest pose = the cardboard model at zero joint angles):
//   hand (ROOT, palm centre; 6 channels: position + rotation C * R)
//     wrist (offset = palm.wrist; End Site back at the palm centre)
//     <finger>_<joint1> at p_0 (offset = base)      rotation Rz(-abd) * Rot(w0, flex1)
//       <finger>_<joint2> at p_1 (offset = len1 u0) rotation Rot(w0, flex2)
//         <finger>_<joint3> at p_2 (len2 u0)        rotation Rot(w0, flex3)
//           End Site at p_3, the tip (len3 u0)
// with u0, w0 the finger's pointing and width axes at zero angles (w0 carries
// the thumb's twist: the rest orientation). Joint names follow the CSV columns:
// thumb_cmc, thumb_mcp, thumb_ip; index_mcp, index_pip, index_dip; ...
// Rotations are Euler angles in degrees, channels "Zrotation Xrotation
// Yrotation" (R = Rz * Rx * Ry). For the middle finger (rest angle 0, no twist)
// abduction is exactly the Z channel and flexion the X channel.
//
// Root position: x = (tx - cx) / s, y = (ty - cy) / s (camera frame, mm, at the
// palm's depth; scaled orthography), depth z = depth0 * (s0 / s - 1): under the
// paper's weak perspective s = f / Z, so Z / Z0 = s0 / s; frame 0 is at z = 0
// and depth0 (the palm's distance at frame 0) sets the scale. World = C * that.
#pragma once

#include <optional>
#include <string>
#include <vector>

#include <Eigen/Core>

#include "engine/io/pose_csv.hpp"
#include "engine/model/hand_model.hpp"

namespace handcap {

struct BvhOptions {
  double fps = 30.0;                                  // Frame Time = 1 / fps
  std::optional<Eigen::Vector2d> principal_point;     // (cx, cy) px; default: frame 0's (tx, ty)
  double depth0_mm = 500.0;                           // palm distance at frame 0
};

// R = Rz(zxy[0]) * Rx(zxy[1]) * Ry(zxy[2]), angles in degrees (BVH channel
// order "Zrotation Xrotation Yrotation").
Eigen::Matrix3d rotation_from_euler_zxy_deg(const Eigen::Vector3d& zxy);

// The ZXY Euler angles of R (degrees). Of the two solutions (and their 360
// degree turns) the one nearest `near` is returned, so angle curves stay
// continuous from frame to frame and a flexion past 90 degrees stays one
// channel instead of flipping to (180, 180 - x, 180).
Eigen::Vector3d euler_zxy_deg(const Eigen::Matrix3d& R, const Eigen::Vector3d& near = Eigen::Vector3d::Zero());

// Local rotations (hand frame) of the 15 finger joints, index = patch_index(finger, k):
// k = 0: Rz(-abd) Rot(w0, flex1); k = 1: Rot(w0, flex2); k = 2: Rot(w0, flex3).
std::array<Eigen::Matrix3d, kPatches> bvh_joint_rotations(const HandModel& model, const JointAngles& joints);

// The whole BVH text. Throws InputError when `rows` is empty or a row has s <= 0.
std::string bvh_string(const HandModel& model, const std::vector<PoseRecord>& rows, const BvhOptions& options = {});

// Writes the BVH file ("-": stdout). Throws OutputError / InputError.
void write_bvh(const std::string& path, const HandModel& model, const std::vector<PoseRecord>& rows,
               const BvhOptions& options = {});

}  // namespace handcap
