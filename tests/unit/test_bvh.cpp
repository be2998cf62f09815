// BVH export (engine/io/bvh.hpp): the file parses back (hierarchy, frame count,
// channels per line), and applying its offsets and rotations the way BVH
// readers do reproduces forward_kinematics' keypoints in the hand frame
// (1e-6 mm) and the projected keypoints through the root transform (1e-6 px).
#include <gtest/gtest.h>

#include <cerrno>
#include <cmath>
#include <cstdlib>
#include <fstream>
#include <functional>
#include <map>
#include <set>
#include <sstream>

#include <Eigen/Geometry>

#include "engine/io/bvh.hpp"
#include "engine/io/hand_json.hpp"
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

// Strict, line by line: every line of the file must be one of the grammar's
// (HIERARCHY; ROOT/JOINT NAME; End Site; { and }; OFFSET with three numbers;
// CHANNELS N with exactly N known channel names, 6 on the root and 3 on the
// other joints, none in an End Site; MOTION; Frames: N; Frame Time: T), then
// exactly N motion lines of exactly channel_count numbers each. Anything else
// fails the test with the line number.
std::vector<std::string> split_words(const std::string& line) {
  std::istringstream ls(line);
  std::vector<std::string> words;
  std::string w;
  while (ls >> w) words.push_back(w);
  return words;
}

bool strict_number(const std::string& word, double& value) {
  if (word.empty()) return false;
  char* end = nullptr;
  errno = 0;
  value = std::strtod(word.c_str(), &end);
  return errno == 0 && end == word.c_str() + word.size() && std::isfinite(value);
}

