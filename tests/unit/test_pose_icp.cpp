// Palm ICP (paper 3.2) on rendered frames: contour sampling, usable flags
// from a label raster (section 5), convergence from offset predictions, the
// matching variants, and the failure statuses.
#include <cmath>
#include <limits>
#include <string>
#include <vector>

#include <gtest/gtest.h>

#include "engine/pose/palm_icp.hpp"
#include "engine/pose/palm_pose_estimator.hpp"
#include "engine/synth/postures.hpp"
#include "kernels/random/counter_rng.hpp"
#include "tests/unit/test_pose_fixtures.hpp"

using namespace handcap;

namespace {

constexpr int kW = 640, kH = 480;

// Point-in-polygon (even-odd), for the normal orientation test.
bool inside(const std::vector<Eigen::Vector2d>& poly, const Eigen::Vector2d& p) {
  bool in = false;
  for (std::size_t i = 0, j = poly.size() - 1; i < poly.size(); j = i++) {
    const auto& a = poly[i];
    const auto& b = poly[j];
    if ((a.y() > p.y()) != (b.y() > p.y()) && p.x() < (b.x() - a.x()) * (p.y() - a.y()) / (b.y() - a.y()) + a.x())
      in = !in;
  }
  return in;
}

// RMS image distance between the palm contour projected with two poses: the
// error that matters to the finger tracker (tilt near a frontal palm is second
// order and shows up here only as far as it moves the outline).
double contour_rms_px(const PalmContour& c, const Pose& a, const Pose& b) {
  double s = 0.0;
  for (const auto& p : c.points) {
    const Eigen::Vector3d X(p.x(), p.y(), 0.0);
    s += (project(a, X) - project(b, X)).squaredNorm();
  }
  return std::sqrt(s / c.size());
}

Pose test_pose(kernels::CounterRng& rng, double max_tilt) {
  const double tilt = max_tilt * std::sqrt(rng.uniform()), dir = 2 * M_PI * rng.uniform();
  Pose p;
  p.R = rotation_from_angles_deg(360 * rng.uniform() - 180, tilt * std::cos(dir), tilt * std::sin(dir));
  p.s = 1.2 + 0.5 * rng.uniform();
  p.tx = 290 + 60 * rng.uniform();
  p.ty = 220 + 40 * rng.uniform();
  return p;
}

Pose offset(const Pose& truth, double dx, double dy, double dpsi_deg, double scale_factor) {
  Pose p = truth;
  p.tx += dx;
  p.ty += dy;
  p.R = Eigen::AngleAxisd(dpsi_deg * kRadPerDeg, Eigen::Vector3d::UnitZ()).toRotationMatrix() * truth.R;
  p.s *= scale_factor;
  return p;
}

struct Errors {
  double rms = 0, trans = 0, psi = 0, scale = 0;
};

Errors errors(const PalmContour& c, const Pose& est, const Pose& truth) {
  Errors e;
  e.rms = contour_rms_px(c, est, truth);
  e.trans = std::hypot(est.tx - truth.tx, est.ty - truth.ty);
  e.psi = std::abs(wrap_deg(in_plane_rotation_deg(est.R) - in_plane_rotation_deg(truth.R)));
  e.scale = std::abs(est.s / truth.s - 1.0);
  return e;
}

}  // namespace

