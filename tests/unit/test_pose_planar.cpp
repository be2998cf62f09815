// Planar pose under scaled orthographic projection (paper 3.1 and Appendix):
// exact recovery on both tilt branches, the quadratic (14) against independent
// numerics, factorization = weighted least squares, noise behaviour, and the
// degenerate inputs.
#include <cmath>
#include <limits>
#include <vector>

#include <Eigen/QR>
#include <Eigen/SVD>
#include <gtest/gtest.h>

#include "engine/model/hand_model.hpp"
#include "engine/pose/palm_icp.hpp"
#include "engine/pose/planar_pose.hpp"
#include "kernels/random/counter_rng.hpp"

using namespace handcap;

namespace {

constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();

// Random pose: in-plane turn anywhere, tilt of magnitude up to max_tilt in a
// random direction, scale 0.5-3 px/mm, anywhere in a 640x480 frame.
Pose random_pose(kernels::CounterRng& rng, double max_tilt_deg, double min_tilt_deg = 0.0) {
  const double tilt = min_tilt_deg + (max_tilt_deg - min_tilt_deg) * rng.uniform();
  const double dir = 2.0 * M_PI * rng.uniform();
  Pose p;
  p.R = rotation_from_angles_deg(360.0 * rng.uniform() - 180.0, tilt * std::cos(dir), tilt * std::sin(dir));
  p.s = 0.5 + 2.5 * rng.uniform();
  p.tx = 640.0 * rng.uniform();
  p.ty = 480.0 * rng.uniform();
  return p;
}

std::vector<Eigen::Vector2d> palm_points() {
  return sample_palm_contour(default_hand_model().palm_polygon, 3.0).points;
}

std::vector<Eigen::Vector2d> project_all(const Pose& pose, const std::vector<Eigen::Vector2d>& model) {
  std::vector<Eigen::Vector2d> out;
  for (const auto& x : model) out.push_back(project(pose, Eigen::Vector3d(x.x(), x.y(), 0.0)));
  return out;
}

double max_abs(const Eigen::Matrix3d& M) { return M.cwiseAbs().maxCoeff(); }

bool is_rotation(const Eigen::Matrix3d& R, double tol) {
  return max_abs(R.transpose() * R - Eigen::Matrix3d::Identity()) < tol && std::abs(R.determinant() - 1.0) < tol;
}

bool finite_pose(const Pose& p) {
  return p.R.allFinite() && std::isfinite(p.s) && std::isfinite(p.tx) && std::isfinite(p.ty);
}

// Index of the candidate equal to the truth (closest rotation).
int truth_branch(const PlanarPoseSolution& sol, const Pose& truth) {
  return closest_candidate(sol.candidates, truth.R);
}

// Gaussian noise vectors, one draw per statement: the evaluation order of
// function arguments is unspecified (GCC: right to left on x86-64, left to
// right on aarch64), so Vector2d(rng.normal(), rng.normal()) differs between
// the two. Last component first, the order the x86-64 build has always used.
Eigen::Vector2d normal2(kernels::CounterRng& rng) {
  const double y = rng.normal(), x = rng.normal();
  return {x, y};
}
Eigen::Vector3d normal3(kernels::CounterRng& rng) {
  const double z = rng.normal(), y = rng.normal(), x = rng.normal();
  return {x, y, z};
}

}  // namespace

