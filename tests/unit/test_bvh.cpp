// BVH export (engine/io/bvh.hpp): the file parses back (hierarchy, frame count,
// channels per line), and applying its offsets and rotations the way BVH
// readers do reproduces forward_kinematics' keypoints in the hand frame
// (1e-6 mm) and the projected keypoints through the root transform (1e-6 px).
#include <gtest/gtest.h>

#include <cmath>
#include <fstream>
#include <map>
#include <sstream>

#include <Eigen/Geometry>

#include "engine/io/bvh.hpp"
#include "engine/io/pose_csv.hpp"
#include "engine/model/kinematics.hpp"
#include "engine/model/pose.hpp"
#include "platform/errors.hpp"
#include "tests/support/test_support.hpp"

using namespace handcap;

namespace {

// ---- a small BVH reader, independent of the writer ---------------------------
struct Joint {
  std::string name;  // "End Site" joints are named "<parent>/end"
  int parent = -1;
  Eigen::Vector3d offset = Eigen::Vector3d::Zero();
  std::vector<std::string> channels;
  int first_channel = 0;
};

struct Bvh {
  std::vector<Joint> joints;
  int channel_count = 0;
  int frames = 0;
  double frame_time = 0;
  std::vector<std::vector<double>> motion;
  int index(const std::string& name) const {
    for (size_t i = 0; i < joints.size(); ++i)
      if (joints[i].name == name) return static_cast<int>(i);
    return -1;
  }
};

Bvh parse_bvh(const std::string& text) {
  std::istringstream in(text);
  Bvh b;
  std::string tok;
  in >> tok;
  EXPECT_EQ(tok, "HIERARCHY");
  std::vector<int> stack;
  int pending = -1;  // joint whose '{' comes next
  while (in >> tok) {
    if (tok == "ROOT" || tok == "JOINT" || tok == "End") {
      Joint j;
      if (tok == "End") {
        in >> tok;
        EXPECT_EQ(tok, "Site");
        j.name = b.joints[stack.back()].name + "/end";
      } else {
        in >> j.name;
      }
      j.parent = stack.empty() ? -1 : stack.back();
      b.joints.push_back(j);
      pending = static_cast<int>(b.joints.size()) - 1;
    } else if (tok == "{") {
      EXPECT_GE(pending, 0);
      stack.push_back(pending);
      pending = -1;
    } else if (tok == "}") {
      EXPECT_FALSE(stack.empty());
      stack.pop_back();
    } else if (tok == "OFFSET") {
      Joint& j = b.joints[stack.back()];
      in >> j.offset.x() >> j.offset.y() >> j.offset.z();
    } else if (tok == "CHANNELS") {
      Joint& j = b.joints[stack.back()];
      int n = 0;
      in >> n;
      j.first_channel = b.channel_count;
      for (int i = 0; i < n; ++i) {
        in >> tok;
        j.channels.push_back(tok);
      }
      b.channel_count += n;
    } else if (tok == "MOTION") {
      EXPECT_TRUE(stack.empty()) << "unbalanced braces";
      break;
    } else {
      ADD_FAILURE() << "unexpected token " << tok;
      break;
    }
  }
  in >> tok;
  EXPECT_EQ(tok, "Frames:");
  in >> b.frames;
  in >> tok;
  EXPECT_EQ(tok, "Frame");
  in >> tok;
  EXPECT_EQ(tok, "Time:");
  in >> b.frame_time;
  std::string line;
  std::getline(in, line);
  while (std::getline(in, line)) {
    if (line.empty()) continue;
    std::istringstream ls(line);
    std::vector<double> values;
    double v = 0;
    while (ls >> v) values.push_back(v);
    EXPECT_EQ(static_cast<int>(values.size()), b.channel_count) << "channels on motion line " << b.motion.size();
    b.motion.push_back(std::move(values));
  }
  return b;
}

Eigen::Matrix3d axis_rotation(char axis, double deg) {
  const Eigen::Vector3d a = axis == 'X' ? Eigen::Vector3d::UnitX() : axis == 'Y' ? Eigen::Vector3d::UnitY()
                                                                                  : Eigen::Vector3d::UnitZ();
  return Eigen::AngleAxisd(deg * kRadPerDeg, a).toRotationMatrix();
}

// Global positions of every joint for one motion line: global = parent *
// translate(offset) * R(first channel) * R(second) * R(third), the BVH rule.
// `with_root` false leaves the root at the origin unrotated (the hand frame).
std::vector<Eigen::Vector3d> joint_positions(const Bvh& b, const std::vector<double>& line, bool with_root) {
  std::vector<Eigen::Matrix3d> rot(b.joints.size());
  std::vector<Eigen::Vector3d> pos(b.joints.size());
  for (size_t i = 0; i < b.joints.size(); ++i) {
    const Joint& j = b.joints[i];
    Eigen::Matrix3d local = Eigen::Matrix3d::Identity();
    Eigen::Vector3d translation = j.offset;
    const bool root = j.parent < 0;
    for (size_t c = 0; c < j.channels.size(); ++c) {
      const std::string& ch = j.channels[c];
      const double v = line[static_cast<size_t>(j.first_channel) + c];
      if (root && !with_root) continue;
      if (ch.find("position") != std::string::npos) {
        translation[ch[0] - 'X'] += v;
      } else {
        local = local * axis_rotation(ch[0], v);
      }
    }
    if (root) {
      rot[i] = local;
      pos[i] = translation;
    } else {
      pos[i] = pos[j.parent] + rot[j.parent] * translation;
      rot[i] = rot[j.parent] * local;
    }
  }
  return pos;
}

// Keypoint index of each BVH joint (formats.md section 2's 21 keypoints).
std::map<std::string, int> keypoint_joints() {
  std::map<std::string, int> m{{"wrist", 0}};
  const char* names[kFingers][4] = {{"thumb_cmc", "thumb_mcp", "thumb_ip", "thumb_ip/end"},
                                    {"index_mcp", "index_pip", "index_dip", "index_dip/end"},
                                    {"middle_mcp", "middle_pip", "middle_dip", "middle_dip/end"},
                                    {"ring_mcp", "ring_pip", "ring_dip", "ring_dip/end"},
                                    {"little_mcp", "little_pip", "little_dip", "little_dip/end"}};
  for (int f = 0; f < kFingers; ++f)
    for (int k = 0; k < 4; ++k) m[names[f][k]] = 1 + 4 * f + k;
  return m;
}

// Rows with joint angles spread over each joint's range (including flexions
// past 90 degrees) and a moving, turning, scaling hand.
std::vector<PoseRecord> test_rows(const HandModel& model, int n) {
  std::vector<PoseRecord> rows;
  for (int i = 0; i < n; ++i) {
    PoseRecord r;
    r.frame = i;
    const double t = n > 1 ? static_cast<double>(i) / (n - 1) : 0.0;
    for (int j = 0; j < kJoints; ++j) {
      const JointLimit lim = model.fingers[j / kJointsPerFinger].limits[j % kJointsPerFinger];
      const double phase = 0.5 + 0.5 * std::sin(2.1 * j + 5.0 * t + 0.3);
      r.joints[j] = lim.lo + (lim.hi - lim.lo) * phase;
    }
    r.pose.R = rotation_from_angles_deg(-30.0 + 70.0 * t, 25.0 * std::sin(3 * t), -40.0 * t);
    r.pose.tx = 300.0 + 40.0 * t;
    r.pose.ty = 220.0 - 25.0 * t;
    r.pose.s = 0.9 + 0.3 * t;
    rows.push_back(r);
  }
  return rows;
}

}  // namespace

