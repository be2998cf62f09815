// PCA, the anatomical constraints, the basis states and learning the space:
// on synthetic data with a known low-rank structure, on synthetic hand-like
// samples, and on the shipped space (engine/data/space.json).
#include <gtest/gtest.h>

#include <cmath>
#include <random>
#include <set>

#include <Eigen/QR>

#include "engine/space/configuration_space.hpp"
#include "engine/space/space_learning.hpp"
#include "tests/unit/test_space_common.hpp"

using namespace handcap;
using namespace handcap::space;

namespace {

// Samples mean + B z + noise with B a random 20 x rank orthonormal basis.
struct LowRank {
  JointVector mean;
  Eigen::Matrix<double, kJoints, Eigen::Dynamic> basis;
  std::vector<JointAngles> samples;
};

// `seed` fixes the subspace and the mean, `sample_seed` the samples drawn from it.
LowRank low_rank_samples(int rank, size_t n, double noise, uint64_t seed, uint64_t sample_seed = 0) {
  std::mt19937_64 rng(seed);
  std::normal_distribution<double> g(0.0, 1.0);
  LowRank lr;
  Eigen::Matrix<double, kJoints, Eigen::Dynamic> m(kJoints, rank);
  for (int r = 0; r < kJoints; ++r)
    for (int c = 0; c < rank; ++c) m(r, c) = g(rng);
  lr.basis = Eigen::HouseholderQR<Eigen::Matrix<double, kJoints, Eigen::Dynamic>>(m).householderQ() *
             Eigen::Matrix<double, kJoints, Eigen::Dynamic>::Identity(kJoints, rank);
  for (int r = 0; r < kJoints; ++r) lr.mean[r] = 10.0 * g(rng);
  if (sample_seed != 0) rng.seed(sample_seed);
  for (size_t k = 0; k < n; ++k) {
    Eigen::VectorXd z(rank);
    for (int c = 0; c < rank; ++c) z[c] = (30.0 - 6.0 * c) * g(rng);  // distinct variances: 900, 576, 324, ...
    JointVector x = lr.mean + lr.basis * z;
    for (int r = 0; r < kJoints; ++r) x[r] += noise * g(rng);
    JointAngles j;
    Eigen::Map<JointVector>(j.data()) = x;
    lr.samples.push_back(j);
  }
  return lr;
}

SpaceDefinition definition_from(const PrincipalComponents& pc, int dim) {
  SpaceDefinition d;
  d.mean = pc.mean;
  d.axes = pc.axes.leftCols(dim);
  d.variances = pc.variances.head(dim);
  d.variance_kept = pc.kept[static_cast<size_t>(dim - 1)];
  // Two placeholder basis states (a space needs them): the mean and one step along axis 0.
  for (int k = 0; k < 2; ++k) {
    BasisState b;
    b.curled_mask = static_cast<uint8_t>(k);
    b.name = basis_name(b.curled_mask);
    JointVector theta = pc.mean + static_cast<double>(k) * pc.axes.col(0);
    Eigen::Map<JointVector>(b.joints.data()) = theta;
    b.x = d.axes.transpose() * (theta - d.mean);
    d.basis.push_back(b);
  }
  return d;
}

double mean_abs_reconstruction_error(const ConfigurationSpace& space, const std::vector<JointAngles>& samples) {
  double e = 0.0;
  for (const auto& j : samples) {
    const JointAngles back = space.to_joints(space.from_joints(j));
    for (size_t r = 0; r < static_cast<size_t>(kJoints); ++r) e += std::abs(back[r] - j[r]);
  }
  return e / static_cast<double>(samples.size() * kJoints);
}

}  // namespace

