// The hand state from 21 observed keypoints, for a start from any posture
// and a restart after a loss (beyond the paper, whose start is manual).
//
// - Pose: the palm's six points that lie in its plane (wrist, thumb base,
//   the four finger bases) are correspondences between the model and the
//   image; the factorization and the Appendix (paper section 3.1,
//   engine/pose/planar_pose.hpp) give the two tilt branches, and the
//   network's relative depths of those points choose between them.
// - Joints: each keypoint lifted to 3-D in the hand frame with the pose and
//   the network's depth; each finger's segment directions then give its
//   abduction and flexions (formats.md's forward kinematics solved for the
//   angles), clamped to the model's limits.
// No allocation, no exceptions.
#pragma once

#include "engine/model/hand_model.hpp"
#include "engine/model/pose.hpp"
#include "engine/pose/planar_pose.hpp"
#include "engine/filter/keypoint_observation.hpp"

namespace handcap {

// How the tracker takes keypoints (`--keypoints`).
enum class KeypointUse : uint8_t {
  kOff,   // the paper's tracker alone (edges, silhouette), automatic start by silhouette
  kInit,  // keypoints only to start and to recover; tracking on the image terms alone
  kFull,  // start, palm pose and likelihood
};

const char* to_string(KeypointUse use) noexcept;  // "off", "init", "on"

// Keypoints of the palm plane (docs/formats.md's 21-keypoint order).
inline constexpr std::array<int, 6> kPalmKeypoints = {0, 1, 5, 9, 13, 17};

struct KeypointPose {
  Pose pose;         // the branch the network's palm favours
  Pose alternative;  // the other tilt branch
  // The network's metric palm as a similarity of the model's palm points,
  // world = c R x + t (4x4, Umeyama's least squares); valid when `metric`.
  Eigen::Matrix4d world_from_palm = Eigen::Matrix4d::Identity();
  bool metric = false;
};

// kOk or the factorization's failure (too few weighted points, collinear, ...).
PoseStatus pose_from_keypoints(const HandModel& model, const KeypointObservation& kp, KeypointPose& out) noexcept;

// Joint angles whose keypoints follow the observation: lifted by
// pose.world_from_palm when pose.metric, else under pose.pose with the
// network's relative depths.
JointAngles joints_from_keypoints(const HandModel& model, const KeypointPose& pose,
                                  const KeypointObservation& kp) noexcept;

}  // namespace handcap
