// Forward kinematics against hand-computed cases (formats.md section 2),
// rotations, quaternions, joint limits, mirroring.
#include <cmath>

#include <gtest/gtest.h>

#include "engine/model/hand_model.hpp"
#include "engine/model/kinematics.hpp"
#include "engine/model/pose.hpp"

using namespace handcap;

namespace {
constexpr double kDeg = 0.017453292519943295;
void expect_near(const Eigen::Vector3d& a, const Eigen::Vector3d& b, double tol = 1e-9) {
  EXPECT_NEAR(a.x(), b.x(), tol);
  EXPECT_NEAR(a.y(), b.y(), tol);
  EXPECT_NEAR(a.z(), b.z(), tol);
}
}  // namespace

TEST(Kinematics, StraightIndexPointsAlongRestAngle) {
  const HandModel& m = default_hand_model();
  JointAngles j{};
  const HandGeometry g = forward_kinematics(m, j);
  // index: base (28,45), rest 6 deg, lengths 40+24+20 = 84, all in the palm plane.
  expect_near(g.keypoints[5], {28, 45, 0});
  expect_near(g.keypoints[6], {28 + 40 * std::sin(6 * kDeg), 45 + 40 * std::cos(6 * kDeg), 0});
  expect_near(g.keypoints[8], {28 + 84 * std::sin(6 * kDeg), 45 + 84 * std::cos(6 * kDeg), 0});
  expect_near(g.keypoints[0], {0, -55, 0});
}

TEST(Kinematics, AbductionTurnsTowardPlusX) {
  const HandModel& m = default_hand_model();
  JointAngles j{};
  j[joint_index(kMiddle, kAbd)] = 10;
  const HandGeometry g = forward_kinematics(m, j);
  expect_near(g.keypoints[12], {8 + 95 * std::sin(10 * kDeg), 48 + 95 * std::cos(10 * kDeg), 0});
}

TEST(Kinematics, FlexionCurlsTowardPalmarSide) {
  const HandModel& m = default_hand_model();
  JointAngles j{};
  j[joint_index(kMiddle, kFlex1)] = 90;  // MCP at 90: the whole finger points along +z
  HandGeometry g = forward_kinematics(m, j);
  expect_near(g.keypoints[10], {8, 48, 45});
  expect_near(g.keypoints[12], {8, 48, 95});
  j[joint_index(kMiddle, kFlex2)] = 90;  // PIP at 90 more: middle phalanx points back along -y
  g = forward_kinematics(m, j);
  expect_near(g.keypoints[11], {8, 48 - 28, 45});
  expect_near(g.keypoints[12], {8, 48 - 50, 45});
  // Patch normal of the middle phalanx: n rotated by T2 = 180 deg -> -z... the
  // palmar side of a segment pointing back along -y faces -z.
  expect_near(g.patches[patch_index(kMiddle, 1)].normal, {0, 0, -1});
}

TEST(Kinematics, ThumbTwistTiltsTheFlexionPlane) {
  const HandModel& m = default_hand_model();
  JointAngles j{};
  j[joint_index(kThumb, kFlex1)] = 90;
  const HandGeometry g = forward_kinematics(m, j);
  // a = 40, twist = -45: n = cos(-45) z + sin(-45) (cos 40, -sin 40, 0).
  const double c = std::cos(-45 * kDeg), s = std::sin(-45 * kDeg);
  const Eigen::Vector3d n(s * std::cos(40 * kDeg), -s * std::sin(40 * kDeg), c);
  expect_near(g.keypoints[2], Eigen::Vector3d(30, -30, 0) + 45 * n);
  expect_near(g.keypoints[4], Eigen::Vector3d(30, -30, 0) + (45 + 32 + 25) * n);
}

TEST(Kinematics, PatchRectangleCorners) {
  const HandModel& m = default_hand_model();
  JointAngles j{};
  j[joint_index(kRing, kFlex1)] = 30;
  const HandGeometry g = forward_kinematics(m, j);
  const PatchGeometry& p = g.patches[patch_index(kRing, 0)];
  // w = u x n with n = z: (cos a, -sin a, 0), a = -5 deg.
  const Eigen::Vector3d w(std::cos(-5 * kDeg), -std::sin(-5 * kDeg), 0);
  expect_near(p.width_axis, w);
  expect_near(p.corners[0], p.start - 9 * w);
  expect_near(p.corners[2], p.end + 9 * w);
  EXPECT_NEAR((p.end - p.start).norm(), 42, 1e-9);
  EXPECT_NEAR(p.direction.dot(p.normal), 0, 1e-12);
  EXPECT_NEAR(p.width_axis.dot(p.normal), 0, 1e-12);
}

// The one-finger update (used by the per-finger refinement) gives exactly the
// whole hand's entries of that finger and leaves the other fingers alone.
TEST(Kinematics, OneFingerUpdateIsExactlyTheWholeHandsForThatFinger) {
  const HandModel& m = default_hand_model();
  JointAngles before{}, after{};
  for (int k = 0; k < kJoints; ++k) {
    before[k] = 7.0 + 3.3 * k;
    after[k] = 41.0 - 2.1 * k;
  }
  for (int f = 0; f < kFingers; ++f) {
    JointAngles moved = before;
    for (int s = 0; s < kJointsPerFinger; ++s) moved[joint_index(f, s)] = after[joint_index(f, s)];
    HandGeometry g = forward_kinematics(m, before);
    forward_kinematics_finger(m, moved, f, g);
    const HandGeometry whole = forward_kinematics(m, moved);
    const HandGeometry old = forward_kinematics(m, before);
    for (int p = 0; p < kPatches; ++p) {
      const HandGeometry& want = p / kPatchesPerFinger == f ? whole : old;
      for (int c = 0; c < 4; ++c) EXPECT_EQ(g.patches[p].corners[c], want.patches[p].corners[c]) << f << " " << p;
      EXPECT_EQ(g.patches[p].normal, want.patches[p].normal);
      EXPECT_EQ(g.patches[p].direction, want.patches[p].direction);
    }
    for (int k = 0; k < kKeypoints; ++k) {
      const HandGeometry& want = k >= 1 + 4 * f && k <= 4 + 4 * f ? whole : old;
      EXPECT_EQ(g.keypoints[k], want.keypoints[k]) << f << " " << k;
    }
  }
}