TEST(PalmContour, SamplesEveryEdgeWithOutwardNormals) {
  const HandModel& m = default_hand_model();
  double perimeter = 0.0;
  for (std::size_t k = 0; k < m.palm_polygon.size(); ++k)
    perimeter += (m.palm_polygon[(k + 1) % m.palm_polygon.size()] - m.palm_polygon[k]).norm();
  for (double spacing : {2.0, 3.0, 6.0}) {
    const PalmContour c = sample_palm_contour(m.palm_polygon, spacing);
    EXPECT_NEAR(c.size(), perimeter / spacing, m.palm_polygon.size());
    for (int j = 0; j < c.size(); ++j) {
      EXPECT_NEAR(c.normals[j].norm(), 1.0, 1e-12);
      EXPECT_FALSE(inside(m.palm_polygon, c.points[j] + 0.5 * c.normals[j]));
      EXPECT_TRUE(inside(m.palm_polygon, c.points[j] - 0.5 * c.normals[j]));
    }
  }
  // A clockwise polygon gets outward normals too.
  std::vector<Eigen::Vector2d> cw(m.palm_polygon.rbegin(), m.palm_polygon.rend());
  const PalmContour c = sample_palm_contour(cw, 3.0);
  for (int j = 0; j < c.size(); ++j) EXPECT_FALSE(inside(cw, c.points[j] + 0.5 * c.normals[j]));
  EXPECT_THROW(sample_palm_contour({{0, 0}, {1, 1}}, 3.0), std::invalid_argument);
  EXPECT_THROW(sample_palm_contour(m.palm_polygon, 0.0), std::invalid_argument);
}

TEST(PalmContour, UsableFlagsMarkOutlineNextToOrUnderFingers) {
  const HandModel& m = default_hand_model();
  test::EdgeFixture fx(m, kW, kH);
  const PalmContour c = sample_palm_contour(m.palm_polygon, 3.0);
  Pose pose;
  pose.s = 1.5;
  pose.tx = 320;
  pose.ty = 260;
  std::vector<uint8_t> open(c.size()), fist(c.size()), wide(c.size());
  contour_usability_from_labels(c, fx.labels_at(synth::open_posture(), pose), RasterWindow{}, pose, 3.0, 3.0,
                                open.data());
  contour_usability_from_labels(c, fx.labels_at(synth::open_posture(), pose), RasterWindow{}, pose, 3.0, 12.0,
                                wide.data());
  JointAngles fist_joints{};
  for (const auto& p : synth::natural_postures())
    if (p.name == "fist") fist_joints = p.joints;
  contour_usability_from_labels(c, fx.labels_at(fist_joints, pose), RasterWindow{}, pose, 3.0, 3.0, fist.data());
  int n_open = 0, n_fist = 0, n_wide = 0;
  for (int j = 0; j < c.size(); ++j) {
    n_open += open[j];
    n_fist += fist[j];
    n_wide += wide[j];
    const Eigen::Vector2d& p = c.points[j];
    // The bottom (wrist) edge is free; the top edge under the index and ring
    // roots (x = 28 and -12, y ~ 45) is not. (The middle finger's root at
    // y = 48 leaves a 2 mm gap of background above the palm edge: visible.)
    if (p.y() < -49.0 && std::abs(p.x()) < 30.0) {
      EXPECT_EQ(open[j], 1) << p.transpose();
    }
    for (double root : {28.0, -12.0})
      if (p.y() > 40.0 && std::abs(p.x() - root) < 5.0) {
        EXPECT_EQ(open[j], 0) << p.transpose();
      }
    if (wide[j]) {
      EXPECT_EQ(open[j], 1);  // a larger clearance only removes points
    }
  }
  EXPECT_GT(n_open, c.size() / 2);
  EXPECT_LT(n_open, c.size());
  EXPECT_LT(n_wide, n_open);
  EXPECT_LT(n_fist, n_open);  // the curled thumb covers the palm's thumb side
  // Off the raster: unusable.
  Pose away = pose;
  away.tx = -500;
  std::vector<uint8_t> none(c.size(), 1);
  contour_usability_from_labels(c, fx.labels_at(synth::open_posture(), pose), RasterWindow{}, away, 3.0, 3.0,
                                none.data());
  for (uint8_t u : none) EXPECT_EQ(u, 0);
}