TEST(SpacePca, RecoversKnownLowRankStructure) {
  const LowRank lr = low_rank_samples(4, 4000, 0.5, 7);
  const PrincipalComponents pc = principal_components(lr.samples);
  // Orthonormal axes, decreasing variances.
  EXPECT_LT((pc.axes.transpose() * pc.axes - Eigen::Matrix<double, kJoints, kJoints>::Identity()).cwiseAbs().maxCoeff(), 1e-10);
  for (int k = 1; k < kJoints; ++k) EXPECT_GE(pc.variances[k - 1], pc.variances[k]);
  // 4 axes keep all but the noise (20 * 0.25 deg^2 of ~2000 deg^2 total).
  EXPECT_GT(pc.kept[3], 0.995);
  EXPECT_LT(pc.kept[2], 0.95);
  EXPECT_NEAR(pc.mean[5], lr.mean[5], 2.0);
  // The 4 learned axes span the true subspace: the true basis projects onto them almost entirely.
  const Eigen::Matrix<double, kJoints, 4> a = pc.axes.leftCols(4);
  EXPECT_LT((lr.basis - a * (a.transpose() * lr.basis)).norm(), 0.05);
  // The sign convention: the largest entry of every axis is positive.
  for (int k = 0; k < kJoints; ++k) {
    Eigen::Index arg = 0;
    pc.axes.col(k).cwiseAbs().maxCoeff(&arg);
    EXPECT_GT(pc.axes(arg, k), 0.0);
  }
}

TEST(SpacePca, ReconstructionErrorBoundedByTheDroppedVariance) {
  const LowRank lr = low_rank_samples(3, 3000, 0.5, 11);
  const std::vector<JointAngles> held = low_rank_samples(3, 500, 0.5, 11, 99).samples;  // same subspace, new samples
  const PrincipalComponents pc = principal_components(lr.samples);
  const ConfigurationSpace three(definition_from(pc, 3)), two(definition_from(pc, 2));
  // With the full rank the error is the noise's (|N(0, 0.5)| averages 0.4),
  // less the part of it inside the subspace.
  EXPECT_LT(mean_abs_reconstruction_error(three, held), 0.45);
  // Dropping the third axis (std 18 deg) costs several degrees per joint.
  EXPECT_GT(mean_abs_reconstruction_error(two, held), 2.0);
  // Points of the subspace reconstruct exactly.
  ConfigVector x(3);
  x << 12.0, -7.0, 3.5;
  const ConfigVector back = three.from_joints(three.to_joints(x));
  EXPECT_LT((back - x).cwiseAbs().maxCoeff(), 1e-9);
}

TEST(SpacePca, RejectsTooFewSamples) {
  EXPECT_THROW(principal_components({JointAngles{}}), std::invalid_argument);
}

TEST(SpaceConstraints, FitsAndAppliesTheDipPipRatio) {
  const auto samples = test::synthetic_hand_samples(2000, 3);
  const DipPipFit fit = fit_dip_pip_ratio(samples);
  EXPECT_NEAR(fit.ratio, 0.6, 0.02);  // the synthetic data have DIP = 0.6 PIP (then clamped)
  for (const double r : fit.per_finger) EXPECT_NEAR(r, 0.6, 0.03);
  EXPECT_LT(fit.rms_residual_deg, 1.0);

  JointAngles j{};
  j[joint_index(kRing, kFlex2)] = 100.0;
  j[joint_index(kRing, kFlex3)] = 10.0;
  j[joint_index(kIndex, kFlex2)] = 50.0;
  j[joint_index(kMiddle, kAbd)] = 4.0;
  j[joint_index(kThumb, kFlex3)] = 33.0;
  const JointAngles c = apply_anatomical_constraints(j, 0.9, default_hand_model());
  EXPECT_EQ(c[joint_index(kRing, kFlex3)], 80.0) << "0.9 * 100 clamped to the DIP limit";
  EXPECT_DOUBLE_EQ(c[joint_index(kIndex, kFlex3)], 45.0);
  EXPECT_EQ(c[joint_index(kMiddle, kAbd)], 0.0);
  EXPECT_EQ(c[joint_index(kThumb, kFlex3)], 33.0) << "the thumb is not constrained";
}

