// PalmPoseEstimator (paper sections 3 and 5): the tilt branch from fingertip
// extra points, continuity without them, the label-raster overload, statuses.
#include <cmath>
#include <limits>
#include <string_view>
#include <vector>

#include <gtest/gtest.h>

#include "engine/model/kinematics.hpp"
#include "engine/pose/palm_pose_estimator.hpp"
#include "engine/synth/postures.hpp"
#include "kernels/random/counter_rng.hpp"
#include "tests/unit/test_pose_fixtures.hpp"

using namespace handcap;

namespace {

constexpr int kW = 640, kH = 480;

const JointAngles& posture(std::string_view name) {
  for (const auto& p : synth::natural_postures())
    if (p.name == name) return p.joints;
  return synth::open_posture();
}


// Fingertips (keypoints 4, 8, 12, 16, 20) with their image positions at the
// true pose plus pixel noise: what the finger tracker would report.
std::vector<ExtraPoint> fingertips(const HandModel& m, const JointAngles& j, const Pose& truth, double noise_px,
                                   kernels::CounterRng& rng) {
  const HandGeometry g = forward_kinematics(m, j);
  std::vector<ExtraPoint> out;
  for (int f = 0; f < kFingers; ++f) {
    ExtraPoint e;
    e.model = g.keypoints[4 * f + 4];
    // One draw per statement: the evaluation order of function arguments is
    // unspecified (GCC: right to left on x86-64, left to right on aarch64).
    // y before x, the order the x86-64 build has always used.
    const double ny = rng.normal(), nx = rng.normal();
    e.image = project(truth, e.model) + noise_px * Eigen::Vector2d(nx, ny);
    out.push_back(e);
  }
  return out;
}

Pose tilted_pose(kernels::CounterRng& rng, double min_tilt, double max_tilt) {
  const double tilt = min_tilt + (max_tilt - min_tilt) * rng.uniform(), dir = 2 * M_PI * rng.uniform();
  Pose p;
  p.R = rotation_from_angles_deg(80 * rng.uniform() - 40, tilt * std::cos(dir), tilt * std::sin(dir));
  p.s = 1.3 + 0.3 * rng.uniform();
  p.tx = 300 + 40 * rng.uniform();
  p.ty = 230 + 40 * rng.uniform();
  return p;
}

}  // namespace

