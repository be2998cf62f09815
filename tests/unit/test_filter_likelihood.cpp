// Observation model of the articulation filter (engine/filter/hand_likelihood,
// paper section 4.2, eq. 8) on frames rendered by the synthetic renderer and
// run through the product's edge stage: the likelihood peaks at the true pose
// and falls off with joint error, occluded sample points contribute nothing,
// the terms add up as documented, and per-frame state does not leak.
#include <algorithm>
#include <array>
#include <cmath>
#include <set>
#include <string>
#include <utility>
#include <vector>

#include <gtest/gtest.h>

#include "engine/filter/hand_likelihood.hpp"
#include "engine/model/hand_raster.hpp"
#include "engine/model/kinematics.hpp"
#include "tests/unit/test_filter_fixtures.hpp"

using namespace handcap;

namespace {

constexpr int kW = 640, kH = 480;

// One sample point as HandLikelihood places it (hand_likelihood.cpp,
// add_segment_points), recomputed from the public geometry and the slot's
// occlusion raster.
struct SamplePoint {
  int finger = 0;
  int32_t x = 0, y = 0, nx = 0, ny = 0;  // 24.8 fixed point
  bool inside = false;   // long enough a segment, inside the image
  bool visible = false;  // and not hidden by a nearer patch
  bool hidden() const { return inside && !visible; }
};

std::vector<SamplePoint> sample_points(const HandModel& model, const HandLikelihood& like, const Pose& pose,
                                       const JointAngles& joints, int slot) {
  const LikelihoodParams& lp = like.params();
  const kernels::LabelRaster& raster = like.raster(slot);
  const HandGeometry g = forward_kinematics(model, joints);
  std::vector<SamplePoint> out;
  auto segment = [&](int finger, const Eigen::Vector2d& a, const Eigen::Vector2d& b, const Eigen::Vector2d& inward,
                     uint8_t label, int count) {
    const Eigen::Vector2d ab = b - a;
    const double len = ab.norm();
    const Eigen::Vector2d dir = len > 1e-9 ? Eigen::Vector2d(ab / len) : Eigen::Vector2d(1, 0);
    const Eigen::Vector2d normal(-dir.y(), dir.x());
    const Eigen::Vector2d step =
        inward.norm() > 1e-9 ? Eigen::Vector2d(inward.normalized() * (0.9 * lp.raster_scale)) : Eigen::Vector2d::Zero();
    for (int i = 0; i < count; ++i) {
      const Eigen::Vector2d q = a + ((i + 0.5) / count) * ab;
      SamplePoint p;
      p.finger = finger;
      p.inside = len >= 2.0 && q.x() >= 0 && q.y() >= 0 && q.x() <= kW - 1 && q.y() <= kH - 1;
      const Eigen::Vector2d probe = q + step;
      if (p.inside)
        p.visible = raster.at_clamped(static_cast<int>(std::floor((probe.x() + 0.5) / lp.raster_scale)),
                                      static_cast<int>(std::floor((probe.y() + 0.5) / lp.raster_scale))) == label;
      p.x = static_cast<int32_t>(std::lround(q.x() * kernels::kFixedOne));
      p.y = static_cast<int32_t>(std::lround(q.y() * kernels::kFixedOne));
      p.nx = static_cast<int32_t>(std::lround(normal.x() * kernels::kFixedOne));
      p.ny = static_cast<int32_t>(std::lround(normal.y() * kernels::kFixedOne));
      out.push_back(p);
    }
  };
  for (int f = 0; f < kFingers; ++f)
    for (int k = 0; k < kPatchesPerFinger; ++k) {
      const int p = patch_index(f, k);
      std::array<Eigen::Vector2d, 4> q;
      for (int c = 0; c < 4; ++c) q[c] = project(pose, g.patches[p].corners[c]);
      const uint8_t label = patch_label(p);
      segment(f, q[0], q[1], q[3] - q[0], label, lp.points_per_lateral);
      segment(f, q[3], q[2], q[0] - q[3], label, lp.points_per_lateral);
      segment(f, q[1], q[2], q[0] - q[1], label, k == kPatchesPerFinger - 1 ? lp.points_per_tip : lp.points_per_joint);
    }
  return out;
}

// Pixels (x, y) searched by a point: the kernel's 24.8 fixed-point taps.
std::vector<std::pair<int, int>> search_pixels(const SamplePoint& p, int half_length) {
  std::vector<std::pair<int, int>> out;
  const int32_t half = kernels::kFixedOne / 2;
  for (int d = -half_length; d <= half_length; ++d)
    out.emplace_back((p.x + d * p.nx + half) >> kernels::kFixedShift, (p.y + d * p.ny + half) >> kernels::kFixedShift);
  return out;
}

struct Scene {
  HandModel model = default_hand_model();
  test::RenderedFrames frames{model, kW, kH};
  HandLikelihood like;
  Scene() { like.configure(model, kW, kH, LikelihoodParams{}, 2); }
  void show(const Pose& pose, const JointAngles& joints, uint64_t key = 1) {
    ASSERT_EQ(frames.render(test::record(pose, joints), key), kernels::EdgeStatus::kOk);
    like.prepare_frame(frames.maps());
  }
  double total(const Pose& pose, const JointAngles& joints, int slot = 0) {
    return like.evaluate(pose, joints, slot).total;
  }
};

// The palm facing the camera, slightly tilted, at the size the synthetic
// sequences use (0.6 of the frame height for the hand's extent).
Pose scene_pose(double psi = 8.0) { return test::frontal_pose(330, 300, 1.45, psi, 8.0, -6.0); }

}  // namespace