TEST(SpaceBasis, FingerStatesAndCurlFractions) {
  const auto samples = test::synthetic_hand_samples(4000, 5, 1.0);
  const FingerStates st = finger_states(samples, 0.05);
  for (int f = 0; f < kFingers; ++f) {
    // Flexion of the extremes is near the synthetic open hand and fist.
    EXPECT_NEAR(st.extended[static_cast<size_t>(f)][kFlex2], std::max(0.0, test::kSynthExtended[static_cast<size_t>(f)][kFlex2]), 5.0);
    EXPECT_NEAR(st.curled[static_cast<size_t>(f)][kFlex2], test::kSynthCurled[static_cast<size_t>(f)][kFlex2], 8.0);
  }
  const JointAngles open = combination_joints(st, 0), fist = combination_joints(st, 31);
  for (const double t : curl_fractions(open, st)) EXPECT_NEAR(t, 0.0, 1e-12);
  for (const double t : curl_fractions(fist, st)) EXPECT_NEAR(t, 1.0, 1e-12);
  const JointAngles mixed = combination_joints(st, 0b00110);  // index and middle curled
  const auto t = curl_fractions(mixed, st);
  EXPECT_EQ(t, (std::array<double, kFingers>{0, 1, 1, 0, 0}));
  JointAngles half{};
  for (size_t r = 0; r < half.size(); ++r) half[r] = 0.5 * (open[r] + fist[r]);
  for (const double h : curl_fractions(half, st)) EXPECT_NEAR(h, 0.5, 1e-12);
}

TEST(SpaceBasis, LeavesOutRingExtendedBetweenCurledMiddleAndLittle) {
  std::vector<int> excluded;
  for (int m = 0; m < kBasisCombinations; ++m)
    if (combination_excluded(static_cast<uint8_t>(m))) excluded.push_back(m);
  // middle (bit 2) and little (bit 4) curled, ring (bit 3) extended; thumb and index free.
  EXPECT_EQ(excluded, (std::vector<int>{0b10100, 0b10101, 0b10110, 0b10111}));
  EXPECT_EQ(basis_name(0b10100), "--M-L");
  EXPECT_EQ(basis_name(0), "-----");
  EXPECT_EQ(basis_name(31), "TIMRL");
}

TEST(SpaceLearning, LearnsTwentyEightValidBasisStates) {
  const auto samples = test::synthetic_hand_samples(5000, 9);
  LearnOptions o;
  o.dim = 6;
  const LearnedSpace ls = learn_space(samples, o, default_hand_model(), R"({"note": "synthetic"})");
  const ConfigurationSpace& s = ls.space;
  EXPECT_EQ(s.dim(), 6);
  ASSERT_EQ(s.basis().size(), 28u);
  EXPECT_EQ(s.manifolds().size(), 28u * 27u / 2u);
  std::set<int> masks;
  for (const BasisState& b : s.basis()) {
    masks.insert(b.curled_mask);
    EXPECT_FALSE(combination_excluded(b.curled_mask)) << b.name;
    EXPECT_EQ(b.name, basis_name(b.curled_mask));
    EXPECT_TRUE(within_limits(default_hand_model(), b.joints)) << b.name;
    EXPECT_EQ(s.manifolds_from(static_cast<int>(&b - s.basis().data())).size(), 27u);
    EXPECT_NEAR(b.joints[joint_index(kRing, kFlex3)], ls.report.dip_pip_ratio * b.joints[joint_index(kRing, kFlex2)], 1e-9);
  }
  EXPECT_EQ(masks.size(), 28u);
  EXPECT_NEAR(ls.report.dip_pip_ratio, 0.6, 0.02);
  EXPECT_DOUBLE_EQ(s.variance_kept(), ls.report.data_kept_by_axes[5]);
  // Every sample is counted in exactly one combination.
  size_t total = 0;
  for (const size_t n : ls.report.nearest_combination) total += n;
  EXPECT_EQ(total, samples.size());
  EXPECT_GT(ls.report.nearest_combination[0], 100u);   // whole-hand grasps: open ...
  EXPECT_GT(ls.report.nearest_combination[31], 100u);  // ... and fist

  // Samples not learned from: small reconstruction error and close to the manifolds.
  const auto held = test::synthetic_hand_samples(1000, 10);
  const HoldoutReport r = evaluate_space(s, held, default_hand_model());
  EXPECT_EQ(r.samples, 1000u);
  EXPECT_LT(r.reconstruction_mae, 2.0);
  EXPECT_LT(r.manifold_distance_mean, r.basis_distance_mean) << "the segments fit better than their end points";
  EXPECT_LE(r.manifold_distance_median, r.manifold_distance_p90);
}