TEST(PalmPoseEstimator, FingertipsPickTheTiltBranchOfCurledHands) {
  // The prediction sits on the WRONG branch (mirrored tilt) and a few pixels
  // off: continuity alone keeps the wrong branch, the curled fingertips (off
  // the palm plane) reveal the right one.
  //
  // The usable flags come from a label raster drawn at the prediction, as in
  // the tracker, so its fingers are drawn on the wrong branch: they mask the
  // wrong part of the palm outline and leave real finger edges next to it
  // unmasked. The first call's palm fit suffers but must still land on the
  // right branch (within a quarter of the branch gap), and the tracker's next
  // pass, with the label raster redrawn at that estimate, is accurate (within
  // 3 degrees, fingertip RMS under 3 px). Measured: docs/pose.md, Figures.
  const HandModel& m = default_hand_model();
  test::EdgeFixture fx(m, kW, kH);
  PalmPoseEstimator est;
  est.configure(m, kW, kH);
  kernels::CounterRng rng(12);
  int runs = 0;
  for (const char* name : {"fist", "hook", "point", "grasp", "thumbs_up", "call"}) {
    for (int trial = 0; trial < 3; ++trial) {
      const JointAngles& j = posture(name);
      const Pose truth = tilted_pose(rng, 20.0, 45.0);
      fx.render(j, truth);
      const Eigen::Matrix3d turn = Eigen::AngleAxisd(3 * kRadPerDeg, Eigen::Vector3d::UnitZ()).toRotationMatrix();
      Pose pred = truth;
      pred.R = turn * mirrored_tilt(truth.R);
      pred.tx += 5;
      pred.ty -= 4;
      pred.s *= 1.03;
      const auto tips = fingertips(m, j, truth, 1.0, rng);
      const double tilt = std::acos(std::min(1.0, -truth.R(2, 2))) * kDegPerRad;
      const Eigen::Matrix3d wrong = mirrored_tilt(truth.R);
      const double branch_gap = rotation_angle_between_deg(truth.R, wrong);  // 2 * tilt
      PoseResult with, without;
      const auto& labels = fx.labels_at(j, pred);
      ASSERT_EQ(est.estimate(fx.edges(), pred, labels, RasterWindow{}, tips.data(), kFingers, with), PoseStatus::kOk);
      ASSERT_EQ(est.estimate(fx.edges(), pred, labels, RasterWindow{}, nullptr, 0, without), PoseStatus::kOk);
      // With fingertips: their branch, decided by them, the other one reported
      // as the alternative (also when its refinement left for the right branch).
      EXPECT_EQ(with.choice, BranchChoice::kExtraPoints) << name << " tilt " << tilt;
      EXPECT_LT(rotation_angle_between_deg(with.pose.R, truth.R), 0.25 * branch_gap) << name << " tilt " << tilt;
      EXPECT_LT(rotation_angle_between_deg(with.alternative.R, wrong),
                rotation_angle_between_deg(with.alternative.R, truth.R))
          << name << " tilt " << tilt;
      EXPECT_EQ(with.extra_used, kFingers);
      EXPECT_GT(with.alternative_extra_rms_px, 2.0 * with.extra_rms_px) << name;  // docs/pose.md, Figures
      // The tracker's next pass: prediction and label raster at that estimate.
      PoseResult again;
      ASSERT_EQ(est.estimate(fx.edges(), with.pose, fx.labels_at(j, with.pose), RasterWindow{}, tips.data(), kFingers,
                             again),
                PoseStatus::kOk);
      EXPECT_EQ(again.choice, BranchChoice::kExtraPoints) << name;
      EXPECT_LT(rotation_angle_between_deg(again.pose.R, truth.R), 3.0) << name << " tilt " << tilt;
      EXPECT_LT(again.extra_rms_px, 3.0) << name;
      EXPECT_GT(again.alternative_extra_rms_px, 2.0 * again.extra_rms_px) << name;
      // Without fingertips: continuity, i.e. the (wrong) predicted branch, and
      // the alternative is its mirror: the same palm image.
      EXPECT_EQ(without.choice, BranchChoice::kContinuity);
      EXPECT_GT(rotation_angle_between_deg(without.pose.R, truth.R), 10.0) << name;
      EXPECT_LT(rotation_angle_between_deg(without.alternative.R, mirrored_tilt(without.pose.R)), 1e-6) << name;
      // With the flags of the right fingers (label raster at the prediction's
      // palm pose, right branch) the outline alone fits: the right branch is
      // the alternative, the prediction's branch is kept (measured: docs/pose.md,
      // Figures).
      PoseResult fair;
      Pose pred_right = pred;
      pred_right.R = turn * truth.R;
      ASSERT_EQ(est.estimate(fx.edges(), pred, fx.labels_at(j, pred_right), RasterWindow{}, nullptr, 0, fair),
                PoseStatus::kOk);
      EXPECT_EQ(fair.choice, BranchChoice::kContinuity);
      EXPECT_GT(rotation_angle_between_deg(fair.pose.R, truth.R), 10.0) << name;
      EXPECT_LT(rotation_angle_between_deg(fair.alternative.R, truth.R), 3.0) << name;
      ++runs;
    }
  }
  EXPECT_EQ(runs, 18);
}

TEST(PalmPoseEstimator, ContinuityPicksTheBranchNearThePrediction) {
  const HandModel& m = default_hand_model();
  test::EdgeFixture fx(m, kW, kH);
  PalmPoseEstimator est;
  est.configure(m, kW, kH);
  kernels::CounterRng rng(4);
  for (int trial = 0; trial < 6; ++trial) {
    const JointAngles& j = posture(trial % 2 ? "open" : "spread");
    const Pose truth = tilted_pose(rng, 15.0, 40.0);
    fx.render(j, truth);
    Pose pred = truth;
    pred.R = Eigen::AngleAxisd(2 * kRadPerDeg, Eigen::Vector3d(1, 1, 0).normalized()).toRotationMatrix() * truth.R;
    pred.tx -= 6;
    PoseResult r;
    ASSERT_EQ(est.estimate(fx.edges(), pred, fx.labels_at(j, pred), RasterWindow{}, nullptr, 0, r), PoseStatus::kOk);
    EXPECT_EQ(r.choice, BranchChoice::kContinuity);
    EXPECT_LT(rotation_angle_between_deg(r.pose.R, truth.R), 2.0);
    EXPECT_LT(rotation_angle_between_deg(r.alternative.R, mirrored_tilt(truth.R)), 2.0);
    EXPECT_GT(r.iterations, 0);
    EXPECT_GT(r.matched, 30);
    EXPECT_LT(r.mean_residual_px, 0.5);
  }
}

TEST(PalmPoseEstimator, FingertipsInThePalmPlaneLeaveTheChoiceToContinuity) {
  // All joints zero: every fingertip lies in the palm plane, so both branches
  // explain them equally well.
  const HandModel& m = default_hand_model();
  test::EdgeFixture fx(m, kW, kH);
  PalmPoseEstimator est;
  est.configure(m, kW, kH);
  kernels::CounterRng rng(19);
  const JointAngles flat{};
  for (int trial = 0; trial < 4; ++trial) {
    const Pose truth = tilted_pose(rng, 20.0, 40.0);
    fx.render(flat, truth);
    const auto tips = fingertips(m, flat, truth, 0.5, rng);
    PoseResult r;
    ASSERT_EQ(est.estimate(fx.edges(), truth, fx.labels_at(flat, truth), RasterWindow{}, tips.data(), kFingers, r),
              PoseStatus::kOk);
    EXPECT_EQ(r.choice, BranchChoice::kContinuity);
    EXPECT_LT(rotation_angle_between_deg(r.pose.R, truth.R), 2.0);
  }
}