TEST(Pose, ProjectionOfPalmFacingCamera) {
  Pose pose;
  pose.tx = 320;
  pose.ty = 240;
  pose.s = 2;
  // Fingers up in the image: hand +y maps to image -v.
  const Eigen::Vector2d uv = project(pose, {10, 20, 5});
  EXPECT_NEAR(uv.x(), 340, 1e-12);
  EXPECT_NEAR(uv.y(), 200, 1e-12);
  EXPECT_NEAR(depth(pose, {0, 0, 5}), -5, 1e-12);  // palmar side faces the camera
  EXPECT_NEAR(in_plane_rotation_deg(pose.R), 0, 1e-12);
}

TEST(Pose, InPlaneRotationSignTurnsFingersRight) {
  const Eigen::Matrix3d R = rotation_from_angles_deg(30, 0, 0);
  EXPECT_NEAR(in_plane_rotation_deg(R), 30, 1e-9);
  Pose pose;
  pose.R = R;
  const Eigen::Vector2d tip = project(pose, {0, 100, 0});
  EXPECT_GT(tip.x(), 0);  // toward the image's right
  EXPECT_LT(tip.y(), 0);  // still up
}

TEST(Pose, QuaternionRoundTrip) {
  for (double psi : {-170.0, -30.0, 0.0, 45.0, 179.0})
    for (double tx : {-40.0, 0.0, 12.0})
      for (double ty : {-20.0, 0.0, 33.0}) {
        const Eigen::Matrix3d R = rotation_from_angles_deg(psi, tx, ty);
        const Eigen::Quaterniond q = quaternion_from_rotation(R);
        EXPECT_GE(q.w(), 0);
        EXPECT_NEAR(q.norm(), 1, 1e-12);
        EXPECT_LT(rotation_angle_between_deg(R, rotation_from_quaternion(q)), 1e-6);
        EXPECT_NEAR(R.determinant(), 1, 1e-12);
      }
}

TEST(Pose, RotationAngleBetween) {
  const Eigen::Matrix3d a = rotation_from_angles_deg(10, 0, 0);
  const Eigen::Matrix3d b = rotation_from_angles_deg(25, 0, 0);
  EXPECT_NEAR(rotation_angle_between_deg(a, b), 15, 1e-9);
  EXPECT_NEAR(rotation_angle_between_deg(a, a), 0, 1e-9);
  EXPECT_NEAR(wrap_deg(190), -170, 1e-12);
  EXPECT_NEAR(wrap_deg(-180), 180, 1e-12);
}

TEST(Model, ClampToLimits) {
  const HandModel& m = default_hand_model();
  JointAngles j{};
  j[joint_index(kIndex, kFlex2)] = 150;
  j[joint_index(kThumb, kAbd)] = -90;
  j[joint_index(kLittle, kFlex1)] = 45;
  EXPECT_FALSE(within_limits(m, j));
  const JointAngles c = clamp_to_limits(m, j);
  EXPECT_EQ(c[joint_index(kIndex, kFlex2)], 110);
  EXPECT_EQ(c[joint_index(kThumb, kAbd)], -20);
  EXPECT_EQ(c[joint_index(kLittle, kFlex1)], 45);
  EXPECT_TRUE(within_limits(m, c));
}

TEST(Model, MirrorMakesALeftHandWithTheSameShape) {
  const HandModel& right = default_hand_model();
  const HandModel left = mirrored(right);
  EXPECT_FALSE(is_left_hand(right));
  EXPECT_TRUE(is_left_hand(left));
  EXPECT_GT(polygon_signed_area(left.palm_polygon), 0);
  EXPECT_NEAR(polygon_signed_area(left.palm_polygon), polygon_signed_area(right.palm_polygon), 1e-9);
  JointAngles j{};
  j[joint_index(kThumb, kFlex1)] = 30;
  j[joint_index(kThumb, kAbd)] = 20;
  j[joint_index(kIndex, kAbd)] = 10;
  j[joint_index(kIndex, kFlex2)] = 60;
  const HandGeometry gr = forward_kinematics(right, j);
  const HandGeometry gl = forward_kinematics(left, mirrored_joints(j));
  for (int k = 0; k < kKeypoints; ++k) expect_near(gl.keypoints[k], {-gr.keypoints[k].x(), gr.keypoints[k].y(), gr.keypoints[k].z()});
}

TEST(Model, SimplePolygonCheck) {
  std::vector<Eigen::Vector2d> square = {{0, 0}, {1, 0}, {1, 1}, {0, 1}};
  EXPECT_TRUE(polygon_is_simple(square));
  EXPECT_NEAR(polygon_signed_area(square), 1, 1e-12);
  std::vector<Eigen::Vector2d> bowtie = {{0, 0}, {1, 1}, {1, 0}, {0, 1}};
  EXPECT_FALSE(polygon_is_simple(bowtie));
}