TEST(PlanarPose, ExactCorrespondencesRecoverThePoseOnOneOfBothBranches) {
  kernels::CounterRng rng(101);
  const auto model = palm_points();
  int branch_hits[2] = {0, 0};
  for (int trial = 0; trial < 300; ++trial) {
    const Pose truth = random_pose(rng, 60.0);
    const auto image = project_all(truth, model);
    PlanarPoseSolution sol;
    ASSERT_EQ(solve_planar_pose(model.data(), image.data(), nullptr, static_cast<int>(model.size()), sol),
              PoseStatus::kOk);
    const int k = truth_branch(sol, truth);
    ++branch_hits[k];
    const Pose& est = sol.candidates[k];
    EXPECT_LT(max_abs(est.R - truth.R), 1e-6) << "trial " << trial;
    EXPECT_NEAR(est.s, truth.s, 1e-6 * truth.s);
    EXPECT_NEAR(est.tx, truth.tx, 1e-6);
    EXPECT_NEAR(est.ty, truth.ty, 1e-6);
    // The other branch: a proper rotation, the truth's third row and column
    // mirrored in (R31, R32) and (R13, R23), the same scale and translation...
    const Pose& other = sol.candidates[1 - k];
    EXPECT_TRUE(is_rotation(other.R, 1e-9));
    EXPECT_TRUE(is_rotation(est.R, 1e-9));
    EXPECT_NEAR(other.R(2, 0), -truth.R(2, 0), 1e-6);
    EXPECT_NEAR(other.R(2, 1), -truth.R(2, 1), 1e-6);
    EXPECT_NEAR(other.R(0, 2), -truth.R(0, 2), 1e-6);
    EXPECT_NEAR(other.R(1, 2), -truth.R(1, 2), 1e-6);
    EXPECT_NEAR(other.s, truth.s, 1e-6 * truth.s);
    // ... and it projects every palm point to the same image point.
    const auto again = project_all(other, model);
    for (std::size_t i = 0; i < model.size(); ++i) EXPECT_LT((again[i] - image[i]).norm(), 1e-6);
    // Where the palm is tilted the two branches are distinct rotations.
    const double tilt = std::hypot(truth.R(2, 0), truth.R(2, 1));
    if (tilt > 0.05) {
      EXPECT_GT(rotation_angle_between_deg(other.R, truth.R), 1.0);
    }
  }
  // The truth lands on both branch indices over random poses: the order is a
  // convention, not the answer.
  EXPECT_GT(branch_hits[0], 50);
  EXPECT_GT(branch_hits[1], 50);
}

TEST(PlanarPose, WeightsSelectTheCorrespondencesAndZeroWeightGarbageIsIgnored) {
  kernels::CounterRng rng(7);
  const auto model = palm_points();
  const Pose truth = random_pose(rng, 50.0, 20.0);
  auto image = project_all(truth, model);
  std::vector<double> w(model.size());
  std::vector<Eigen::Vector2d> model_g = model;
  for (std::size_t i = 0; i < model.size(); ++i) {
    w[i] = (i % 3 == 0) ? 0.0 : 0.5 + rng.uniform();
    if (w[i] == 0.0) {  // unmatched points may hold anything
      image[i] = Eigen::Vector2d(kNaN, 1e300);
      model_g[i] = Eigen::Vector2d(kNaN, kNaN);
    }
  }
  PlanarPoseSolution sol;
  ASSERT_EQ(solve_planar_pose(model_g.data(), image.data(), w.data(), static_cast<int>(model.size()), sol),
            PoseStatus::kOk);
  const Pose& est = sol.candidates[truth_branch(sol, truth)];
  EXPECT_LT(max_abs(est.R - truth.R), 1e-6);
  EXPECT_NEAR(est.s, truth.s, 1e-6 * truth.s);
  EXPECT_NEAR(est.tx, truth.tx, 1e-6);
  EXPECT_NEAR(est.ty, truth.ty, 1e-6);
}

TEST(PlanarPose, PalmParallelToTheImageGivesTwoEqualCandidates) {
  const auto model = palm_points();
  Pose truth;  // R = diag(1, -1, -1): facing the camera, fingers up
  truth.s = 1.7;
  truth.tx = 300;
  truth.ty = 200;
  for (double psi : {0.0, 33.0, -120.0}) {
    truth.R = rotation_from_angles_deg(psi, 0.0, 0.0);
    const auto image = project_all(truth, model);
    PlanarPoseSolution sol;
    ASSERT_EQ(solve_planar_pose(model.data(), image.data(), nullptr, static_cast<int>(model.size()), sol),
              PoseStatus::kOk);
    for (const Pose& c : sol.candidates) {
      EXPECT_LT(max_abs(c.R - truth.R), 1e-6);
      EXPECT_NEAR(c.s, truth.s, 1e-9);
    }
  }
}

