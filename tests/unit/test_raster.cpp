// The rasteriser: pixel-centre coverage, area against the analytic polygon
// area, depth test (occlusion map), clearing.
#include <cmath>
#include <limits>
#include <vector>

#include <gtest/gtest.h>

#include "engine/model/hand_raster.hpp"
#include "engine/model/kinematics.hpp"
#include "kernels/raster/depth_raster.hpp"
#include "kernels/raster/label_raster.hpp"

using namespace handcap;
using kernels::DepthRaster;
using kernels::RasterPolygon;

namespace {
RasterPolygon poly(const std::vector<float>& x, const std::vector<float>& y, uint8_t label, float z) {
  RasterPolygon p;
  p.x = x.data();
  p.y = y.data();
  p.n = static_cast<int>(x.size());
  p.zc = z;
  p.label = label;
  return p;
}
}  // namespace

TEST(DepthRaster, AxisAlignedSquareCoversPixelCentres) {
  DepthRaster r;
  r.configure(20, 20, false);
  const std::vector<float> x = {2.5f, 7.5f, 7.5f, 2.5f}, y = {3.f, 3.f, 8.f, 8.f};
  r.draw(poly(x, y, 5, 0.f));
  // Columns 3..7 (centres in [2.5, 7.5)), rows 3..7 (centres in [3, 8)).
  EXPECT_EQ(r.labelled_count(), 25);
  EXPECT_EQ(r.label_at(3, 3), 5);
  EXPECT_EQ(r.label_at(2, 3), 0);
  EXPECT_EQ(r.label_at(7, 7), 5);
  EXPECT_EQ(r.label_at(8, 7), 0);
  EXPECT_EQ(r.label_at(7, 8), 0);
}

TEST(DepthRaster, AreaMatchesAnalyticAreaOfARotatedPolygon) {
  DepthRaster r;
  r.configure(400, 400, false);
  // A rotated non-convex polygon (an L shape) of area 3 * 60^2.
  std::vector<Eigen::Vector2d> shape = {{0, 0}, {120, 0}, {120, 60}, {60, 60}, {60, 120}, {0, 120}};
  std::vector<float> x, y;
  const double a = 0.37;
  for (const auto& p : shape) {
    x.push_back(static_cast<float>(200 + std::cos(a) * (p.x() - 60) - std::sin(a) * (p.y() - 60)));
    y.push_back(static_cast<float>(200 + std::sin(a) * (p.x() - 60) + std::cos(a) * (p.y() - 60)));
  }
  r.draw(poly(x, y, 1, 0.f));
  const double area = 3 * 60.0 * 60.0;
  EXPECT_NEAR(r.labelled_count(), area, 0.01 * area);
}

TEST(DepthRaster, SharedEdgeIsCoveredOnce) {
  DepthRaster r;
  r.configure(50, 50, false);
  const std::vector<float> x1 = {5.3f, 20.7f, 12.1f}, y1 = {4.2f, 30.9f, 40.6f};
  const std::vector<float> x2 = {5.3f, 30.2f, 20.7f}, y2 = {4.2f, 10.1f, 30.9f};
  r.draw(poly(x1, y1, 1, 0.f));
  const int a1 = r.labelled_count();
  DepthRaster r2;
  r2.configure(50, 50, false);
  r2.draw(poly(x2, y2, 2, 0.f));
  const int a2 = r2.labelled_count();
  r.draw(poly(x2, y2, 2, 1.f));  // farther: must not overwrite, and must not double count
  EXPECT_EQ(r.labelled_count(), a1 + a2);
}

TEST(DepthRaster, NearerPolygonWinsAndClearResets) {
  DepthRaster r;
  r.configure(30, 30, true);
  const std::vector<float> x = {0.f, 20.f, 20.f, 0.f}, y = {0.f, 0.f, 20.f, 20.f};
  const std::vector<float> x2 = {10.f, 30.f, 30.f, 10.f}, y2 = {10.f, 10.f, 30.f, 30.f};
  RasterPolygon far = poly(x, y, 1, 5.f);
  RasterPolygon near = poly(x2, y2, 2, 1.f);
  r.draw(near);
  r.draw(far);
  EXPECT_EQ(r.label_at(15, 15), 2);
  EXPECT_EQ(r.label_at(5, 5), 1);
  r.clear();
  EXPECT_EQ(r.labelled_count(), 0);
  EXPECT_EQ(r.label_at(15, 15), 0);
  EXPECT_TRUE(std::isinf(r.depth_at(15, 15)));
}

TEST(HandRasterizer, PalmAreaMatchesScaledPolygonArea) {
  HandModel m = default_hand_model();
  m.fingers[kThumb].twist_deg = 0;  // the twisted thumb stands in front of the palm
  Pose pose;
  pose.tx = 320;
  pose.ty = 240;
  pose.s = 2.0;
  HandRasterizer hr;
  hr.configure(m);
  DepthRaster r;
  r.configure(640, 480, false);
  const HandGeometry g = forward_kinematics(m, JointAngles{});
  hr.draw(m, g, pose, RasterWindow{}, r);
  int palm = 0;
  for (int y = 0; y < 480; ++y)
    for (int x = 0; x < 640; ++x) palm += r.label_at(x, y) == kPalmLabel;
  const double expected = polygon_signed_area(m.palm_polygon) * pose.s * pose.s;
  // Extended fingers lie in the palm plane and the palm is drawn first, so the
  // palm keeps its whole area.
  EXPECT_NEAR(palm, expected, 0.01 * expected);
}