TEST(PalmIcp, ConvergesFromTranslationRotationAndScaleOffsets) {
  // The postures whose palm outline stays mostly visible, at random poses
  // (tilt up to 40 degrees), predictions 15 px off in 4 directions, +-10
  // degrees in-plane, +-8 % in scale; usable flags from a label raster at the
  // prediction. (With curled fingers and thumb hiding two sides of the palm
  // the outline alone is ambiguous, paper section 5: test_pose_estimator.cpp
  // adds the fingertips.)
  const HandModel& m = default_hand_model();
  test::EdgeFixture fx(m, kW, kH);
  PalmPoseEstimator est;
  est.configure(m, kW, kH);
  kernels::CounterRng rng(2024);
  const double offsets[8][4] = {{15, 0, 0, 1},  {-15, 0, 0, 1}, {0, 15, 0, 1},   {0, -15, 0, 1},
                                {0, 0, 10, 1},  {0, 0, -10, 1}, {0, 0, 0, 1.08}, {0, 0, 0, 0.92}};
  Errors worst, sum;
  int runs = 0;
  for (const auto& posture : synth::natural_postures()) {
    if (posture.name == "fist" || posture.name == "point" || posture.name == "thumbs_up" ||
        posture.name == "grasp" || posture.name == "call")
      continue;
    const Pose truth = test_pose(rng, 40.0);
    fx.render(posture.joints, truth);
    for (const auto& o : offsets) {
      const Pose pred = offset(truth, o[0], o[1], o[2], o[3]);
      PoseResult r;
      ASSERT_EQ(est.estimate(fx.edges(), pred, fx.labels_at(posture.joints, pred), RasterWindow{}, nullptr, 0, r),
                PoseStatus::kOk);
      const Errors e = errors(est.contour(), r.pose, truth);
      EXPECT_LT(e.rms, 1.5) << posture.name << " offset " << o[0] << "," << o[1] << "," << o[2] << "," << o[3];
      EXPECT_LT(e.trans, 1.5) << posture.name;
      EXPECT_LT(e.psi, 1.0) << posture.name;
      EXPECT_LT(e.scale, 0.012) << posture.name;
      EXPECT_GT(r.matched, 30);
      EXPECT_LT(r.mean_residual_px, 1.0);
      worst.rms = std::max(worst.rms, e.rms);
      worst.trans = std::max(worst.trans, e.trans);
      worst.psi = std::max(worst.psi, e.psi);
      worst.scale = std::max(worst.scale, e.scale);
      sum.rms += e.rms;
      sum.trans += e.trans;
      sum.psi += e.psi;
      sum.scale += e.scale;
      ++runs;
    }
  }
  EXPECT_LT(sum.rms / runs, 0.7);
  RecordProperty("mean", std::to_string(sum.rms / runs) + " px rms, " + std::to_string(sum.trans / runs) + " px, " +
                             std::to_string(sum.psi / runs) + " deg, " + std::to_string(100 * sum.scale / runs) + " %");
  RecordProperty("worst", std::to_string(worst.rms) + " px rms, " + std::to_string(worst.trans) + " px, " +
                              std::to_string(worst.psi) + " deg, " + std::to_string(100 * worst.scale) + " %");
}

