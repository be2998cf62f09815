// The manifolds L_ij of eq. 1 and the projection onto them of section 4.1:
// points on a segment project exactly, s is 1 at b_i and 0 at b_j (the
// corrected formula), projections clamp to the segment, nearest_manifold
// picks the nearest segment, manifolds_from lists the segments at a state.
#include <gtest/gtest.h>

#include <cmath>
#include <limits>
#include <random>
#include <stdexcept>

#include "engine/space/configuration_space.hpp"

using namespace handcap;
using namespace handcap::space;

namespace {

// dim 3, axes = the first three joints, mean 0: x is simply (j0, j1, j2).
SpaceDefinition tiny_definition(const std::vector<Eigen::Vector3d>& points) {
  SpaceDefinition d;
  d.axes = AxesMatrix::Zero(kJoints, 3);
  for (int k = 0; k < 3; ++k) d.axes(k, k) = 1.0;
  d.variances = ConfigVector::Ones(3);
  d.variance_kept = 0.9;
  d.dip_pip_ratio = 0.5;
  for (size_t k = 0; k < points.size(); ++k) {
    BasisState b;
    b.curled_mask = static_cast<uint8_t>(k);
    b.name = basis_name(b.curled_mask);
    for (int r = 0; r < 3; ++r) b.joints[static_cast<size_t>(r)] = points[k][r];
    b.x = points[k];
    d.basis.push_back(b);
  }
  return d;
}

const std::vector<Eigen::Vector3d> kCorners = {{0, 0, 0}, {10, 0, 0}, {0, 10, 0}, {0, 0, 10}};

ConfigVector v3(double a, double b, double c) {
  ConfigVector x(3);
  x << a, b, c;
  return x;
}

}  // namespace

TEST(SpaceManifold, AllPairsAndManifoldsFrom) {
  const ConfigurationSpace s(tiny_definition(kCorners));
  EXPECT_EQ(s.manifolds(), (std::vector<std::pair<int, int>>{{0, 1}, {0, 2}, {0, 3}, {1, 2}, {1, 3}, {2, 3}}));
  EXPECT_EQ(s.manifolds_from(0), (std::vector<int>{0, 1, 2}));
  EXPECT_EQ(s.manifolds_from(3), (std::vector<int>{2, 4, 5}));
  EXPECT_TRUE(s.manifolds_from(4).empty());
  EXPECT_TRUE(s.manifolds_from(-1).empty());
}

TEST(SpaceManifold, OnManifoldFollowsEquationFive) {
  const ConfigurationSpace s(tiny_definition(kCorners));
  for (size_t m = 0; m < s.manifolds().size(); ++m) {
    const auto [i, j] = s.manifolds()[m];
    const ConfigVector& bi = s.basis()[static_cast<size_t>(i)].x;
    const ConfigVector& bj = s.basis()[static_cast<size_t>(j)].x;
    EXPECT_LT((s.on_manifold(static_cast<int>(m), 1.0) - bi).norm(), 1e-12);
    EXPECT_LT((s.on_manifold(static_cast<int>(m), 0.0) - bj).norm(), 1e-12);
    EXPECT_LT((s.on_manifold(static_cast<int>(m), 0.25) - (0.25 * bi + 0.75 * bj)).norm(), 1e-12);
  }
}

TEST(SpaceManifold, ProjectionIsExactOnTheSegmentAndSIsRightAtBothEnds) {
  const ConfigurationSpace s(tiny_definition(kCorners));
  for (int m = 0; m < static_cast<int>(s.manifolds().size()); ++m) {
    for (const double t : {0.0, 0.2, 0.5, 0.9, 1.0}) {
      const ManifoldPoint p = s.project_onto(m, s.on_manifold(m, t));
      EXPECT_NEAR(p.s, t, 1e-12) << "manifold " << m;
      EXPECT_NEAR(p.distance, 0.0, 1e-12);
      EXPECT_EQ(p.manifold, m);
    }
    // At b_i the parameter is 1, at b_j it is 0 (with the paper's unsquared
    // norm it would be 1 - ||b_j - b_i|| = -9 at b_j).
    const auto [i, j] = s.manifolds()[static_cast<size_t>(m)];
    EXPECT_DOUBLE_EQ(s.project_onto(m, s.basis()[static_cast<size_t>(i)].x).s, 1.0);
    EXPECT_DOUBLE_EQ(s.project_onto(m, s.basis()[static_cast<size_t>(j)].x).s, 0.0);
  }
}

TEST(SpaceManifold, ProjectionClampsToTheSegment) {
  const ConfigurationSpace s(tiny_definition(kCorners));
  // Segment 0 is b0 = origin (s = 1) to b1 = (10, 0, 0) (s = 0).
  const ManifoldPoint beyond = s.project_onto(0, v3(15, 0, 2));
  EXPECT_DOUBLE_EQ(beyond.s, 0.0);
  EXPECT_LT((beyond.point - v3(10, 0, 0)).norm(), 1e-12);
  EXPECT_NEAR(beyond.distance, std::sqrt(25.0 + 4.0), 1e-12);
  const ManifoldPoint before = s.project_onto(0, v3(-3, 4, 0));
  EXPECT_DOUBLE_EQ(before.s, 1.0);
  EXPECT_NEAR(before.distance, 5.0, 1e-12);
  const ManifoldPoint inside = s.project_onto(0, v3(3, 4, 0));
  EXPECT_NEAR(inside.s, 0.7, 1e-12);
  EXPECT_NEAR(inside.distance, 4.0, 1e-12);
}