TEST(HandLikelihood, PeaksAtTheTruePose) {
  Scene sc;
  int compared = 0;
  for (const char* name : {"open", "grasp", "point", "hook", "victory"}) {
    const JointAngles& truth = test::named_posture(name);
    const Pose pose = scene_pose();
    sc.show(pose, truth, 11);
    const double best = sc.total(pose, truth);
    double margin = 1e300;
    std::string worst;  // the perturbation with the smallest drop, for the failure message
    auto drop_to = [&](const Pose& p, const JointAngles& j, const std::string& what) {
      const double drop = best - sc.total(p, j);
      if (drop < margin) {
        margin = drop;
        worst = what;
      }
      ++compared;
    };
    // Global pose perturbations.
    for (const double d : {-6.0, -3.0, 3.0, 6.0}) {
      const std::string by = " by " + std::to_string(d);
      Pose p = pose;
      p.tx += d;
      drop_to(p, truth, "tx" + by);
      p = pose;
      p.ty += d;
      drop_to(p, truth, "ty" + by);
      p = pose;
      p.R = rotation_from_angles_deg(8.0 + d, 8.0, -6.0);
      drop_to(p, truth, "psi" + by);
      p = pose;
      p.s *= 1.0 + 0.01 * d;
      drop_to(p, truth, "scale % " + by);
    }
    // Joint perturbations: each finger's MCP and PIP flexion, and abduction.
    // Not the abduction of a finger curled at the MCP (flexion 60 degrees or
    // more): it then turns the finger about nearly its own axis, which the
    // image hardly shows; with length-weighted sample points its points weigh
    // little, and the refinement holds such an abduction by its prior
    // (JointRefineParams::abduction_sigma_*), not by the likelihood.
    for (int f = 0; f < kFingers; ++f)
      for (const int slot : {kFlex1, kAbd, kFlex2})
        for (const double d : {-15.0, -8.0, 8.0, 15.0}) {
          if (slot == kAbd && f != kThumb && truth[joint_index(f, kFlex1)] >= 60.0) continue;
          JointAngles j = truth;
          j[joint_index(f, slot)] += d;
          j = clamp_to_limits(sc.model, j);
          if (j == truth) continue;
          drop_to(pose, j, "joint " + std::to_string(joint_index(f, slot)) + " by " + std::to_string(d));
        }
    EXPECT_GT(margin, 0.0) << name << ": " << worst;
  }
  EXPECT_GT(compared, 250);
}

TEST(HandLikelihood, FallsOffWithFingerJointError) {
  // PIP of each finger swept around a half-curled truth ("grasp": PIPs about
  // 50 degrees, mid-range, so both signs of error are reachable): the mean
  // log-likelihood in bins of |error| decreases bin after bin, by at least
  // 3 nats (measured bin means: docs/tuning.md, "Figures the unit tests are
  // checked against").
  Scene sc;
  const JointAngles& truth = test::named_posture("grasp");
  const Pose pose = scene_pose();
  sc.show(pose, truth, 21);
  const double edges[] = {0.0, 4.5, 12.5, 24.5, 40.5};
  for (int f = kIndex; f <= kLittle; ++f) {
    std::array<double, 4> sum{};
    std::array<int, 4> n{};
    for (double d = -40; d <= 40; d += 2) {
      JointAngles j = truth;
      j[joint_index(f, kFlex2)] += d;
      const double l = sc.total(pose, j);
      for (int b = 0; b < 4; ++b)
        if (std::fabs(d) >= edges[b] && std::fabs(d) < edges[b + 1]) {
          sum[b] += l;
          ++n[b];
        }
    }
    for (int b = 0; b + 1 < 4; ++b)
      EXPECT_GT(sum[b] / n[b], sum[b + 1] / n[b + 1] + 3.0) << "finger " << f << " bin " << b;
  }
}