TEST(PlanarPose, BackOfTheHandAndSteepTiltsAreRecovered) {
  kernels::CounterRng rng(55);
  const auto model = palm_points();
  for (double tilt : {75.0, 85.0, 120.0, 170.0}) {  // > 90: the back of the palm faces the camera
    Pose truth;
    truth.R = rotation_from_angles_deg(40.0 * rng.uniform(), tilt, 0.0);
    truth.s = 2.0;
    truth.tx = 320;
    truth.ty = 240;
    const auto image = project_all(truth, model);
    PlanarPoseSolution sol;
    ASSERT_EQ(solve_planar_pose(model.data(), image.data(), nullptr, static_cast<int>(model.size()), sol),
              PoseStatus::kOk);
    const Pose& est = sol.candidates[truth_branch(sol, truth)];
    EXPECT_LT(max_abs(est.R - truth.R), 1e-6) << tilt;
    EXPECT_NEAR(est.s, truth.s, 1e-6);
  }
}

TEST(PlanarPose, R31NearZeroUsesTheSymmetricFormulation) {
  // Tilt about the hand's own x axis: R31 = 0 exactly (eq. 13 would divide by
  // zero), then R31 growing from 1e-12 upward; the recovery must be continuous.
  const auto model = palm_points();
  for (double eps : {0.0, 1e-12, 1e-9, 1e-6, 1e-3}) {
    for (double tilt_deg : {0.0, 1e-4, 0.5, 30.0, 60.0}) {
      Pose truth;
      truth.R = rotation_from_angles_deg(25.0, 0.0, 0.0) *
                Eigen::AngleAxisd(tilt_deg * kRadPerDeg, Eigen::Vector3d::UnitX()).toRotationMatrix() *
                Eigen::AngleAxisd(eps, Eigen::Vector3d::UnitY()).toRotationMatrix();
      truth.s = 1.3;
      truth.tx = 100;
      truth.ty = 50;
      const auto image = project_all(truth, model);
      PlanarPoseSolution sol;
      ASSERT_EQ(solve_planar_pose(model.data(), image.data(), nullptr, static_cast<int>(model.size()), sol),
                PoseStatus::kOk);
      const Pose& est = sol.candidates[truth_branch(sol, truth)];
      EXPECT_LT(max_abs(est.R - truth.R), 1e-6) << "eps " << eps << " tilt " << tilt_deg;
      EXPECT_NEAR(est.s, truth.s, 1e-9);
    }
  }
}

