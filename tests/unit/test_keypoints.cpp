// The learned front end (engine/nn, engine/keypoints) and the keypoints as
// the tracker's observations (engine/tracker/keypoint_fit.hpp).
#include <cmath>
#include <cstdio>
#include <cstring>
#include <type_traits>
#include <new>
#include <string>
#include <numbers>
#include <random>
#include <vector>

#include <gtest/gtest.h>

#include "engine/data/embedded.hpp"
#include "engine/filter/hand_likelihood.hpp"
#include "engine/keypoints/hand_landmarker.hpp"
#include "engine/model/kinematics.hpp"
#include "engine/nn/tflite_graph.hpp"
#include "engine/tracker/hand_tracker.hpp"
#include "engine/tracker/keypoint_fit.hpp"
#include "platform/errors.hpp"
#include "platform/sources/frame_source.hpp"
#include "kernels/edges/edge_maps.hpp"

namespace handcap {
namespace {

using embedded::Network;

TEST(TfliteGraph, LoadsEveryShippedNetworkWithItsShapes) {
  for (const Network n : {Network::kPalmDetectionFull, Network::kPalmDetectionLite}) {
    nn::TfliteGraph g;
    g.load(embedded::network(n), "palm");
    ASSERT_EQ(g.input_count(), 1);
    EXPECT_EQ(g.input_info(0).shape, (std::vector<int>{1, 192, 192, 3}));
    ASSERT_EQ(g.output_count(), 2);
    EXPECT_EQ(g.output_info(0).shape, (std::vector<int>{1, 2016, 18}));
    EXPECT_EQ(g.output_info(1).shape, (std::vector<int>{1, 2016, 1}));
  }
  for (const Network n : {Network::kHandLandmarkFull, Network::kHandLandmarkLite}) {
    nn::TfliteGraph g;
    g.load(embedded::network(n), "landmark");
    EXPECT_EQ(g.input_info(0).shape, (std::vector<int>{1, 224, 224, 3}));
    ASSERT_EQ(g.output_count(), 4);
    EXPECT_EQ(g.output_info(0).elements, 63u);
    EXPECT_EQ(g.output_info(1).elements, 1u);
    EXPECT_EQ(g.output_info(3).elements, 63u);
  }
}

TEST(TfliteGraph, GivesTheSameFiniteOutputsForTheSameInput) {
  nn::TfliteGraph g;
  g.load(embedded::network(Network::kHandLandmarkLite), "landmark");
  std::mt19937 rng(3);
  std::uniform_real_distribution<float> u(0.0f, 1.0f);
  std::vector<float> input(g.input_info(0).elements);
  for (float& v : input) v = u(rng);
  std::copy(input.begin(), input.end(), g.input(0));
  ASSERT_TRUE(g.run());
  const std::vector<float> first(g.output(0), g.output(0) + 63);
  for (const float v : first) EXPECT_TRUE(std::isfinite(v));
  // Something else in between, then the same input again.
  std::fill(g.input(0), g.input(0) + input.size(), 0.5f);
  ASSERT_TRUE(g.run());
  const std::vector<float> other(g.output(0), g.output(0) + 63);
  EXPECT_NE(first, other);
  std::copy(input.begin(), input.end(), g.input(0));
  ASSERT_TRUE(g.run());
  EXPECT_EQ(first, std::vector<float>(g.output(0), g.output(0) + 63));
}

TEST(TfliteGraph, RefusesWhatIsNotAWholeSupportedModel) {
  const auto model = embedded::network(Network::kPalmDetectionLite);
  auto refused = [](std::span<const uint8_t> bytes) {
    nn::TfliteGraph g;
    try {
      g.load(bytes, "bad.tflite");
    } catch (const InputError& e) {
      EXPECT_EQ(std::string(e.what()).rfind("bad.tflite: ", 0), 0u) << e.what();
      EXPECT_FALSE(g.loaded());
      return true;
    }
    return false;
  };
  EXPECT_TRUE(refused({}));
  EXPECT_TRUE(refused(model.subspan(0, 7)));
  EXPECT_TRUE(refused(model.subspan(0, model.size() / 2)));  // cut: the verifier finds offsets past the end
  std::vector<uint8_t> bytes(model.begin(), model.end());
  bytes[4] = 'X';  // file identifier "TFL3"
  EXPECT_TRUE(refused(bytes));
  std::mt19937 rng(7);
  std::vector<uint8_t> noise(4096);
  for (auto& b : noise) b = static_cast<uint8_t>(rng());
  noise[4] = 'T', noise[5] = 'F', noise[6] = 'L', noise[7] = '3';
  EXPECT_TRUE(refused(noise));
}

TEST(TfliteGraph, AModelFileThatIsMissingIsOneLine) {
  try {
    nn::read_model_file("/nonexistent/model.tflite");
    FAIL() << "no error";
  } catch (const InputError& e) {
    EXPECT_EQ(std::string(e.what()), "/nonexistent/model.tflite: cannot open the model file");
  }
}

// ---- rectangles (MediaPipe's ROI rules) ------------------------------------

// A default-constructed point array is all zeros whatever the memory held
// before: the weighted NMS sums into a default PalmDetection, and garbage
// there would make the crop (and every result) depend on the stack.
template <class T>
T* constructed_over_garbage(unsigned char* buf) {
  static_assert(std::is_trivially_destructible_v<T>, "never destroyed: it must own nothing");
  std::memset(buf, 0xff, sizeof(T));  // all-ones bytes: NaN doubles
  asm volatile("" : : "r"(buf) : "memory");  // the bytes are observed: the store is kept
  return new (buf) T;
}
TEST(HandRects, PointArraysStartAtZeroOverDirtyMemory) {
  alignas(64) unsigned char buf[4096];
  static_assert(sizeof(HandLandmarks) <= sizeof(buf) && sizeof(FrameResult) <= sizeof(buf));
  const PalmDetection* d = constructed_over_garbage<PalmDetection>(buf);
  for (const auto& k : d->keypoints) EXPECT_EQ(k, Eigen::Vector2d::Zero());
  const HandLandmarks* l = constructed_over_garbage<HandLandmarks>(buf);
  for (std::size_t k = 0; k < l->points.size(); ++k) {
    EXPECT_EQ(l->points[k], Eigen::Vector3d::Zero());
    EXPECT_EQ(l->world[k], Eigen::Vector3d::Zero());
  }
  const KeypointObservation* o = constructed_over_garbage<KeypointObservation>(buf);
  for (std::size_t k = 0; k < o->uv.size(); ++k) {
    EXPECT_EQ(o->uv[k], Eigen::Vector2d::Zero());
    EXPECT_EQ(o->world[k], Eigen::Vector3d::Zero());
  }
  const FrameResult* r = constructed_over_garbage<FrameResult>(buf);
  for (const auto& k : r->keypoints) EXPECT_EQ(k, Eigen::Vector2d::Zero());
}

TEST(HandRects, TurnTheCropSoThatTheFingersPointUp) {
  PalmDetection d;
  d.box_min = {100, 100};
  d.box_max = {140, 120};  // 40 x 20 px
  d.keypoints[0] = {110, 110};  // wrist centre
  d.keypoints[2] = {130, 110};  // middle finger base: the hand points to the image's right
  const HandRect r = rect_from_detection(d, 2.6, -0.5);
  EXPECT_NEAR(r.rotation, std::numbers::pi / 2, 1e-12);
  // Square on the long side (40 px, MediaPipe's box height counts in the
  // rotated frame as given), scaled; moved half the height toward the fingers (+x).
  EXPECT_NEAR(r.width, 40 * 2.6, 1e-9);
  EXPECT_NEAR(r.height, 40 * 2.6, 1e-9);
  EXPECT_NEAR(r.center.x(), 120 + 0.5 * 20, 1e-9);
  EXPECT_NEAR(r.center.y(), 110, 1e-9);
}

TEST(HandRects, FromLandmarksFollowTheHandsAxis) {
  // An upright hand: wrist below, finger bases above, fingers up.
  std::array<Eigen::Vector3d, kKeypoints> p{};
  for (auto& q : p) q = {200, 200, 0};
  p[0] = {200, 300, 0};
  for (int f = 0; f < 5; ++f) {
    const double x = 170 + 15 * f;
    p[static_cast<size_t>(1 + 4 * f)] = {x, 240, 0};
    p[static_cast<size_t>(2 + 4 * f)] = {x, 200, 0};
    p[static_cast<size_t>(3 + 4 * f)] = {x, 170, 0};
    p[static_cast<size_t>(4 + 4 * f)] = {x, 150, 0};
  }
  const HandRect r = rect_from_landmarks(p, 1.0, 0.0);
  EXPECT_NEAR(r.rotation, 0.0, 1e-12);
  // The box of the wrist, thumb base..IP and MCP/PIP joints: x 170..230, y 170..300 (square: 130).
  EXPECT_NEAR(r.width, 130, 1e-9);
  EXPECT_NEAR(r.center.x(), 200, 1e-9);
  EXPECT_NEAR(r.center.y(), 235, 1e-9);
}

// ---- keypoints as observations (known answers) -----------------------------

KeypointObservation observe(const HandModel& model, const Pose& pose, const JointAngles& joints) {
  const HandGeometry g = forward_kinematics(model, joints);
  KeypointObservation kp;
  kp.hand = true;
  for (int k = 0; k < kKeypoints; ++k) {
    const auto i = static_cast<size_t>(k);
    kp.uv[i] = project(pose, g.keypoints[i]);
    kp.depth[i] = pose.s * depth(pose, g.keypoints[i]) + 17.0;  // an unknown offset: only differences count
    kp.weight[i] = 1.0;
  }
  return kp;
}

TEST(KeypointFit, RecoversPoseAndJointsFromExactKeypoints) {
  const HandModel& model = default_hand_model();
  std::mt19937 rng(11);
  std::uniform_real_distribution<double> unit(0.0, 1.0);
  for (int trial = 0; trial < 40; ++trial) {
    Pose truth;
    truth.R = rotation_from_angles_deg(360 * unit(rng) - 180, 50 * unit(rng) - 25, 50 * unit(rng) - 25);
    truth.s = 1 + 2 * unit(rng);
    truth.tx = 300 + 40 * unit(rng);
    truth.ty = 240 + 40 * unit(rng);
    JointAngles joints{};
    for (int f = 0; f < kFingers; ++f)
      for (int j = 0; j < kJointsPerFinger; ++j) {
        const JointLimit lim = model.fingers[static_cast<size_t>(f)].limits[static_cast<size_t>(j)];
        // Away from the limits and from straight fingers (where a flexion's sign is lost).
        joints[static_cast<size_t>(joint_index(f, j))] = lim.lo + (lim.hi - lim.lo) * (0.25 + 0.5 * unit(rng));
      }
    const KeypointObservation kp = observe(model, truth, joints);
    KeypointPose fit;
    ASSERT_EQ(pose_from_keypoints(model, kp, fit), PoseStatus::kOk);
    EXPECT_LT(rotation_angle_between_deg(fit.pose.R, truth.R), 1e-6) << "trial " << trial;
    EXPECT_NEAR(fit.pose.s, truth.s, 1e-9);
    EXPECT_NEAR(fit.pose.tx, truth.tx, 1e-6);
    const JointAngles got = joints_from_keypoints(model, fit, kp);
    for (int j = 0; j < kJoints; ++j)
      EXPECT_NEAR(got[static_cast<size_t>(j)], joints[static_cast<size_t>(j)], 0.6) << "trial " << trial << " joint " << j;
  }
}

TEST(KeypointFit, NoHandOrTooFewPointsGivesNoPose) {
  KeypointObservation kp;
  KeypointPose fit;
  EXPECT_NE(pose_from_keypoints(default_hand_model(), kp, fit), PoseStatus::kOk);
  kp = observe(default_hand_model(), Pose{palm_facing_rotation(), 320, 240, 2}, JointAngles{});
  for (int k : {0, 1, 5, 9}) kp.weight[static_cast<size_t>(k)] = 0;
  EXPECT_EQ(pose_from_keypoints(default_hand_model(), kp, fit), PoseStatus::kTooFewPoints);
}

TEST(KeypointLikelihood, PeaksAtTheObservedKeypointsAndIsRobust) {
  const HandModel& model = default_hand_model();
  HandLikelihood lk;
  lk.configure(model, 640, 480, LikelihoodParams{}, 1);
  kernels::EdgeMaps maps;
  maps.width = 640;
  maps.height = 480;
  const Pose pose{palm_facing_rotation(), 320, 240, 2};
  JointAngles joints{};
  joints[static_cast<size_t>(joint_index(1, kFlex1))] = 30;
  const KeypointObservation kp = observe(model, pose, joints);
  lk.prepare_frame(maps);
  lk.set_keypoints(&kp);
  const double at_truth = lk.evaluate(pose, joints, 0).keypoints;
  EXPECT_NEAR(at_truth, 0.0, 1e-9);
  JointAngles off = joints;
  off[static_cast<size_t>(joint_index(1, kFlex1))] = 60;
  const double moved = lk.evaluate(pose, off, 0).keypoints;
  EXPECT_LT(moved, -1.0);
  // Only the moved finger's points (and the palm's) count for its mask.
  EXPECT_DOUBLE_EQ(lk.evaluate(pose, off, 0, 1u << 1).keypoints, moved);
  EXPECT_DOUBLE_EQ(lk.evaluate(pose, off, 0, 1u << 2).keypoints, 0.0);
  // Cauchy: a keypoint 10 times farther costs far less than 100 times more.
  Pose shifted = pose;
  shifted.tx += 20;
  const double near = lk.evaluate(shifted, joints, 0).keypoints;
  shifted.tx += 180;
  const double far = lk.evaluate(shifted, joints, 0).keypoints;
  EXPECT_LT(far, near);
  EXPECT_GT(far, 10 * near);
  lk.set_keypoints(nullptr);
  EXPECT_EQ(lk.evaluate(shifted, joints, 0).keypoints, 0.0);
}


// ---- the networks on real photographs (the development set in ../shared) ---

namespace real {

std::string shared_dir() { return std::string(HANDCAP_SOURCE_DIR) + "/../shared/data/real"; }

struct Label {
  int frame, kp;
  double u, v;
};

std::vector<Label> read_labels(const std::string& path) {
  std::vector<Label> out;
  std::FILE* f = std::fopen(path.c_str(), "r");
  if (!f) return out;
  char line[256];
  if (std::fgets(line, sizeof line, f)) {
    Label l;
    while (std::fscanf(f, "%d,%d,%lf,%lf", &l.frame, &l.kp, &l.u, &l.v) == 4) out.push_back(l);
  }
  std::fclose(f);
  return out;
}

// One image through a colour source (platform/sources), as the product reads it.
std::vector<uint8_t> read_rgb(const std::string& path, int& w, int& h) {
  platform::SourceOptions o;
  o.layout = platform::FrameLayout::kRgb8;
  auto src = platform::open_source("dir:" + path, o);
  const platform::SourceInfo info = src->configure();
  w = info.width;
  h = info.height;
  std::vector<uint8_t> rgb(info.frame_bytes());
  src->start();
  platform::FrameMeta meta;
  EXPECT_EQ(src->read(rgb.data(), meta), platform::FrameStatus::kOk);
  src->stop();
  return rgb;
}

}  // namespace real

// OneHand10K stills (white studio and web photos, 21 minus the invisible
// keypoints labelled): MediaPipe Hands itself gets 10.6 px and PCK@20 0.90
// on them (docs/real.md); the same networks here must do as well within a
// pixel and a half.
TEST(HandLandmarker, FindsTheHandsOfRealStillsAsMediaPipeDoes) {
  const std::string dir = real::shared_dir() + "/stills/mmpose_onehand10k";
  const auto labels = real::read_labels(dir + "/labels.csv");
  if (labels.empty()) GTEST_SKIP() << "no development set at " << dir;
  double sum = 0;
  int n = 0, within20 = 0, frames = 0;
  for (int i = 0; i < 4; ++i) {
    char name[32];
    std::snprintf(name, sizeof name, "/frames/%06d.png", i);
    int w = 0, h = 0;
    const auto rgb = real::read_rgb(dir + name, w, h);
    HandLandmarker lm;
    lm.configure(w, h, LandmarkerParams{});
    HandLandmarks out;
    const LandmarkerStatus st = lm.process({rgb.data(), w, h, static_cast<std::ptrdiff_t>(w) * 3}, out);
    ASSERT_EQ(st, LandmarkerStatus::kDetected) << name;
    EXPECT_GT(out.presence, 0.9);
    ++frames;
    for (const auto& l : labels) {
      if (l.frame != i) continue;
      const double d = (out.points[static_cast<size_t>(l.kp)].head<2>() - Eigen::Vector2d(l.u, l.v)).norm();
      sum += d;
      ++n;
      within20 += d <= 20;
    }
  }
  EXPECT_EQ(frames, 4);
  ASSERT_GT(n, 50);
  EXPECT_LT(sum / n, 12.0);
  EXPECT_GE(static_cast<double>(within20) / n, 0.85);
}

// No hand: a frame of noise gives no detection and the tracker a no_hand row.
TEST(HandLandmarker, NoiseHasNoHand) {
  kernels::RgbImage img;
  img.allocate(320, 240);
  std::mt19937 rng(5);
  for (std::size_t i = 0; i < img.size_bytes(); ++i) img.data()[i] = static_cast<uint8_t>(rng() & 0x3f);
  HandLandmarker lm;
  lm.configure(320, 240, LandmarkerParams{});
  HandLandmarks out;
  EXPECT_EQ(lm.process(img.view(), out), LandmarkerStatus::kNoHand);
  KeypointObservation kp;
  to_observation(LandmarkerStatus::kNoHand, out, kp);
  EXPECT_FALSE(kp.hand);
}

}  // namespace
}  // namespace handcap