TEST(Bvh, EulerZxyRoundTripsAndStaysNearThePreviousFrame) {
  for (int i = 0; i < 200; ++i) {
    const Eigen::Vector3d zxy(-170.0 + 1.7 * i, -89.0 + 0.89 * i, 33.0 - 1.3 * i);
    const Eigen::Matrix3d R = rotation_from_euler_zxy_deg(zxy);
    const Eigen::Vector3d back = euler_zxy_deg(R);
    EXPECT_LT((rotation_from_euler_zxy_deg(back) - R).norm(), 1e-12) << i;
  }
  // A pure flexion past 90 degrees stays on the X channel (not 180, 70, 180).
  const Eigen::Vector3d x110 = euler_zxy_deg(rotation_from_euler_zxy_deg({0, 110, 0}));
  EXPECT_NEAR(x110[0], 0, 1e-9);
  EXPECT_NEAR(x110[1], 110, 1e-9);
  EXPECT_NEAR(x110[2], 0, 1e-9);
  // Continuity: a turn through 180 keeps counting rather than wrapping to -180.
  const Eigen::Vector3d z190 = euler_zxy_deg(rotation_from_euler_zxy_deg({190, 0, 0}), {175, 0, 0});
  EXPECT_NEAR(z190[0], 190, 1e-9);
  // Gimbal lock (X = 90): the rotation is still exact.
  const Eigen::Matrix3d lock = rotation_from_euler_zxy_deg({30, 90, 20});
  EXPECT_LT((rotation_from_euler_zxy_deg(euler_zxy_deg(lock, {0, 80, 20})) - lock).norm(), 1e-9);
}