TEST(SpaceManifold, NearestManifoldPicksTheRightSegment) {
  const ConfigurationSpace s(tiny_definition(kCorners));
  ManifoldPoint p = s.nearest_manifold(v3(5, 0, 1));  // above the middle of b0-b1
  EXPECT_EQ(p.manifold, 0);
  EXPECT_EQ(p.i, 0);
  EXPECT_EQ(p.j, 1);
  EXPECT_NEAR(p.s, 0.5, 1e-12);
  EXPECT_NEAR(p.distance, 1.0, 1e-12);
  p = s.nearest_manifold(v3(5, 5, 0.5));  // beside the middle of b1-b2
  EXPECT_EQ(p.i, 1);
  EXPECT_EQ(p.j, 2);
  EXPECT_NEAR(p.s, 0.5, 1e-12);
  EXPECT_NEAR(p.distance, 0.5, 1e-12);
  // (0, 1, 8) is 1 away from b0-b3 but 1/sqrt(2) from b2-b3, nearer its b3 end.
  p = s.nearest_manifold(v3(0, 1, 8));
  EXPECT_EQ(p.manifold, 5);
  EXPECT_EQ(p.i, 2);
  EXPECT_EQ(p.j, 3);
  EXPECT_NEAR(p.s, 0.15, 1e-12);
  EXPECT_NEAR(p.distance, std::sqrt(0.5), 1e-12);
  EXPECT_LT((p.point - v3(0, 1.5, 8.5)).norm(), 1e-12);
}

TEST(SpaceManifold, NearestManifoldMatchesBruteForceOnTheShippedSpace) {
  const ConfigurationSpace& s = default_space();
  std::mt19937_64 rng(17);
  std::normal_distribution<double> g(0.0, 1.0);
  for (int trial = 0; trial < 200; ++trial) {
    ConfigVector x(s.dim());
    for (int k = 0; k < s.dim(); ++k) x[k] = g(rng) * std::sqrt(s.variances()[k]);
    const ManifoldPoint p = s.nearest_manifold(x);
    double best = std::numeric_limits<double>::infinity();
    int best_m = -1;
    for (int m = 0; m < static_cast<int>(s.manifolds().size()); ++m) {
      const double d = s.project_onto(m, x).distance;
      if (d < best) best = d, best_m = m;
    }
    EXPECT_EQ(p.manifold, best_m);
    EXPECT_NEAR(p.distance, best, 1e-9);
    EXPECT_GE(p.s, 0.0);
    EXPECT_LE(p.s, 1.0);
    EXPECT_LT((p.point - s.on_manifold(p.manifold, p.s)).norm(), 1e-9);
    EXPECT_NEAR((x - p.point).norm(), p.distance, 1e-9);
  }
  // Points on a segment are at distance 0 from the nearest one.
  for (int m = 0; m < static_cast<int>(s.manifolds().size()); m += 7) {
    const ManifoldPoint p = s.nearest_manifold(s.on_manifold(m, 0.3));
    EXPECT_NEAR(p.distance, 0.0, 1e-9);
    EXPECT_NEAR(s.project_onto(m, s.on_manifold(m, 0.3)).s, 0.3, 1e-9);
  }
}

TEST(SpaceManifold, ExplicitManifoldListAndInvalidDefinitions) {
  SpaceDefinition d = tiny_definition(kCorners);
  d.manifolds = {{0, 1}, {3, 2}};
  const ConfigurationSpace s(d);
  EXPECT_EQ(s.manifolds().size(), 2u);
  EXPECT_EQ(s.manifolds_from(2), (std::vector<int>{1}));
  EXPECT_EQ(s.nearest_manifold(v3(0, 4, 6)).manifold, 1);
  EXPECT_NEAR(s.project_onto(1, s.basis()[3].x).s, 1.0, 1e-12) << "b_i of the pair (3, 2) is b3";

  auto expect_invalid = [](SpaceDefinition bad, const std::string& field) {
    try {
      ConfigurationSpace space(std::move(bad));
      ADD_FAILURE() << "accepted: " << field;
    } catch (const std::invalid_argument& e) {
      EXPECT_NE(std::string(e.what()).find(field), std::string::npos) << e.what();
    }
  };
  SpaceDefinition same = d;
  same.manifolds = {{1, 1}};
  expect_invalid(same, "manifolds[0]");
  SpaceDefinition repeat = d;
  repeat.manifolds = {{0, 1}, {1, 0}};
  expect_invalid(repeat, "manifolds[1]");
  SpaceDefinition out_of_range = d;
  out_of_range.manifolds = {{0, 4}};
  expect_invalid(out_of_range, "manifolds[0]");
  SpaceDefinition moved = tiny_definition(kCorners);
  moved.basis[2].x[0] = 1.0;  // no longer the projection of its joints
  expect_invalid(moved, "basis[2].x");
  SpaceDefinition oblique = tiny_definition(kCorners);
  oblique.axes(0, 1) = 0.1;
  expect_invalid(oblique, "axes[1]");
}
