// Levenberg-Marquardt refinement on 3-D <-> 2-D correspondences (paper section
// 5, extra points): convergence, tilt-branch discrimination by off-plane
// points, degenerate input.
#include <cmath>
#include <limits>
#include <vector>

#include <gtest/gtest.h>

#include "engine/model/kinematics.hpp"
#include "engine/pose/palm_icp.hpp"
#include "engine/pose/planar_pose.hpp"
#include "engine/pose/pose_refine.hpp"
#include "engine/synth/postures.hpp"
#include "kernels/random/counter_rng.hpp"

using namespace handcap;

namespace {

// Palm contour (z = 0) plus the fingertips of a posture: the estimator's
// refinement problem.
struct Scene {
  std::vector<Eigen::Vector3d> model;
  std::vector<Eigen::Vector2d> image;
  std::vector<double> weight;
  int palm = 0;
};

Scene make_scene(const Pose& truth, const JointAngles& joints) {
  Scene sc;
  const HandModel& m = default_hand_model();
  for (const auto& p : sample_palm_contour(m.palm_polygon, 3.0).points) sc.model.emplace_back(p.x(), p.y(), 0.0);
  sc.palm = static_cast<int>(sc.model.size());
  const HandGeometry g = forward_kinematics(m, joints);
  for (int f = 0; f < kFingers; ++f) sc.model.push_back(g.keypoints[4 * f + 4]);
  for (const auto& X : sc.model) sc.image.push_back(project(truth, X));
  sc.weight.assign(sc.model.size(), 1.0);
  for (std::size_t i = sc.palm; i < sc.model.size(); ++i) sc.weight[i] = 4.0;
  return sc;
}

const JointAngles& posture(std::string_view name) {
  for (const auto& p : synth::natural_postures())
    if (p.name == name) return p.joints;
  return synth::open_posture();
}

}  // namespace

TEST(PoseRefine, ConvergesToTheTruthOnExactNonPlanarCorrespondences) {
  kernels::CounterRng rng(5);
  for (int trial = 0; trial < 30; ++trial) {
    Pose truth;
    // One draw per statement: the evaluation order of function arguments is
    // unspecified (GCC: right to left on x86-64, left to right on aarch64).
    // Last argument first, the order the x86-64 build has always used.
    const double tilt_y = 50 * rng.uniform() - 25, tilt_x = 50 * rng.uniform() - 25, psi = 360 * rng.uniform() - 180;
    truth.R = rotation_from_angles_deg(psi, tilt_x, tilt_y);
    truth.s = 1.0 + rng.uniform();
    truth.tx = 320;
    truth.ty = 240;
    const Scene sc = make_scene(truth, posture("fist"));
    Pose start = truth;
    const double az = rng.normal(), ay = rng.normal(), ax = rng.normal();  // as above: z first
    start.R = Eigen::AngleAxisd(6.0 * kRadPerDeg, Eigen::Vector3d(ax, ay, az).normalized())
                  .toRotationMatrix() *
              truth.R;
    start.s *= 1.05;
    start.tx += 6;
    start.ty -= 4;
    RefineParams params;
    params.max_iterations = 30;
    RefineReport rep;
    ASSERT_EQ(refine_pose(sc.model.data(), sc.image.data(), sc.weight.data(), static_cast<int>(sc.model.size()),
                          params, start, rep),
              PoseStatus::kOk);
    EXPECT_LT(rotation_angle_between_deg(start.R, truth.R), 1e-6);
    EXPECT_NEAR(start.s, truth.s, 1e-8);
    EXPECT_NEAR(start.tx, truth.tx, 1e-6);
    EXPECT_NEAR(start.ty, truth.ty, 1e-6);
    EXPECT_LT(rep.cost, 1e-12);
    EXPECT_GT(rep.initial_cost, 1.0);
    EXPECT_LT((start.R.transpose() * start.R - Eigen::Matrix3d::Identity()).norm(), 1e-12);
  }
}