TEST(HandLikelihood, OccludedSamplePointContributesNothing) {
  // A fist seen from the palm side: the curled middle and distal patches cover
  // parts of the proximal ones and of each other. Edge pixels on the search
  // lines of hidden points (and on no visible point's line) are switched on
  // and off: the log-likelihood does not move. The same pixels searched by
  // those points as if they were visible change the edge sum a lot, and
  // pixels on the visible points' lines change the likelihood.
  Scene sc;
  const JointAngles& truth = test::named_posture("fist");
  const Pose pose = scene_pose(0.0);
  sc.show(pose, truth, 31);
  const LikelihoodTerms base = sc.like.evaluate(pose, truth, 0);
  const std::vector<SamplePoint> pts = sample_points(sc.model, sc.like, pose, truth, 0);
  int visible = 0, hidden = 0;
  for (const auto& p : pts) {
    visible += p.visible;
    hidden += p.hidden();
  }
  // The reconstruction of the point set agrees with the likelihood's own count.
  ASSERT_EQ(visible, base.visible_points);
  ASSERT_GE(hidden, 10);  // measured: docs/tuning.md

  const int L = sc.like.params().edge.half_length;
  std::set<std::pair<int, int>> on_visible;
  for (const auto& p : pts)
    if (p.visible)
      for (const auto& px : search_pixels(p, L)) on_visible.insert(px);
  const kernels::PixelBox roi = sc.frames.maps().roi;
  auto in_roi = [&](const std::pair<int, int>& px) {
    return px.first >= roi.x0 && px.first <= roi.x1 && px.second >= roi.y0 && px.second <= roi.y1;
  };
  std::set<std::pair<int, int>> only_hidden;
  for (const auto& p : pts)
    if (p.hidden())
      for (const auto& px : search_pixels(p, L))
        if (!on_visible.count(px) && in_roi(px)) only_hidden.insert(px);
  ASSERT_GE(only_hidden.size(), 50u);  // measured: docs/tuning.md

  // Sum of the hidden points' edge terms as if they were visible.
  kernels::PaddedEdgeMapBuffer buf;
  buf.allocate(kW, kH, L + 2);
  kernels::EdgeSearchPoints hp;
  hp.reserve(hidden);
  for (const auto& p : pts)
    if (p.hidden()) {
      const int k = hp.count++;
      hp.x[k] = p.x;
      hp.y[k] = p.y;
      hp.nx[k] = p.nx;
      hp.ny[k] = p.ny;
      hp.visible[k] = 1.f;
    }
  hp.finish();
  std::vector<float> taps(2 * kernels::kEdgeSearchMaxHalfLength + 1);
  kernels::edge_search_tap_weights(sc.like.params().edge, taps.data());
  auto hidden_sum = [&](const kernels::EdgeMaps& maps) {
    for (int y = 0; y < kH; ++y)
      for (int x = 0; x < kW; ++x) buf.row(y)[x] = maps.edge[maps.index(x, y)] ? 1.f : 0.f;
    return kernels::edge_log_likelihood_scalar(buf.view(), hp, taps.data(), L, sc.like.params().edge.clutter_gain,
                                               nullptr);
  };
  kernels::EdgeMaps& maps = sc.frames.maps();
  const std::vector<uint8_t> original = maps.edge;
  const double hidden_before = hidden_sum(maps);
  for (const uint8_t value : {uint8_t{255}, uint8_t{0}}) {
    maps.edge = original;
    for (const auto& px : only_hidden) maps.edge[maps.index(px.first, px.second)] = value;
    sc.like.prepare_frame(maps);
    const LikelihoodTerms t = sc.like.evaluate(pose, truth, 0);
    EXPECT_EQ(t.total, base.total) << "edges set to " << int(value);
    EXPECT_EQ(t.edge, base.edge);
    EXPECT_EQ(t.visible_points, base.visible_points);
    if (value == 255) {
      const double hidden_after = hidden_sum(maps);
      // More than 1 nat per hidden point (measured: docs/tuning.md).
      EXPECT_GT(hidden_after - hidden_before, 1.0 * hidden);
    }
  }
  // Control: the same change on the visible points' lines moves the likelihood.
  maps.edge = original;
  int changed = 0;
  for (const auto& px : on_visible)
    if (in_roi(px) && !maps.edge[maps.index(px.first, px.second)]) {
      maps.edge[maps.index(px.first, px.second)] = 255;
      ++changed;
    }
  sc.like.prepare_frame(maps);
  EXPECT_GT(changed, 100);
  // (Measured: docs/tuning.md.)
  EXPECT_GT(sc.like.evaluate(pose, truth, 0).edge, base.edge + 50.0);
  maps.edge = original;
}