TEST(SpaceLearning, ChoosesTheDimensionByVariance) {
  const auto samples = test::synthetic_hand_samples(3000, 13);
  for (const double target : {0.8, 0.9, 0.97}) {
    LearnOptions o;  // dim 0: the fewest axes keeping the target
    o.variance_target = target;
    const LearnedSpace ls = learn_space(samples, o, default_hand_model(), "{}");
    const int d = ls.space.dim();
    EXPECT_GE(ls.space.variance_kept(), target);
    if (d > 1) {
      EXPECT_LT(ls.report.pca.kept[static_cast<size_t>(d - 2)], target) << "one axis fewer would do";
    }
  }
  LearnOptions too_big;
  too_big.dim = kMaxDim + 1;
  EXPECT_THROW(learn_space(samples, too_big, default_hand_model(), "{}"), std::invalid_argument);
}

double mean_basis_reconstruction_error(const ConfigurationSpace& s) {
  double e = 0.0;
  for (const BasisState& b : s.basis()) {
    const JointAngles back = s.to_joints(b.x);
    for (size_t r = 0; r < static_cast<size_t>(kJoints); ++r) e += std::abs(back[r] - b.joints[r]);
  }
  return e / static_cast<double>(s.basis().size() * kJoints);
}

// Like reach-to-grasp recordings: whole-hand closure with a large "hook"
// (MCP against PIP) and spread variation, the fingers hardly ever alone.
std::vector<JointAngles> grasp_only_samples(size_t n, uint64_t seed) {
  std::mt19937_64 rng(seed);
  std::uniform_real_distribution<double> u01(0.0, 1.0);
  std::normal_distribution<double> g(0.0, 1.0);
  std::vector<JointAngles> out;
  for (size_t k = 0; k < n; ++k) {
    const double closure = u01(rng), hook = 25.0 * g(rng), spread = 8.0 * g(rng);
    JointAngles j{};
    for (int f = 0; f < kFingers; ++f) {
      const double curl = std::clamp(closure + 0.03 * g(rng), 0.0, 1.0);
      for (int slot = 0; slot < kJointsPerFinger; ++slot) {
        const double e = test::kSynthExtended[static_cast<size_t>(f)][static_cast<size_t>(slot)];
        const double c = test::kSynthCurled[static_cast<size_t>(f)][static_cast<size_t>(slot)];
        j[joint_index(f, slot)] = e + curl * (c - e) + 2.0 * g(rng);
      }
      if (f != kThumb) {
        j[joint_index(f, kFlex1)] += hook;
        j[joint_index(f, kFlex2)] -= hook;
      }
    }
    j[joint_index(kIndex, kAbd)] += spread;
    j[joint_index(kRing, kAbd)] -= spread;
    j[joint_index(kLittle, kAbd)] -= 2.0 * spread;
    for (int f = kIndex; f <= kLittle; ++f) j[joint_index(f, kFlex3)] = 0.6 * j[joint_index(f, kFlex2)];
    j[joint_index(kMiddle, kAbd)] = 0.0;
    out.push_back(clamp_to_limits(default_hand_model(), j));
  }
  return out;
}