TEST(AppendixQuadratic, RootsMatchAnIndependentNumericSolution) {
  // (14) in q = R31^2 against (a) the residual of the polynomial, (b) a sign
  // scan + bisection of the same quartic written in R31, and (c) the closed
  // form t3^2 = 1 / sigma_max(B)^2, i.e. q = 1 - b1^2 / sigma_max^2, from an SVD.
  kernels::CounterRng rng(3);
  for (int trial = 0; trial < 500; ++trial) {
    Eigen::Matrix2d B;
    for (int k = 0; k < 4; ++k) B(k / 2, k % 2) = 4.0 * rng.uniform() - 2.0;
    if (trial % 5 == 0) B.col(1) = B.col(0).unitOrthogonal() * B.col(0).norm() * (0.2 + rng.uniform());  // d = 0
    const double b1 = B.col(0).squaredNorm(), b2 = B.col(1).squaredNorm(), d = B.col(0).dot(B.col(1));
    std::array<double, 2> roots;
    const int count = solve_appendix_quadratic(b1, b2, d, roots);
    ASSERT_GE(count, 1);
    const double a = b1 * b2 - d * d, b = 2 * d * d - b1 * b2 + b1 * b1, c = -d * d;
    for (int k = 0; k < count; ++k) {
      const double q = roots[k];
      // Relative to the size of the products the coefficients are made of, not
      // of the coefficients: a = b1 b2 - d^2 cancels when B is nearly singular,
      // and a compiler that fuses a*b+c (GCC on aarch64) rounds a and b
      // differently here than in the solver.
      const double scale = (b1 * b2 + d * d) * q * q + (2 * d * d + b1 * b2 + b1 * b1) * std::abs(q) + d * d;
      EXPECT_LE(std::abs((a * q + b) * q + c), 1e-13 * scale);
    }
    // At most one positive root (a >= 0, c <= 0).
    const double q = roots[count - 1];
    if (count == 2) {
      EXPECT_LE(roots[0], 1e-12);
    }
    const double smax = Eigen::JacobiSVD<Eigen::Matrix2d>(B).singularValues()(0);
    const double q_svd = 1.0 - b1 / (smax * smax);
    EXPECT_NEAR(q, q_svd, 1e-9) << "trial " << trial;
    // Scan f(r) = a r^4 + b r^2 + c over r in (0, 1] and bisect the sign change.
    auto f = [&](double r) { return (a * r * r + b) * r * r + c; };
    double lo = 0.0, hi = -1.0;
    for (int i = 1; i <= 4000; ++i) {
      const double r0 = (i - 1) / 4000.0, r1 = i / 4000.0;
      if ((f(r0) <= 0.0) != (f(r1) <= 0.0)) {
        lo = r0;
        hi = r1;
        break;
      }
    }
    if (hi > 0.0) {
      for (int i = 0; i < 200; ++i) {
        const double mid = 0.5 * (lo + hi);
        ((f(mid) <= 0.0) == (f(lo) <= 0.0) ? lo : hi) = mid;
      }
      EXPECT_NEAR(std::sqrt(std::max(0.0, q)), 0.5 * (lo + hi), 1e-9) << "trial " << trial;
    } else {
      EXPECT_LT(q, 1e-12);  // root at r = 0 (d = 0) or beyond 1 (not a rotation)
    }
  }
}

TEST(AppendixQuadratic, DegenerateCoefficients) {
  std::array<double, 2> r;
  // d = 0: roots 0 and 1 - b1^2 / b2^2.
  ASSERT_EQ(solve_appendix_quadratic(4.0, 1.0, 0.0, r), 2);
  EXPECT_DOUBLE_EQ(r[1], 0.0);
  EXPECT_DOUBLE_EQ(r[0], 1.0 - 4.0 / 1.0);
  // a = 0 (rank-1 B): linear, q = d^2 / b.
  ASSERT_EQ(solve_appendix_quadratic(1.0, 1.0, 1.0, r), 1);
  EXPECT_DOUBLE_EQ(r[0], 1.0 / 2.0);
  EXPECT_EQ(solve_appendix_quadratic(kNaN, 1.0, 0.0, r), 0);
}

TEST(RotationsFromB, EveryNonZeroBIsTheImageOfTwoProperRotations) {
  kernels::CounterRng rng(17);
  for (int trial = 0; trial < 500; ++trial) {
    Eigen::Matrix2d B;
    for (int k = 0; k < 4; ++k) B(k / 2, k % 2) = 6.0 * rng.uniform() - 3.0;
    RotationCandidates rc;
    ASSERT_EQ(rotations_from_B(B, rc), PoseStatus::kOk);
    EXPECT_GT(rc.s, 0.0);
    for (const auto& R : rc.R) {
      EXPECT_TRUE(is_rotation(R, 1e-12));
      EXPECT_LT((rc.s * R.topLeftCorner<2, 2>() - B).cwiseAbs().maxCoeff(), 1e-10 * (1.0 + B.norm()));
    }
    // The scale is the largest singular value of B (the unforeshortened axis).
    EXPECT_NEAR(rc.s, Eigen::JacobiSVD<Eigen::Matrix2d>(B).singularValues()(0), 1e-10 * rc.s);
  }
}

