// The cardboard hand model of the paper (section 2, Figure 1b) as specified in
// docs/formats.md section 2: a planar palm polygon and, per finger, a chain of
// three rigid planar patches. Joint angles follow the pose CSV (section 3).
#pragma once

#include <array>
#include <string>
#include <string_view>
#include <vector>

#include <Eigen/Core>

namespace handcap {

inline constexpr int kFingers = 5;
inline constexpr int kJointsPerFinger = 4;
inline constexpr int kJoints = kFingers * kJointsPerFinger;  // 20
inline constexpr int kPatchesPerFinger = 3;
inline constexpr int kPatches = kFingers * kPatchesPerFinger;  // 15
inline constexpr int kKeypoints = 21;

// N zero vectors. Eigen's fixed-size default constructor leaves the values
// undefined, and `std::array<Eigen::Vector2d, N> a{}` default-constructs
// every element, so arrays of points are initialised from this instead.
template <class Vector, std::size_t N>
std::array<Vector, N> zero_vectors() noexcept {
  std::array<Vector, N> a;
  a.fill(Vector::Zero());
  return a;
}

enum Finger : int { kThumb = 0, kIndex = 1, kMiddle = 2, kRing = 3, kLittle = 4 };

// Per finger the four joints, in the order of the spec's kinematics.
enum JointSlot : int { kFlex1 = 0, kAbd = 1, kFlex2 = 2, kFlex3 = 3 };

constexpr int joint_index(int finger, int slot) { return finger * kJointsPerFinger + slot; }
constexpr int patch_index(int finger, int segment) { return finger * kPatchesPerFinger + segment; }

inline constexpr std::array<std::string_view, kFingers> kFingerNames = {
    "thumb", "index", "middle", "ring", "little"};

// Pose CSV column names of the 20 joints, index = joint_index(finger, slot).
inline constexpr std::array<std::string_view, kJoints> kJointColumns = {
    "thumb_cmc_flex",  "thumb_cmc_abd",  "thumb_mcp_flex",  "thumb_ip_flex",
    "index_mcp_flex",  "index_mcp_abd",  "index_pip_flex",  "index_dip_flex",
    "middle_mcp_flex", "middle_mcp_abd", "middle_pip_flex", "middle_dip_flex",
    "ring_mcp_flex",   "ring_mcp_abd",   "ring_pip_flex",   "ring_dip_flex",
    "little_mcp_flex", "little_mcp_abd", "little_pip_flex", "little_dip_flex"};

inline constexpr std::array<std::string_view, kJointsPerFinger> kLimitKeys = {"flex1", "abd", "flex2",
                                                                            "flex3"};

// Joint angles in degrees, index = joint_index(finger, slot).
using JointAngles = std::array<double, kJoints>;

struct JointLimit {
  double lo = 0.0;
  double hi = 0.0;
};

struct FingerModel {
  Eigen::Vector2d base = Eigen::Vector2d::Zero();  // first joint, palm plane (mm)
  double rest_angle_deg = 0.0;                     // from +y toward +x at zero abduction
  double twist_deg = 0.0;                          // tilt of the flexion plane
  std::array<double, 3> lengths{};                 // mm, per patch
  std::array<double, 3> widths{};                  // mm, per patch
  std::array<JointLimit, kJointsPerFinger> limits{};  // flex1, abd, flex2, flex3
};

struct HandModel {
  std::string name;
  std::vector<Eigen::Vector2d> palm_polygon;  // counter-clockwise, z = 0
  Eigen::Vector2d wrist = Eigen::Vector2d::Zero();
  std::array<FingerModel, kFingers> fingers{};
};

// Spec defaults for a finger's limits when hand.json omits them.
std::array<JointLimit, kJointsPerFinger> default_limits(int finger);

// The spec's example model (docs/formats.md), shipped as the built-in default.
const HandModel& default_hand_model();

// Clamps every joint to the model's limits.
JointAngles clamp_to_limits(const HandModel& model, const JointAngles& joints);
bool within_limits(const HandModel& model, const JointAngles& joints, double tolerance_deg = 1e-9);

// A left hand is a model whose thumb lies at -x (formats.md section 1).
bool is_left_hand(const HandModel& model);

// Mirror image across the palm's y-z plane: a right hand becomes a left hand.
// Abduction and twist change sign; the polygon order is reversed to stay CCW.
HandModel mirrored(const HandModel& model);

// Mirrors joint angles between a right hand and its mirror image (abduction sign).
JointAngles mirrored_joints(const JointAngles& joints);

// Scales every length in the model (palm, bases, lengths, widths) by `factor`.
HandModel scaled(const HandModel& model, double factor);

// Largest distance (mm) of any model point from the palm centre at any joint
// angles: the farthest palm vertex, or a finger's base plus its three lengths.
double hand_reach_mm(const HandModel& model);

// Signed area of a polygon (positive for counter-clockwise), shoelace formula.
double polygon_signed_area(const std::vector<Eigen::Vector2d>& polygon);

// True when no two non-adjacent edges of the closed polygon intersect.
bool polygon_is_simple(const std::vector<Eigen::Vector2d>& polygon);

}  // namespace handcap