TEST(SpaceLearning, BasisPosturesInThePcaMakeTheSpaceHoldThem) {
  // The samples' own axes favour closure, hook and spread and miss some of
  // the one-finger directions the basis states need.
  const auto samples = grasp_only_samples(4000, 23);
  LearnOptions only_samples, with_basis;
  only_samples.dim = with_basis.dim = 6;
  only_samples.basis_weight = 0.0;
  with_basis.basis_weight = 0.2;
  const LearnedSpace a = learn_space(samples, only_samples, default_hand_model(), "{}");
  const LearnedSpace b = learn_space(samples, with_basis, default_hand_model(), "{}");
  // Without the basis postures the axes are the samples' PCA.
  EXPECT_EQ(a.report.pca.axes, a.report.data_pca.axes);
  EXPECT_NEAR(a.space.variance_kept(), a.report.data_pca.kept[5], 1e-12);
  // With them, the basis states reconstruct far better, at a small cost in
  // the samples' variance kept.
  const double err_a = mean_basis_reconstruction_error(a.space), err_b = mean_basis_reconstruction_error(b.space);
  EXPECT_LT(err_b, 0.5 * err_a) << err_a << " vs " << err_b;
  EXPECT_LT(b.space.variance_kept(), a.space.variance_kept() + 1e-12);
  EXPECT_GT(b.space.variance_kept(), a.space.variance_kept() - 0.1);
  // The space's variances are the (constrained) samples' variances along its axes.
  std::vector<JointAngles> constrained;
  for (const auto& j : samples) constrained.push_back(apply_anatomical_constraints(j, b.report.dip_pip_ratio, default_hand_model()));
  const JointCovariance cov = sample_covariance(constrained, sample_mean(constrained), true);
  for (int k = 0; k < b.space.dim(); ++k) {
    const JointVector axis = b.space.axes().col(k);
    EXPECT_NEAR(b.space.variances()[k], axis.dot(cov * axis), 1e-9 * cov.trace());
  }
  LearnOptions bad;
  bad.basis_weight = 1.0;
  EXPECT_THROW(learn_space(samples, bad, default_hand_model(), "{}"), std::invalid_argument);
}

TEST(ShippedSpace, BasisStatesAreValidAndReconstruct) {
  const ConfigurationSpace& s = default_space();
  ASSERT_EQ(s.basis().size(), 28u);
  const HandModel& model = default_hand_model();
  for (const BasisState& b : s.basis()) {
    EXPECT_FALSE(combination_excluded(b.curled_mask)) << b.name;
    EXPECT_TRUE(within_limits(model, b.joints, 1e-6)) << b.name;
    // The posture a basis state stands for survives the projection: every
    // joint within 15 deg, on average within 4 deg (docs/configuration-space.md;
    // the samples' own 8 axes miss by up to 50 deg).
    const JointAngles back = s.to_joints(b.x);
    double sum = 0.0, worst = 0.0;
    for (size_t r = 0; r < static_cast<size_t>(kJoints); ++r) {
      sum += std::abs(back[r] - b.joints[r]);
      worst = std::max(worst, std::abs(back[r] - b.joints[r]));
    }
    EXPECT_LT(worst, 15.0) << b.name;
    EXPECT_LT(sum / kJoints, 4.0) << b.name;
    // Curled fingers are more flexed than extended ones in the posture.
    for (int f = 0; f < kFingers; ++f) {
      const double flex = b.joints[joint_index(f, kFlex1)] + b.joints[joint_index(f, kFlex2)];
      if (b.curled_mask & (1u << f)) {
        EXPECT_GT(flex, 60.0) << b.name << " " << kFingerNames[static_cast<size_t>(f)];
      } else {
        EXPECT_LT(flex, 25.0) << b.name << " " << kFingerNames[static_cast<size_t>(f)];
      }
    }
  }
  EXPECT_DOUBLE_EQ(s.variance_kept(), s.variance_by_components()[static_cast<size_t>(s.dim() - 1)]);
  EXPECT_GT(s.dip_pip_ratio(), 0.0);
}