TEST(HandRasterizer, CurledFingerOccludesThePalm) {
  HandModel m = default_hand_model();
  Pose pose;
  pose.tx = 320;
  pose.ty = 240;
  pose.s = 2.0;
  JointAngles j{};
  j[joint_index(kMiddle, kFlex1)] = 80;
  j[joint_index(kMiddle, kFlex2)] = 100;
  j[joint_index(kMiddle, kFlex3)] = 60;
  HandRasterizer hr;
  hr.configure(m);
  DepthRaster r;
  r.configure(640, 480, false);
  const HandGeometry g = forward_kinematics(m, j);
  hr.draw(m, g, pose, RasterWindow{}, r);
  // The middle finger's middle phalanx folds back over the palm, in front of it.
  const Eigen::Vector3d mid = 0.5 * (g.patches[patch_index(kMiddle, 1)].start + g.patches[patch_index(kMiddle, 1)].end);
  const Eigen::Vector2d uv = project(pose, mid);
  EXPECT_EQ(r.label_at(static_cast<int>(std::lround(uv.x())), static_cast<int>(std::lround(uv.y()))),
            patch_label(patch_index(kMiddle, 1)));
}

TEST(HandRasterizer, LowResolutionWindowScalesArea) {
  HandModel m = default_hand_model();
  Pose pose;
  pose.tx = 320;
  pose.ty = 240;
  pose.s = 2.0;
  HandRasterizer hr;
  hr.configure(m);
  const HandGeometry g = forward_kinematics(m, JointAngles{});
  DepthRaster full, quarter;
  full.configure(640, 480, false);
  quarter.configure(160, 120, false);
  hr.draw(m, g, pose, RasterWindow{}, full);
  RasterWindow w;
  w.scale = 4.0;
  hr.draw(m, g, pose, w, quarter);
  EXPECT_NEAR(quarter.labelled_count() * 16.0, full.labelled_count(), 0.05 * full.labelled_count());
}

// Vertices of any value - far beyond INT_MAX, infinite, NaN - neither write
// outside the raster nor paint rows or columns they do not cover: every
// conversion to a pixel index saturates first (kernels/raster/raster_index.hpp).
TEST(DepthRaster, VerticesFarOutsideTheRasterStayOutOfItAndCoveringOnesFillIt) {
  constexpr float kFar = 3e9f, kHuge = 1e12f, kInf = std::numeric_limits<float>::infinity();
  struct Case {
    const char* what;
    std::vector<float> x, y;
    int expected;  // labelled pixels of the 16 x 12 raster
  };
  const std::vector<Case> cases = {
      {"below", {2.f, 10.f, 10.f, 2.f}, {kFar, kFar, kFar + 1e3f, kFar + 1e3f}, 0},
      {"above", {2.f, 10.f, 10.f, 2.f}, {-kFar - 1e3f, -kFar - 1e3f, -kFar, -kFar}, 0},
      {"right", {kFar, kFar + 1e3f, kFar + 1e3f, kFar}, {1.f, 1.f, 8.f, 8.f}, 0},
      {"left", {-kFar - 1e3f, -kFar, -kFar, -kFar - 1e3f}, {1.f, 1.f, 8.f, 8.f}, 0},
      {"covering", {-kHuge, kHuge, kHuge, -kHuge}, {-kHuge, -kHuge, kHuge, kHuge}, 16 * 12},
      {"infinite", {-kInf, kInf, kInf, -kInf}, {0.5f, 0.5f, 4.5f, 4.5f}, -1},
      {"nan", {1.f, std::nanf(""), 8.f}, {1.f, 5.f, std::nanf("")}, -1},
  };
  const auto expect_inside = [](const kernels::PixelBox& b, const char* what) {
    if (b.empty()) return;
    EXPECT_GE(b.x0, 0) << what;
    EXPECT_GE(b.y0, 0) << what;
    EXPECT_LT(b.x1, 16) << what;
    EXPECT_LT(b.y1, 12) << what;
  };
  for (const Case& c : cases) {
    DepthRaster r;
    r.configure(16, 12, true);
    r.draw(poly(c.x, c.y, 3, 0.f));
    expect_inside(r.touched(), c.what);
    if (c.expected >= 0) {
      EXPECT_EQ(r.labelled_count(), c.expected) << c.what;
    }

    kernels::LabelRaster l;
    l.configure(16, 12);
    l.fill_reference(c.x.data(), c.y.data(), static_cast<int>(c.x.size()), 3);
    expect_inside(l.touched(), c.what);
    int labelled = 0;
    for (int y = 0; y < 12; ++y)
      for (int x = 0; x < 16; ++x) labelled += l.at(x, y) != 0;
    if (c.expected >= 0) {
      EXPECT_EQ(labelled, c.expected) << c.what << " (label raster, reference fill)";
    }
  }
}