Bvh parse_bvh(const std::string& text) {
  Bvh b;
  std::vector<std::string> lines;
  {
    std::istringstream in(text);
    std::string line;
    while (std::getline(in, line)) {
      if (!line.empty() && line.back() == '\r') line.pop_back();
      lines.push_back(line);
    }
  }
  size_t n = 0;
  const auto fail = [&](const std::string& why) {
    ADD_FAILURE() << "BVH line " << n + 1 << ": " << why << " (\"" << (n < lines.size() ? lines[n] : "<end>") << "\")";
  };
  const auto next_words = [&]() { return n < lines.size() ? split_words(lines[n]) : std::vector<std::string>{}; };
  if (next_words() != std::vector<std::string>{"HIERARCHY"}) {
    fail("expected HIERARCHY");
    return b;
  }
  ++n;
  static const std::set<std::string> kChannelNames = {"Xposition", "Yposition", "Zposition",
                                                      "Xrotation", "Yrotation", "Zrotation"};
  // A joint: header line already checked by the caller, then { OFFSET [CHANNELS] children }.
  std::function<bool(int)> joint_body = [&](int index) -> bool {
    const bool end_site = b.joints[static_cast<size_t>(index)].name.ends_with("/end");
    if (next_words() != std::vector<std::string>{"{"}) return fail("expected {"), false;
    ++n;
    auto w = next_words();
    if (w.size() != 4 || w[0] != "OFFSET") return fail("expected OFFSET x y z"), false;
    for (int k = 0; k < 3; ++k)
      if (!strict_number(w[static_cast<size_t>(k) + 1], b.joints[static_cast<size_t>(index)].offset[k]))
        return fail("OFFSET: not a number"), false;
    ++n;
    if (!end_site) {
      w = next_words();
      const size_t want = b.joints[static_cast<size_t>(index)].parent < 0 ? 6u : 3u;
      if (w.size() < 2 || w[0] != "CHANNELS" || w[1] != std::to_string(want) || w.size() != want + 2)
        return fail("expected CHANNELS " + std::to_string(want) + " and as many names"), false;
      Joint& j = b.joints[static_cast<size_t>(index)];
      j.first_channel = b.channel_count;
      for (size_t k = 2; k < w.size(); ++k) {
        if (!kChannelNames.count(w[k])) return fail("unknown channel " + w[k]), false;
        j.channels.push_back(w[k]);
      }
      b.channel_count += static_cast<int>(want);
      ++n;
    }
    bool children = false;
    for (;;) {
      w = next_words();
      if (w == std::vector<std::string>{"}"}) {
        ++n;
        if (!end_site && !children) return fail("a joint without child nor End Site"), false;
        return true;
      }
      if (end_site) return fail("an End Site holds only its OFFSET"), false;
      Joint child;
      child.parent = index;
      if (w.size() == 2 && w[0] == "JOINT") {
        child.name = w[1];
      } else if (w == std::vector<std::string>{"End", "Site"}) {
        child.name = b.joints[static_cast<size_t>(index)].name + "/end";
      } else {
        return fail("expected JOINT NAME, End Site or }"), false;
      }
      b.joints.push_back(child);
      ++n;
      children = true;
      if (!joint_body(static_cast<int>(b.joints.size()) - 1)) return false;
    }
  };
  auto w = next_words();
  if (w.size() != 2 || w[0] != "ROOT") {
    fail("expected ROOT NAME");
    return b;
  }
  b.joints.push_back(Joint{w[1], -1, Eigen::Vector3d::Zero(), {}, 0});
  ++n;
  if (!joint_body(0)) return b;
  if (next_words() != std::vector<std::string>{"MOTION"}) {
    fail("expected MOTION (one ROOT only)");
    return b;
  }
  ++n;
  w = next_words();
  double value = 0;
  if (w.size() != 2 || w[0] != "Frames:" || !strict_number(w[1], value) || value < 1 || value != std::floor(value)) {
    fail("expected Frames: N");
    return b;
  }
  b.frames = static_cast<int>(value);
  ++n;
  w = next_words();
  if (w.size() != 3 || w[0] != "Frame" || w[1] != "Time:" || !strict_number(w[2], b.frame_time) ||
      !(b.frame_time > 0)) {
    fail("expected Frame Time: T");
    return b;
  }
  ++n;
  for (int f = 0; f < b.frames; ++f, ++n) {
    w = next_words();
    if (static_cast<int>(w.size()) != b.channel_count) {
      fail("motion line " + std::to_string(f) + ": " + std::to_string(w.size()) + " values, the hierarchy has " +
           std::to_string(b.channel_count) + " channels");
      return b;
    }
    std::vector<double> values(w.size());
    for (size_t k = 0; k < w.size(); ++k)
      if (!strict_number(w[k], values[k])) {
        fail("motion line " + std::to_string(f) + ": not a number: " + w[k]);
        return b;
      }
    b.motion.push_back(std::move(values));
  }
  // Only the final newline may follow the last frame.
  if (n < lines.size()) fail("text after the last of the " + std::to_string(b.frames) + " frames");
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

  // With a hand.json, as the user runs it: the exported joints turn as the
  // CSV says (the middle finger's abduction is its MCP's Z channel, negated,
  // and its flexions the X channels; formats.md kinematics, docs/sources.md).
  write_hand_json(tmp.file("hand.json"), model);
  ASSERT_EQ(test::run_handcap("export-bvh '" + tmp.file("est.csv") + "' --hand '" + tmp.file("hand.json") +
                                  "' --out '" + tmp.file("h.bvh") + "'",
                              nullptr, &err),
            0)
      << err;
  const auto csv = read_pose_csv(tmp.file("est.csv"));
  const Bvh h = parse_bvh(test::read_file(tmp.file("h.bvh")));
  ASSERT_EQ(h.motion.size(), csv.size());
  for (size_t r = 0; r < csv.size(); ++r) {
    const auto channel = [&](const char* joint, int c) {
      return h.motion[r][static_cast<size_t>(h.joints[static_cast<size_t>(h.index(joint))].first_channel + c)];
    };
    EXPECT_NEAR(channel("middle_mcp", 0), -csv[r].joints[joint_index(kMiddle, kAbd)], 1e-4) << "row " << r;
    EXPECT_NEAR(channel("middle_mcp", 1), csv[r].joints[joint_index(kMiddle, kFlex1)], 1e-4) << "row " << r;
    EXPECT_NEAR(channel("middle_pip", 1), csv[r].joints[joint_index(kMiddle, kFlex2)], 1e-4) << "row " << r;
    EXPECT_NEAR(channel("middle_dip", 1), csv[r].joints[joint_index(kMiddle, kFlex3)], 1e-4) << "row " << r;
  }
  // And every joint of every row lands where forward kinematics of the CSV's
  // angles puts it (hand frame), through the file's own offsets and channels.
  const auto joints_of = keypoint_joints();
  for (size_t r = 0; r < csv.size(); ++r) {
    const HandGeometry g = forward_kinematics(model, csv[r].joints);
    const auto pos = joint_positions(h, h.motion[r], /*with_root=*/false);
    for (const auto& [name, k] : joints_of)
      EXPECT_LT((pos[static_cast<size_t>(h.index(name))] - g.keypoints[static_cast<size_t>(k)]).norm(), 1e-3)
          << "row " << r << " " << name;
  }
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