TEST(PalmIcp, ConvergesOnNoisyCannyEdgesWithATiltedPrediction) {
  // Closer to real data: anti-aliased render with sensor noise, Canny edges;
  // the prediction combines 10 px, 7 degrees, 5 % and a 5 degree tilt error.
  const HandModel& m = default_hand_model();
  test::EdgeFixture fx(m, kW, kH);
  PalmPoseEstimator est;
  est.configure(m, kW, kH);
  kernels::CounterRng rng(77);
  double sum_rms = 0.0;
  int runs = 0;
  for (const auto& posture : synth::natural_postures()) {
    const Pose truth = test_pose(rng, 35.0);
    fx.render_canny(posture.joints, truth, 1000 + runs);
    const double a = 2 * M_PI * rng.uniform();
    Pose pred = offset(truth, 10 * std::cos(a), 10 * std::sin(a), rng.uniform() < 0.5 ? 7 : -7,
                       rng.uniform() < 0.5 ? 1.05 : 0.95);
    const double b = 2 * M_PI * rng.uniform();
    pred.R = Eigen::AngleAxisd(5 * kRadPerDeg, Eigen::Vector3d(std::cos(b), std::sin(b), 0)).toRotationMatrix() * pred.R;
    PoseResult r;
    ASSERT_EQ(est.estimate(fx.edges(), pred, fx.labels_at(posture.joints, pred), RasterWindow{}, nullptr, 0, r),
              PoseStatus::kOk);
    const Errors e = errors(est.contour(), r.pose, truth);
    EXPECT_LT(e.rms, 1.5) << posture.name;
    EXPECT_LT(e.psi, 1.0) << posture.name;
    EXPECT_LT(e.scale, 0.015) << posture.name;
    sum_rms += e.rms;
    ++runs;
  }
  EXPECT_LT(sum_rms / runs, 0.8);
  RecordProperty("mean_contour_rms_px", std::to_string(sum_rms / runs));
}

TEST(PalmIcp, UsableFlagsReduceFingerConfusion) {
  // Paper section 5: without the flags, finger edges next to the palm outline
  // pull the estimate ("wrong scaling and rotation estimates").
  //
  // The flags come from the label raster at the prediction, 10 px, 6 degrees
  // and 5 % off. In "grasp" every finger and the thumb curl around the palm,
  // so their edges run along most of the outline, inside the match gate of the
  // points left usable, and the ICP may lock onto them: "grasp" is allowed one
  // failure. That is the limit of flags drawn at an offset prediction, not of
  // this test's other postures, which all stay within 1.5 px. Measured
  // figures: docs/pose.md, Figures.
  const HandModel& m = default_hand_model();
  test::EdgeFixture fx(m, kW, kH);
  PalmPoseEstimator est;
  est.configure(m, kW, kH);
  kernels::CounterRng rng(31);
  int bad_with = 0, bad_without = 0;
  for (int rep = 0; rep < 2; ++rep)
    for (const auto& posture : synth::natural_postures()) {
      const Pose truth = test_pose(rng, 30.0);
      fx.render(posture.joints, truth);
      const Pose pred = offset(truth, 10, -6, 6, 1.05);
      PoseResult with, without;
      ASSERT_EQ(est.estimate(fx.edges(), pred, fx.labels_at(posture.joints, pred), RasterWindow{}, nullptr, 0, with),
                PoseStatus::kOk);
      ASSERT_EQ(est.estimate(fx.edges(), pred, nullptr, nullptr, 0, without), PoseStatus::kOk);
      const double e_with = contour_rms_px(est.contour(), with.pose, truth);
      bad_with += e_with > 1.5;
      bad_without += contour_rms_px(est.contour(), without.pose, truth) > 1.5;
      if (posture.name != "grasp") {
        EXPECT_LT(e_with, 1.5) << posture.name << " rep " << rep;
      }
    }
  // The failure counts are recorded below (docs/pose.md, Figures).
  EXPECT_GT(bad_without, 2);
  EXPECT_LE(bad_with, 1);
  EXPECT_LT(bad_with, bad_without);
  RecordProperty("failures_with_flags", std::to_string(bad_with) + "/24");
  RecordProperty("failures_without_flags", std::to_string(bad_without) + "/24");
}