TEST(PoseRefine, OffPlanePointsSeparateTheTwoTiltBranches) {
  // The planar solution of the palm alone gives two candidates; refined with
  // curled fingertips (off the palm plane) the true one ends with a far lower
  // cost, the mirrored one cannot explain the fingertips.
  kernels::CounterRng rng(9);
  int crossed = 0, total = 0;
  for (const char* name : {"fist", "hook", "point", "grasp"}) {
    for (int trial = 0; trial < 10; ++trial) {
      const double tilt = 15.0 + 35.0 * rng.uniform(), dir = 2 * M_PI * rng.uniform();
      Pose truth;
      truth.R = rotation_from_angles_deg(60 * rng.uniform() - 30, tilt * std::cos(dir), tilt * std::sin(dir));
      truth.s = 1.5;
      truth.tx = 320;
      truth.ty = 240;
      const Scene sc = make_scene(truth, posture(name));
      std::vector<Eigen::Vector2d> palm_model;
      for (int i = 0; i < sc.palm; ++i) palm_model.emplace_back(sc.model[i].x(), sc.model[i].y());
      PlanarPoseSolution sol;
      ASSERT_EQ(solve_planar_pose(palm_model.data(), sc.image.data(), nullptr, sc.palm, sol), PoseStatus::kOk);
      double cost[2];
      Pose refined[2] = {sol.candidates[0], sol.candidates[1]};
      for (int k = 0; k < 2; ++k) {
        RefineReport rep;
        ASSERT_EQ(refine_pose(sc.model.data(), sc.image.data(), sc.weight.data(), static_cast<int>(sc.model.size()),
                              RefineParams{}, refined[k], rep),
                  PoseStatus::kOk);
        cost[k] = rep.cost;
      }
      // Before refinement the mirrored candidate misplaces the fingertips.
      const int right = closest_candidate(sol.candidates, truth.R);
      const double wrong_cost = reprojection_cost(sc.model.data() + sc.palm, sc.image.data() + sc.palm,
                                                  sc.weight.data() + sc.palm, kFingers, sol.candidates[1 - right]);
      EXPECT_GT(wrong_cost, 100.0) << name << " tilt " << tilt;
      // After it the lower cost is the truth; the other start either ends
      // there too (LM crossed over) or keeps a much higher cost.
      const int better = cost[1] < cost[0] ? 1 : 0;
      EXPECT_LT(rotation_angle_between_deg(refined[better].R, truth.R), 1e-4) << name << " tilt " << tilt;
      if (rotation_angle_between_deg(refined[1 - better].R, truth.R) > 1.0) {
        EXPECT_GT(cost[1 - better], 10.0 * cost[better] + 10.0) << name;
      } else {
        ++crossed;
      }
      ++total;
    }
  }
  RecordProperty("wrong_branch_refined_onto_truth", std::to_string(crossed) + "/" + std::to_string(total));
}

TEST(PoseRefine, DegenerateInputLeavesThePoseUnchanged) {
  Pose truth;
  truth.s = 1.5;
  const Scene sc = make_scene(truth, posture("fist"));
  const int n = static_cast<int>(sc.model.size());
  Pose p = truth;
  p.tx = 3;
  RefineReport rep;
  EXPECT_EQ(refine_pose(sc.model.data(), sc.image.data(), nullptr, 2, RefineParams{}, p, rep),
            PoseStatus::kTooFewPoints);
  std::vector<double> zero(n, 0.0);
  EXPECT_EQ(refine_pose(sc.model.data(), sc.image.data(), zero.data(), n, RefineParams{}, p, rep),
            PoseStatus::kTooFewPoints);
  auto image = sc.image;
  image[4].x() = std::numeric_limits<double>::quiet_NaN();
  EXPECT_EQ(refine_pose(sc.model.data(), image.data(), nullptr, n, RefineParams{}, p, rep), PoseStatus::kNonFinite);
  EXPECT_EQ(p.tx, 3.0);
  EXPECT_TRUE(p.R.allFinite());
  Pose nan_pose = truth;
  nan_pose.s = std::numeric_limits<double>::quiet_NaN();
  EXPECT_EQ(refine_pose(sc.model.data(), sc.image.data(), nullptr, n, RefineParams{}, nan_pose, rep),
            PoseStatus::kNonFinite);
}