TEST(RotationsFromB, EdgeOnAndDegenerateB) {
  RotationCandidates rc;
  // Rank 1: the palm seen edge-on (tilt 90 degrees). Valid, finite.
  Eigen::Matrix2d edge_on;
  edge_on << 1.5, 0.0, 0.0, 0.0;
  ASSERT_EQ(rotations_from_B(edge_on, rc), PoseStatus::kOk);
  EXPECT_TRUE(is_rotation(rc.R[0], 1e-12));
  EXPECT_NEAR(rc.R[0](2, 2), 0.0, 1e-12);
  EXPECT_NEAR(rc.s, 1.5, 1e-12);
  // All image points in one spot: B = 0.
  EXPECT_EQ(rotations_from_B(Eigen::Matrix2d::Zero(), rc), PoseStatus::kDegenerate);
  EXPECT_TRUE(rc.R[0].allFinite() && std::isfinite(rc.s));
  Eigen::Matrix2d bad = Eigen::Matrix2d::Identity();
  bad(0, 1) = kNaN;
  EXPECT_EQ(rotations_from_B(bad, rc), PoseStatus::kNonFinite);
  EXPECT_TRUE(rc.R[0].allFinite() && std::isfinite(rc.s));
}

TEST(Factorization, KnownShapeIsWeightedLeastSquaresAndRank2SvdAgreesOnExactData) {
  kernels::CounterRng rng(23);
  const auto model = palm_points();
  const int n = static_cast<int>(model.size());
  for (int trial = 0; trial < 20; ++trial) {
    const Pose truth = random_pose(rng, 60.0);
    auto image = project_all(truth, model);
    std::vector<double> w(n);
    for (int i = 0; i < n; ++i) w[i] = 0.2 + rng.uniform();
    // Exact data: both factorizations give the true B = s A.
    AffineFit known, svd;
    ASSERT_EQ(fit_planar_affine(model.data(), image.data(), w.data(), n, Factorization::kKnownShape, known),
              PoseStatus::kOk);
    ASSERT_EQ(fit_planar_affine(model.data(), image.data(), w.data(), n, Factorization::kRank2Svd, svd),
              PoseStatus::kOk);
    const Eigen::Matrix2d B_true = truth.s * truth.R.topLeftCorner<2, 2>();
    EXPECT_LT((known.B - B_true).cwiseAbs().maxCoeff(), 1e-9);
    EXPECT_LT((svd.B - B_true).cwiseAbs().maxCoeff(), 1e-9);

    // Noisy data: kKnownShape equals an independent weighted least-squares
    // solve of m = B x + t (QR on the stacked 2N x 6 system) ...
    for (auto& m : image) m += normal2(rng);
    ASSERT_EQ(fit_planar_affine(model.data(), image.data(), w.data(), n, Factorization::kKnownShape, known),
              PoseStatus::kOk);
    ASSERT_EQ(fit_planar_affine(model.data(), image.data(), w.data(), n, Factorization::kRank2Svd, svd),
              PoseStatus::kOk);
    Eigen::MatrixXd A = Eigen::MatrixXd::Zero(2 * n, 6);
    Eigen::VectorXd y(2 * n);
    for (int i = 0; i < n; ++i) {
      const double sw = std::sqrt(w[i]);
      A.row(2 * i) << sw * model[i].x(), sw * model[i].y(), 0, 0, sw, 0;
      A.row(2 * i + 1) << 0, 0, sw * model[i].x(), sw * model[i].y(), 0, sw;
      y(2 * i) = sw * image[i].x();
      y(2 * i + 1) = sw * image[i].y();
    }
    const Eigen::VectorXd theta = A.colPivHouseholderQr().solve(y);
    Eigen::Matrix2d B_ls;
    B_ls << theta(0), theta(1), theta(2), theta(3);
    EXPECT_LT((known.B - B_ls).cwiseAbs().maxCoeff(), 1e-10);
    const Eigen::Vector2d t_known = known.image_centroid - known.B * known.model_centroid;
    EXPECT_LT((t_known - Eigen::Vector2d(theta(4), theta(5))).norm(), 1e-8);
    // ... so its weighted image residual is minimal: the rank-2 SVD (total
    // least squares) is close but not better.
    auto residual = [&](const AffineFit& f) {
      double r = 0.0;
      for (int i = 0; i < n; ++i)
        r += w[i] * (f.B * (model[i] - f.model_centroid) + f.image_centroid - image[i]).squaredNorm();
      return r;
    };
    EXPECT_LE(residual(known), residual(svd) * (1.0 + 1e-12));
    EXPECT_LT((svd.B - known.B).cwiseAbs().maxCoeff(), 0.05 * truth.s);
  }
}