TEST(PalmIcp, MatchingAndSolverVariantsConvergeFromSmallOffsets) {
  const HandModel& m = default_hand_model();
  test::EdgeFixture fx(m, kW, kH);
  struct Variant {
    const char* name;
    EdgeMatching matching;
    IcpSolver solver;
    Factorization factorization;
  };
  const Variant variants[] = {
      {"normal/point-to-line", EdgeMatching::kNormalSearch, IcpSolver::kPointToLine, Factorization::kKnownShape},
      {"nearest/point-to-line", EdgeMatching::kNearestEdge, IcpSolver::kPointToLine, Factorization::kKnownShape},
      {"normal/factorization", EdgeMatching::kNormalSearch, IcpSolver::kFactorization, Factorization::kKnownShape},
      {"normal/factorization-foot", EdgeMatching::kNormalSearch, IcpSolver::kFactorizationFoot,
       Factorization::kKnownShape},
      {"nearest/factorization", EdgeMatching::kNearestEdge, IcpSolver::kFactorization, Factorization::kKnownShape},
  };
  const char* postures[] = {"open", "spread", "four", "victory"};
  for (const Variant& v : variants) {
    PalmPoseParams params;
    params.icp.matching = v.matching;
    params.icp.solver = v.solver;
    params.icp.factorization = v.factorization;
    PalmPoseEstimator est;
    est.configure(m, kW, kH, params);
    kernels::CounterRng rng(5);
    double sum = 0.0;
    for (const char* name : postures) {
      JointAngles j{};
      for (const auto& p : synth::natural_postures())
        if (p.name == name) j = p.joints;
      const Pose truth = test_pose(rng, 25.0);
      fx.render(j, truth);
      const Pose pred = offset(truth, 4, -3, 3, 1.03);
      PoseResult r;
      ASSERT_EQ(est.estimate(fx.edges(), pred, fx.labels_at(j, pred), RasterWindow{}, nullptr, 0, r), PoseStatus::kOk);
      // The factorization solvers pin points to stale pairs and converge
      // slowly along straight edges: a looser bound (docs/pose.md). With
      // nearest-edge pairs (the classic closest point) the bound is looser
      // still: on "four" the curled thumb's edges along the palm's thumb side
      // are the nearest edges, and with the top edge hidden under the finger
      // roots nothing holds the palm's length, which no damping anchors for
      // the factorization. Measured errors: docs/pose.md, Figures.
      const double start = contour_rms_px(est.contour(), pred, truth);
      const double e = contour_rms_px(est.contour(), r.pose, truth);
      const bool nearest_pairs = v.matching == EdgeMatching::kNearestEdge && v.solver == IcpSolver::kFactorization;
      const double bound = v.solver == IcpSolver::kPointToLine ? 1.0 : nearest_pairs ? 6.0 : 3.0;
      EXPECT_LT(e, bound) << v.name << " " << name;
      EXPECT_LT(e, start) << v.name << " " << name;
      EXPECT_LT(r.mean_residual_px, 1.0) << v.name << " " << name;  // on the edges it matched
      sum += e;
    }
    // Mean bounds per solver; the measured means: docs/pose.md, Figures.
    EXPECT_LT(sum / 4, v.solver == IcpSolver::kPointToLine ? 0.5 : 3.0) << v.name;
  }
}

TEST(PalmIcp, ObservabilityDropsWhenOnlyTwoSidesOfThePalmAreUsable) {
  const HandModel& m = default_hand_model();
  test::EdgeFixture fx(m, kW, kH);
  PalmIcp icp;
  icp.configure(m, kW, kH, PalmIcpParams{});
  Pose truth;
  truth.R = rotation_from_angles_deg(15, 10, -5);
  truth.s = 1.5;
  truth.tx = 320;
  truth.ty = 250;
  fx.render(JointAngles{}, truth);
  const PalmContour& c = icp.contour();
  std::vector<uint8_t> all(c.size(), 1), two_sides(c.size(), 0);
  // Keep only the bottom edge and the long left side (polygon edges 0 and 6).
  for (int j = 0; j < c.size(); ++j) two_sides[j] = (c.edge[j] == 0 || c.edge[j] == 6) ? 1 : 0;
  IcpReport full, partial;
  ASSERT_EQ(icp.run(fx.edges(), truth, all.data(), full), PoseStatus::kOk);
  ASSERT_EQ(icp.run(fx.edges(), truth, two_sides.data(), partial), PoseStatus::kOk);
  EXPECT_GT(full.observability, 0.03);
  EXPECT_LT(partial.observability, 0.1 * full.observability);
  RecordProperty("observability", std::to_string(full.observability) + " full, " +
                                      std::to_string(partial.observability) + " two sides");
}

