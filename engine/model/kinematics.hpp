// Forward kinematics of the cardboard model, exactly as formats.md section 2.
#pragma once

#include <array>

#include <Eigen/Core>

#include "engine/model/hand_model.hpp"
#include "engine/model/pose.hpp"

namespace handcap {

// One planar finger patch in the hand frame.
struct PatchGeometry {
  Eigen::Vector3d start;       // p_(k-1)
  Eigen::Vector3d end;         // p_k
  Eigen::Vector3d direction;   // d_k, unit
  Eigen::Vector3d width_axis;  // w, unit
  Eigen::Vector3d normal;      // palmar normal of the patch (n rotated by T_k), unit
  double width = 0.0;
  // Rectangle corners: start - w/2, end - w/2, end + w/2, start + w/2 (a closed
  // loop; the two laterals are corners 0-1 and 2-3).
  std::array<Eigen::Vector3d, 4> corners;
};

struct HandGeometry {
  std::array<Eigen::Vector3d, kKeypoints> keypoints;  // 0 wrist, then p_0..p_3 per finger
  std::array<PatchGeometry, kPatches> patches;        // index = patch_index(finger, k)
};

// Fills `out` (no allocation). Angles in degrees.
void forward_kinematics(const HandModel& model, const JointAngles& joints, HandGeometry& out);
HandGeometry forward_kinematics(const HandModel& model, const JointAngles& joints);
// Finger f's entries of `out` only (its patches and keypoints 1+4f..4+4f),
// exactly as forward_kinematics() computes them: a search that moves one
// finger (JointRefiner) need not recompute the other four.
void forward_kinematics_finger(const HandModel& model, const JointAngles& joints, int f, HandGeometry& out);

// Image positions of the 21 keypoints for a pose.
std::array<Eigen::Vector2d, kKeypoints> project_keypoints(const HandModel& model, const Pose& pose,
                                                          const JointAngles& joints);

}  // namespace handcap