TEST(PalmPoseEstimator, LabelRasterOverloadEqualsPrecomputedFlags) {
  const HandModel& m = default_hand_model();
  test::EdgeFixture fx(m, kW, kH);
  PalmPoseEstimator est;
  est.configure(m, kW, kH);
  kernels::CounterRng rng(6);
  const JointAngles& j = posture("grasp");
  const Pose truth = tilted_pose(rng, 10.0, 30.0);
  fx.render(j, truth);
  Pose pred = truth;
  pred.tx += 8;
  const auto& labels = fx.labels_at(j, pred);
  std::vector<uint8_t> flags(est.contour().size());
  est.compute_usability(labels, RasterWindow{}, pred, flags.data());
  PoseResult a, b;
  ASSERT_EQ(est.estimate(fx.edges(), pred, labels, RasterWindow{}, nullptr, 0, a), PoseStatus::kOk);
  ASSERT_EQ(est.estimate(fx.edges(), pred, flags.data(), nullptr, 0, b), PoseStatus::kOk);
  EXPECT_EQ(a.usable, b.usable);
  EXPECT_LT(a.usable, est.contour().size());
  EXPECT_EQ(a.pose.R, b.pose.R);
  EXPECT_EQ(a.pose.tx, b.pose.tx);
  // Deterministic: the same call again gives the same bits.
  PoseResult c;
  ASSERT_EQ(est.estimate(fx.edges(), pred, labels, RasterWindow{}, nullptr, 0, c), PoseStatus::kOk);
  EXPECT_EQ(a.pose.R, c.pose.R);
  EXPECT_EQ(a.pose.s, c.pose.s);
}

TEST(PalmPoseEstimator, BadExtraPointsReturnAStatus) {
  const HandModel& m = default_hand_model();
  test::EdgeFixture fx(m, kW, kH);
  PalmPoseParams params;
  params.max_extra_points = 5;
  PalmPoseEstimator est;
  est.configure(m, kW, kH, params);
  kernels::CounterRng rng(2);
  const JointAngles& j = posture("fist");
  const Pose truth = tilted_pose(rng, 20.0, 30.0);
  fx.render(j, truth);
  auto tips = fingertips(m, j, truth, 0.0, rng);
  PoseResult r;
  std::vector<ExtraPoint> six(6, tips[0]);
  EXPECT_EQ(est.estimate(fx.edges(), truth, nullptr, six.data(), 6, r), PoseStatus::kBadInput);
  EXPECT_EQ(est.estimate(fx.edges(), truth, nullptr, tips.data(), -1, r), PoseStatus::kBadInput);
  EXPECT_EQ(est.estimate(fx.edges(), truth, nullptr, nullptr, 3, r), PoseStatus::kBadInput);
  tips[2].image.x() = std::numeric_limits<double>::quiet_NaN();
  EXPECT_EQ(est.estimate(fx.edges(), truth, nullptr, tips.data(), kFingers, r), PoseStatus::kNonFinite);
  EXPECT_TRUE(r.pose.R.allFinite() && std::isfinite(r.pose.s) && std::isfinite(r.pose.tx));
  // A NaN point with weight 0 is simply not used.
  tips[2].weight = 0.0;
  EXPECT_EQ(est.estimate(fx.edges(), truth, nullptr, tips.data(), kFingers, r), PoseStatus::kOk);
  EXPECT_EQ(r.extra_used, kFingers - 1);
  // The result is that of the four valid points alone. The accuracy check needs
  // the usable flags: on a fist, with every contour point usable, the curled
  // fingers' edges over the palm outline pull the ICP off even from the true
  // pose (section 5; measured: docs/pose.md, Figures).
  const auto& labels = fx.labels_at(j, truth);
  ASSERT_EQ(est.estimate(fx.edges(), truth, labels, RasterWindow{}, tips.data(), kFingers, r), PoseStatus::kOk);
  EXPECT_EQ(r.extra_used, kFingers - 1);
  EXPECT_LT(rotation_angle_between_deg(r.pose.R, truth.R), 2.0);  // docs/pose.md, Figures
  const std::vector<ExtraPoint> valid = {tips[0], tips[1], tips[3], tips[4]};
  PoseResult r4;
  ASSERT_EQ(est.estimate(fx.edges(), truth, labels, RasterWindow{}, valid.data(), 4, r4), PoseStatus::kOk);
  EXPECT_EQ(r.pose.R, r4.pose.R);
  EXPECT_EQ(r.pose.s, r4.pose.s);
  EXPECT_EQ(r.pose.tx, r4.pose.tx);
  EXPECT_EQ(r.extra_rms_px, r4.extra_rms_px);
}