TEST(Bvh, FileParsesBackWithOneMotionLinePerRow) {
  const HandModel& model = default_hand_model();
  const auto rows = test_rows(model, 7);
  BvhOptions o;
  o.fps = 25;
  const Bvh b = parse_bvh(bvh_string(model, rows, o));
  // hand, wrist + its end, 5 fingers x (3 joints + end).
  EXPECT_EQ(b.joints.size(), 2u + 1u + 5u * 4u);
  EXPECT_EQ(b.joints[0].name, "hand");
  EXPECT_EQ(b.joints[0].channels.size(), 6u);
  EXPECT_EQ(b.channel_count, 6 + 3 + 15 * 3);
  EXPECT_EQ(b.frames, 7);
  EXPECT_EQ(b.motion.size(), 7u);
  EXPECT_NEAR(b.frame_time, 0.04, 1e-9);
  for (const auto& [name, k] : keypoint_joints()) EXPECT_GE(b.index(name), 0) << name;
  EXPECT_EQ(b.joints[b.index("index_pip")].parent, b.index("index_mcp"));
  EXPECT_EQ(b.joints[b.index("thumb_cmc")].parent, 0);
  // Rest pose offsets: the model at zero angles.
  EXPECT_NEAR((b.joints[b.index("middle_mcp")].offset - Eigen::Vector3d(8, 48, 0)).norm(), 0, 1e-9);
  EXPECT_NEAR((b.joints[b.index("middle_pip")].offset - Eigen::Vector3d(0, 45, 0)).norm(), 0, 1e-9);
}

TEST(Bvh, RotationsAndOffsetsReproduceForwardKinematicsInTheHandFrame) {
  for (const HandModel& model : {default_hand_model(), mirrored(default_hand_model())}) {
    const auto rows = test_rows(model, 9);
    const Bvh b = parse_bvh(bvh_string(model, rows));
    ASSERT_EQ(b.motion.size(), rows.size());
    const auto joints_of = keypoint_joints();
    double worst = 0;
    for (size_t r = 0; r < rows.size(); ++r) {
      const HandGeometry g = forward_kinematics(model, rows[r].joints);
      const auto pos = joint_positions(b, b.motion[r], /*with_root=*/false);
      for (const auto& [name, k] : joints_of) {
        const double err = (pos[b.index(name)] - g.keypoints[k]).norm();
        worst = std::max(worst, err);
        EXPECT_LT(err, 1e-6) << model.name << " row " << r << " " << name;
      }
    }
    EXPECT_LT(worst, 1e-6);
  }
}