TEST(PalmIcp, StartingAtTheTruthStaysThere) {
  const HandModel& m = default_hand_model();
  test::EdgeFixture fx(m, kW, kH);
  PalmIcp icp;
  icp.configure(m, kW, kH, PalmIcpParams{});
  kernels::CounterRng rng(8);
  for (int k = 0; k < 4; ++k) {
    const Pose truth = test_pose(rng, 30.0);
    fx.render(synth::open_posture(), truth);
    std::vector<uint8_t> usable(icp.contour().size());
    contour_usability_from_labels(icp.contour(), fx.labels_at(synth::open_posture(), truth), RasterWindow{}, truth,
                                  3.0, 3.0, usable.data());
    IcpReport rep;
    ASSERT_EQ(icp.run(fx.edges(), truth, usable.data(), rep), PoseStatus::kOk);
    EXPECT_TRUE(rep.converged);
    const Pose& est = rep.solution.candidates[rep.branch];
    EXPECT_LT(contour_rms_px(icp.contour(), est, truth), 0.6);
    EXPECT_LT(rotation_angle_between_deg(est.R, truth.R), 5.0);
    // The final correspondences are exposed for the refinement.
    int matched = 0;
    for (int j = 0; j < icp.contour().size(); ++j) matched += icp.weights()[j] > 0.0;
    EXPECT_EQ(matched, rep.matched);
  }
}

TEST(PalmIcp, FailuresReturnAStatusAndKeepThePrediction) {
  const HandModel& m = default_hand_model();
  PalmPoseEstimator est;
  Pose pred;
  pred.s = 1.5;
  pred.tx = 320;
  pred.ty = 240;
  kernels::EdgeMaps blank;
  blank.allocate(kW, kH);
  PoseResult r;
  EXPECT_EQ(est.estimate(blank, pred, nullptr, nullptr, 0, r), PoseStatus::kNotConfigured);
  est.configure(m, kW, kH);
  // No edges at all: nothing to match.
  EXPECT_EQ(est.estimate(blank, pred, nullptr, nullptr, 0, r), PoseStatus::kTooFewMatches);
  EXPECT_EQ(r.pose.tx, pred.tx);
  EXPECT_EQ(r.pose.s, pred.s);
  // Every point flagged unusable.
  test::EdgeFixture fx(m, kW, kH);
  fx.render(synth::open_posture(), pred);
  std::vector<uint8_t> none(est.contour().size(), 0);
  EXPECT_EQ(est.estimate(fx.edges(), pred, none.data(), nullptr, 0, r), PoseStatus::kTooFewMatches);
  // Edge maps of another size.
  kernels::EdgeMaps other;
  other.allocate(320, 240);
  EXPECT_EQ(est.estimate(other, pred, nullptr, nullptr, 0, r), PoseStatus::kBadInput);
  // A NaN prediction.
  Pose bad = pred;
  bad.tx = std::numeric_limits<double>::quiet_NaN();
  EXPECT_EQ(est.estimate(fx.edges(), bad, nullptr, nullptr, 0, r), PoseStatus::kNonFinite);
  EXPECT_TRUE(r.pose.R.allFinite() && std::isfinite(r.pose.tx) && std::isfinite(r.pose.s));
  // Bad parameters are rejected at configure time.
  PalmPoseParams params;
  params.icp.min_gate_px = 50;
  EXPECT_THROW(est.configure(m, kW, kH, params), std::invalid_argument);
  EXPECT_THROW(est.configure(m, 0, kH), std::invalid_argument);
}