TEST(PlanarPose, ErrorGrowsLinearlyWithCorrespondenceNoise) {
  // 113 palm contour points, tilts 20-60 degrees (near a frontal palm the tilt
  // is second order in B and its error grows like sqrt(noise): docs/pose.md).
  const auto model = palm_points();
  const int n = static_cast<int>(model.size());
  const double sigmas[] = {0.25, 0.5, 1.0, 2.0, 4.0};
  double rot_rms[5], scale_rms[5], trans_rms[5];
  for (int k = 0; k < 5; ++k) {
    kernels::CounterRng rng(900 + k);
    double r2 = 0, s2 = 0, t2 = 0;
    const int trials = 300;
    for (int trial = 0; trial < trials; ++trial) {
      Pose truth = random_pose(rng, 60.0, 20.0);
      truth.s = 1.5;
      auto image = project_all(truth, model);
      for (auto& m : image) m += sigmas[k] * normal2(rng);
      PlanarPoseSolution sol;
      ASSERT_EQ(solve_planar_pose(model.data(), image.data(), nullptr, n, sol), PoseStatus::kOk);
      for (const Pose& c : sol.candidates) ASSERT_TRUE(finite_pose(c));
      const Pose& est = sol.candidates[truth_branch(sol, truth)];
      r2 += std::pow(rotation_angle_between_deg(est.R, truth.R), 2);
      s2 += std::pow(est.s / truth.s - 1.0, 2);
      t2 += (Eigen::Vector2d(est.tx, est.ty) - Eigen::Vector2d(truth.tx, truth.ty)).squaredNorm();
    }
    rot_rms[k] = std::sqrt(r2 / trials);
    scale_rms[k] = std::sqrt(s2 / trials);
    trans_rms[k] = std::sqrt(t2 / trials);
    RecordProperty("sigma_" + std::to_string(sigmas[k]),
                   std::to_string(rot_rms[k]) + " deg, " + std::to_string(100 * scale_rms[k]) + " %, " +
                       std::to_string(trans_rms[k]) + " px");
  }
  // Bounds at 1 px noise (the recorded figures: docs/pose.md, Figures).
  EXPECT_LT(rot_rms[2], 0.75);
  EXPECT_LT(scale_rms[2], 0.0036);
  EXPECT_LT(trans_rms[2], 0.28);
  // Roughly linear: error / sigma stays within a factor 2 of its 1 px value.
  for (int k = 0; k < 5; ++k) {
    EXPECT_GT(rot_rms[k] / sigmas[k], 0.5 * rot_rms[2]) << sigmas[k];
    EXPECT_LT(rot_rms[k] / sigmas[k], 2.0 * rot_rms[2]) << sigmas[k];
    EXPECT_GT(scale_rms[k] / sigmas[k], 0.5 * scale_rms[2]) << sigmas[k];
    EXPECT_LT(scale_rms[k] / sigmas[k], 2.0 * scale_rms[2]) << sigmas[k];
    EXPECT_GT(trans_rms[k] / sigmas[k], 0.5 * trans_rms[2]) << sigmas[k];
    EXPECT_LT(trans_rms[k] / sigmas[k], 2.0 * trans_rms[2]) << sigmas[k];
  }
}