TEST(Bvh, RootTransformReproducesTheProjectedKeypoints) {
  const HandModel& model = default_hand_model();
  const auto rows = test_rows(model, 6);
  BvhOptions o;
  o.principal_point = Eigen::Vector2d(319.5, 239.5);
  o.depth0_mm = 450;
  const Bvh b = parse_bvh(bvh_string(model, rows, o));
  const auto joints_of = keypoint_joints();
  for (size_t r = 0; r < rows.size(); ++r) {
    const Pose& p = rows[r].pose;
    const auto expected = project_keypoints(model, p, rows[r].joints);
    const auto pos = joint_positions(b, b.motion[r], /*with_root=*/true);
    for (const auto& [name, k] : joints_of) {
      // World (x right, y up, z toward the viewer) back to the camera frame.
      const Eigen::Vector3d camera(pos[b.index(name)].x(), -pos[b.index(name)].y(), -pos[b.index(name)].z());
      const Eigen::Vector2d uv(p.s * camera.x() + 319.5, p.s * camera.y() + 239.5);
      EXPECT_LT((uv - expected[k]).norm(), 1e-6) << "row " << r << " " << name;
    }
    // The palm centre's depth follows the scale: z = depth0 (s0 / s - 1).
    EXPECT_NEAR(-pos[0].z(), 450.0 * (rows[0].pose.s / p.s - 1.0), 1e-6) << "row " << r;
  }
}

TEST(Bvh, MiddleFingerAbductionAndFlexionAreSingleChannels) {
  const HandModel& model = default_hand_model();  // middle: rest angle 0, no twist
  auto rows = test_rows(model, 3);
  rows[1].joints[joint_index(kMiddle, kFlex2)] = 105.0;  // past 90: no Euler flip
  const Bvh b = parse_bvh(bvh_string(model, rows));
  for (size_t r = 0; r < rows.size(); ++r) {
    const auto& line = b.motion[r];
    const auto channel = [&](const char* joint, int c) { return line[b.joints[b.index(joint)].first_channel + c]; };
    EXPECT_NEAR(channel("middle_mcp", 0), -rows[r].joints[joint_index(kMiddle, kAbd)], 1e-9);
    EXPECT_NEAR(channel("middle_mcp", 1), rows[r].joints[joint_index(kMiddle, kFlex1)], 1e-9);
    EXPECT_NEAR(channel("middle_mcp", 2), 0.0, 1e-9);
    EXPECT_NEAR(channel("middle_pip", 1), rows[r].joints[joint_index(kMiddle, kFlex2)], 1e-9);
    EXPECT_NEAR(channel("middle_dip", 1), rows[r].joints[joint_index(kMiddle, kFlex3)], 1e-9);
  }
}

TEST(Bvh, ExportCommandWritesTheFileAndReportsErrors) {
  test::TempDir tmp;
  const HandModel& model = default_hand_model();
  write_pose_csv(tmp.file("est.csv"), test_rows(model, 4));
  std::string err;
  ASSERT_EQ(test::run_handcap("export-bvh '" + tmp.file("est.csv") + "' --out '" + tmp.file("m.bvh") + "' --size 640x480",
                              nullptr, &err),
            0)
      << err;
  const Bvh b = parse_bvh(test::read_file(tmp.file("m.bvh")));
  EXPECT_EQ(b.frames, 4);
  EXPECT_EQ(b.motion.size(), 4u);
  EXPECT_EQ(test::run_handcap("export-bvh '" + tmp.file("none.csv") + "' --out '" + tmp.file("x.bvh") + "'", nullptr,
                              &err),
            3);
  EXPECT_NE(err.find("none.csv"), std::string::npos) << err;
  EXPECT_EQ(test::run_handcap("export-bvh '" + tmp.file("est.csv") + "' --out '" + tmp.file("no/dir/x.bvh") + "'",
                              nullptr, &err),
            5);
  EXPECT_NE(err.find("no/dir/x.bvh"), std::string::npos) << err;
  EXPECT_EQ(test::run_handcap("export-bvh '" + tmp.file("est.csv") + "' --out x.bvh --principal 1,2,3", nullptr, &err),
            2);
}

TEST(Bvh, RejectsRowsItCannotExport) {
  const HandModel& model = default_hand_model();
  EXPECT_THROW(bvh_string(model, {}), InputError);
  auto rows = test_rows(model, 2);
  rows[1].pose.s = 0;
  EXPECT_THROW(bvh_string(model, rows), InputError);
}