TEST(HandLikelihood, TermsAddUpAsDocumented) {
  Scene sc;
  const JointAngles& truth = test::named_posture("victory");
  const Pose pose = scene_pose();
  sc.show(pose, truth, 41);
  const LikelihoodParams& lp = sc.like.params();
  // The low-resolution silhouette holds about silhouette_area / scale^2 pixels.
  const double expected_area = sc.frames.maps().silhouette_area / double(lp.raster_scale * lp.raster_scale);
  EXPECT_NEAR(sc.like.image_area(), expected_area, 0.03 * expected_area);
  for (const double dx : {0.0, 10.0, 40.0}) {
    Pose p = pose;
    p.tx += dx;
    p.s *= 1.0 + dx / 200.0;
    const LikelihoodTerms t = sc.like.evaluate(p, truth, 0);
    const double ai = sc.like.image_area(), am = t.model_area;
    const double sigma = lp.sigma_area_frac * ai;
    EXPECT_NEAR(t.area, -(ai - am) * (ai - am) / (2 * sigma * sigma), 1e-9 * (1 + std::fabs(t.area)));
    EXPECT_NEAR(t.overlap, -lp.overlap_weight * (ai + am - 2.0 * t.overlap_area), 1e-9);
    EXPECT_DOUBLE_EQ(t.total, t.edge + t.area + t.overlap);
    EXPECT_LE(t.overlap_area, t.model_area);
    const int max_points = kPatches * 2 * lp.points_per_lateral + kFingers * (lp.points_per_tip + 2 * lp.points_per_joint);
    EXPECT_LE(t.visible_points, max_points);
    if (dx == 0.0) {
      // At the truth the model covers the silhouette: IoU near 1.
      const double iou = t.overlap_area / (ai + am - t.overlap_area);
      EXPECT_GT(iou, 0.93);  // measured: docs/tuning.md
    }
  }
  // Finger masks: the edge terms of single fingers add up to the whole hand's;
  // the silhouette terms do not depend on the mask.
  const LikelihoodTerms all = sc.like.evaluate(pose, truth, 0);
  double edge_sum = 0.0;
  int points = 0;
  for (int f = 0; f < kFingers; ++f) {
    const LikelihoodTerms t = sc.like.evaluate(pose, truth, 1, 1u << f);
    EXPECT_EQ(t.area, all.area);
    EXPECT_EQ(t.overlap, all.overlap);
    edge_sum += t.edge;
    points += t.visible_points;
  }
  EXPECT_EQ(points, all.visible_points);
  EXPECT_NEAR(edge_sum, all.edge, 1e-4 * std::fabs(all.edge) + 1e-3);
  const LikelihoodTerms none = sc.like.evaluate(pose, truth, 0, 0u);
  EXPECT_EQ(none.edge, 0.0);
  EXPECT_EQ(none.visible_points, 0);
}

TEST(HandLikelihood, SlotsAgreeAndFramesDoNotLeak) {
  // The same hypothesis in any slot; preparing another frame and then the
  // first again gives the first frame's values back bit for bit, as does a
  // fresh likelihood.
  Scene sc;
  const JointAngles& ja = test::named_posture("open");
  const JointAngles& jb = test::named_posture("point");
  const Pose pa = scene_pose();
  const Pose pb = test::frontal_pose(220, 260, 1.2, -20.0);
  sc.show(pa, ja, 51);
  const kernels::EdgeMaps first = sc.frames.maps();
  const LikelihoodTerms a0 = sc.like.evaluate(pa, ja, 0), a1 = sc.like.evaluate(pa, ja, 1);
  EXPECT_EQ(a0.total, a1.total);
  const LikelihoodTerms cross = sc.like.evaluate(pb, jb, 1);
  sc.show(pb, jb, 52);
  const LikelihoodTerms b = sc.like.evaluate(pb, jb, 0);
  EXPECT_NE(b.total, cross.total);
  sc.like.prepare_frame(first);
  EXPECT_EQ(sc.like.evaluate(pa, ja, 1).total, a0.total);
  EXPECT_EQ(sc.like.evaluate(pb, jb, 0).total, cross.total);
  HandLikelihood fresh;
  fresh.configure(sc.model, kW, kH, LikelihoodParams{}, 1);
  fresh.prepare_frame(first);
  EXPECT_EQ(fresh.evaluate(pa, ja, 0).total, a0.total);
  // An empty frame (no silhouette, no edges) leaves only the silhouette terms'
  // penalty and the per-point cost.
  kernels::EdgeMaps empty;
  empty.allocate(kW, kH);
  sc.like.prepare_frame(empty);
  EXPECT_EQ(sc.like.image_area(), 0);
  const LikelihoodTerms e = sc.like.evaluate(pa, ja, 0);
  EXPECT_NEAR(e.edge, -sc.like.params().point_cost * e.visible_weight, 1e-6);
  EXPECT_LT(e.total, a0.total);
}