TEST(PlanarPose, DegenerateInputsReturnAStatusAndNoNaN) {
  const auto model = palm_points();
  const int n = static_cast<int>(model.size());
  Pose truth;
  truth.R = rotation_from_angles_deg(10, 20, 30);
  truth.s = 1.5;
  const auto image = project_all(truth, model);
  auto check = [&](const std::vector<Eigen::Vector2d>& x, const std::vector<Eigen::Vector2d>& m, const double* w,
                   int count, PoseStatus expected) {
    PlanarPoseSolution sol;
    EXPECT_EQ(solve_planar_pose(x.data(), m.data(), w, count, sol), expected);
    for (const Pose& c : sol.candidates) EXPECT_TRUE(finite_pose(c));
    EXPECT_TRUE(sol.fit.B.allFinite());
    PlanarPoseSolution sol2;
    EXPECT_EQ(solve_planar_pose(x.data(), m.data(), w, count, sol2, Factorization::kRank2Svd), expected);
    for (const Pose& c : sol2.candidates) EXPECT_TRUE(finite_pose(c));
  };
  // Too few points.
  check(model, image, nullptr, 0, PoseStatus::kTooFewPoints);
  check(model, image, nullptr, 2, PoseStatus::kTooFewPoints);
  std::vector<double> w(n, 0.0);
  check(model, image, w.data(), n, PoseStatus::kTooFewPoints);  // all weights zero
  w[3] = w[40] = 1.0;
  check(model, image, w.data(), n, PoseStatus::kTooFewPoints);  // two with weight > 0
  w[70] = 1.0;
  check(model, image, w.data(), n, PoseStatus::kOk);  // three suffice
  // Collinear model points (all on one palm edge), even with a spread image.
  std::vector<Eigen::Vector2d> line, spread;
  for (int i = 0; i < 10; ++i) {
    line.emplace_back(-38.0 + 7.0 * i, -50.0);
    spread.emplace_back(100.0 + 10.0 * i, 50.0 + (i % 3) * 20.0);
  }
  check(line, spread, nullptr, 10, PoseStatus::kCollinear);
  // All model points in one spot.
  check(std::vector<Eigen::Vector2d>(10, Eigen::Vector2d(1, 2)), spread, nullptr, 10, PoseStatus::kCollinear);
  // All image points in one spot: B = 0, no pose.
  check(model, std::vector<Eigen::Vector2d>(n, Eigen::Vector2d(5, 5)), nullptr, n, PoseStatus::kDegenerate);
  // NaN / Inf in a point or weight that takes part.
  auto bad_model = model;
  bad_model[5].x() = kNaN;
  check(bad_model, image, nullptr, n, PoseStatus::kNonFinite);
  auto bad_image = image;
  bad_image[9].y() = std::numeric_limits<double>::infinity();
  check(model, bad_image, nullptr, n, PoseStatus::kNonFinite);
  std::vector<double> wn(n, 1.0);
  wn[11] = kNaN;
  check(model, image, wn.data(), n, PoseStatus::kNonFinite);
  wn[11] = std::numeric_limits<double>::infinity();
  check(model, image, wn.data(), n, PoseStatus::kNonFinite);
}

TEST(PlanarPose, ClosestCandidateFollowsTheReferenceRotation) {
  kernels::CounterRng rng(41);
  const auto model = palm_points();
  for (int trial = 0; trial < 50; ++trial) {
    const Pose truth = random_pose(rng, 50.0, 15.0);
    const auto image = project_all(truth, model);
    PlanarPoseSolution sol;
    ASSERT_EQ(solve_planar_pose(model.data(), image.data(), nullptr, static_cast<int>(model.size()), sol),
              PoseStatus::kOk);
    // A reference a few degrees off the truth still selects the truth ...
    const Eigen::Matrix3d near =
        Eigen::AngleAxisd(4.0 * kRadPerDeg, normal3(rng).normalized())
            .toRotationMatrix() *
        truth.R;
    const int k = closest_candidate(sol.candidates, near);
    EXPECT_LT(rotation_angle_between_deg(sol.candidates[k].R, truth.R), 1e-4);
    // ... and the mirrored branch as reference selects the mirror.
    const int m = closest_candidate(sol.candidates, sol.candidates[1 - k].R);
    EXPECT_EQ(m, 1 - k);
  }
}
