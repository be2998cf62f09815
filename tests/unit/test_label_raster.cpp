// LabelRaster: the edge-walking fill() and the SIMD count() and
// count_not_in() against their straightforward references, pixel for pixel
// and count for count.
#include <gtest/gtest.h>

#include <cmath>
#include <cstring>
#include <random>
#include <vector>

#include "kernels/raster/label_raster.hpp"

namespace handcap {
namespace {

using kernels::LabelRaster;

// A random star-shaped (often non-convex) polygon, partly off the raster at times.
void random_polygon(std::mt19937& rng, int n, std::vector<float>& x, std::vector<float>& y) {
  std::uniform_real_distribution<float> cx(-20.f, 180.f), cy(-20.f, 140.f), r(2.f, 70.f), jitter(-0.3f, 0.3f);
  const float x0 = cx(rng), y0 = cy(rng);
  x.resize(n);
  y.resize(n);
  for (int i = 0; i < n; ++i) {
    const float a = 6.2831853f * (static_cast<float>(i) + jitter(rng)) / static_cast<float>(n);
    const float rad = r(rng);
    x[i] = x0 + rad * std::cos(a);
    y[i] = y0 + rad * std::sin(a);
  }
  // Exact integers and half-integers exercise the half-open sampling rule.
  if (rng() % 4 == 0)
    for (int i = 0; i < n; ++i) {
      x[i] = std::round(2.f * x[i]) / 2.f;
      y[i] = std::round(2.f * y[i]) / 2.f;
    }
}

// Paints `trials` random scenes of 1..max_polygons polygons from `make`
// (which fills x, y and returns the vertex count) with fill() and with
// fill_reference(), and checks that they agree pixel for pixel, touched box
// and row extents included. Returns the number of scenes that painted anything.
template <class MakePolygon>
int expect_fill_equals_reference(std::mt19937& rng, int trials, int max_polygons, MakePolygon make) {
  LabelRaster fast, ref;
  fast.configure(160, 120);
  ref.configure(160, 120);
  std::vector<float> x, y;
  int nonempty = 0;
  for (int trial = 0; trial < trials; ++trial) {
    fast.clear();
    ref.clear();
    const int polygons = 1 + static_cast<int>(rng() % static_cast<unsigned>(max_polygons));
    for (int p = 0; p < polygons; ++p) {
      const int n = make(rng, x, y);
      const auto label = static_cast<uint8_t>(1 + p);
      fast.fill(x.data(), y.data(), n, label);
      ref.fill_reference(x.data(), y.data(), n, label);
    }
    if (std::memcmp(fast.labels(), ref.labels(), 160 * 120) != 0) {
      ADD_FAILURE() << "labels differ in trial " << trial;
      return nonempty;
    }
    EXPECT_EQ(fast.touched().empty(), ref.touched().empty()) << "trial " << trial;
    if (ref.touched().empty()) continue;
    ++nonempty;
    EXPECT_EQ(fast.touched().x0, ref.touched().x0) << "trial " << trial;
    EXPECT_EQ(fast.touched().y0, ref.touched().y0) << "trial " << trial;
    EXPECT_EQ(fast.touched().x1, ref.touched().x1) << "trial " << trial;
    EXPECT_EQ(fast.touched().y1, ref.touched().y1) << "trial " << trial;
    for (int row = 0; row < 120; ++row) {
      EXPECT_EQ(fast.row_x0(row), ref.row_x0(row)) << "trial " << trial << " row " << row;
      EXPECT_EQ(fast.row_x1(row), ref.row_x1(row)) << "trial " << trial << " row " << row;
    }
  }
  return nonempty;
}

TEST(LabelRaster, EdgeWalkingFillEqualsTheReferenceScanLineFill) {
  std::mt19937 rng(7);
  const int nonempty = expect_fill_equals_reference(rng, 400, 16, [](std::mt19937& r, std::vector<float>& x,
                                                                     std::vector<float>& y) {
    const int n = 3 + static_cast<int>(r() % 14);  // 3..16: the edge-walking path
    random_polygon(r, n, x, y);
    return n;
  });
  EXPECT_GT(nonempty, 300);
}

// A convex quad like a projected finger patch: long, thin, at any angle,
// sometimes degenerate (a zero-width patch seen edge-on, or a point).
void random_patch(std::mt19937& rng, std::vector<float>& x, std::vector<float>& y) {
  std::uniform_real_distribution<float> c(-10.f, 170.f), len(0.f, 60.f), wid(0.f, 9.f), ang(0.f, 6.2831853f);
  const float cx = c(rng), cy = c(rng) * 0.75f, a = ang(rng), l = len(rng), w = rng() % 8 == 0 ? 0.f : wid(rng);
  const float ux = std::cos(a), uy = std::sin(a);
  const float dx[4] = {0.f, l, l, 0.f}, dy[4] = {0.f, 0.f, w, w * 0.8f};
  x.resize(4);
  y.resize(4);
  for (int k = 0; k < 4; ++k) {
    x[k] = cx + ux * dx[k] - uy * dy[k];
    y[k] = cy + uy * dx[k] + ux * dy[k];
  }
  if (rng() % 4 == 0)
    for (int k = 0; k < 4; ++k) {
      x[k] = std::round(2.f * x[k]) / 2.f;
      y[k] = std::round(2.f * y[k]) / 2.f;
    }
  if (rng() % 2) {  // the other winding
    std::swap(x[1], x[3]);
    std::swap(y[1], y[3]);
  }
}

TEST(LabelRaster, ConvexPatchesTakeTheMonotonePathAndEqualTheReference) {
  // Convex polygons (every projected patch) have two crossings per row and
  // take fill()'s y-monotone path; painted over each other they must still
  // match the reference.
  std::mt19937 rng(11);
  const int nonempty = expect_fill_equals_reference(rng, 600, 15, [](std::mt19937& r, std::vector<float>& x,
                                                                     std::vector<float>& y) {
    random_patch(r, x, y);
    return 4;
  });
  EXPECT_GT(nonempty, 500);
}

TEST(LabelRaster, LargePolygonsFallBackToTheReference) {
  std::mt19937 rng(3);
  LabelRaster fast, ref;
  fast.configure(160, 120);
  ref.configure(160, 120);
  std::vector<float> x, y;
  random_polygon(rng, 40, x, y);
  fast.fill(x.data(), y.data(), 40, 9);
  ref.fill_reference(x.data(), y.data(), 40, 9);
  EXPECT_EQ(0, std::memcmp(fast.labels(), ref.labels(), 160 * 120));
}

TEST(LabelRaster, NonFiniteOrOffRasterVerticesDrawNothing) {
  LabelRaster r;
  r.configure(64, 48);
  const float nan = std::nanf("");
  const float x[4] = {10, 20, nan, 10}, y[4] = {10, 10, 20, 20};
  r.fill(x, y, 4, 1);
  EXPECT_TRUE(r.touched().empty());
  const float fx[4] = {-1e30f, -1e29f, -1e29f, -1e30f}, fy[4] = {-1e30f, -1e30f, 1e30f, 1e30f};
  r.fill(fx, fy, 4, 1);
  EXPECT_TRUE(r.touched().empty());
  const float bx[4] = {-1e30f, 1e30f, 1e30f, -1e30f}, by[4] = {-1e30f, -1e30f, 1e30f, 1e30f};
  r.fill(bx, by, 4, 2);  // covers the whole raster
  int labelled = 0, overlap = 0;
  std::vector<uint8_t> mask(64 * 48, 1);
  r.count(mask.data(), labelled, overlap);
  EXPECT_EQ(labelled, 64 * 48);
  EXPECT_EQ(overlap, 64 * 48);
}

TEST(LabelRaster, SimdCountEqualsTheReferenceCount) {
  std::mt19937 rng(11);
  LabelRaster r;
  r.configure(161, 119);  // odd width: rows end in a partial vector
  std::vector<uint8_t> mask(161 * 119);
  std::vector<float> x, y;
  for (int trial = 0; trial < 200; ++trial) {
    r.clear();
    for (auto& m : mask) m = (rng() % 3 == 0) ? 0 : static_cast<uint8_t>(1 + rng() % 200);
    const int polygons = 1 + static_cast<int>(rng() % 6);
    for (int p = 0; p < polygons; ++p) {
      const int n = 3 + static_cast<int>(rng() % 8);
      random_polygon(rng, n, x, y);
      r.fill(x.data(), y.data(), n, static_cast<uint8_t>(1 + p));
    }
    int l = -1, o = -1, lr = -2, orf = -2;
    r.count(mask.data(), l, o);
    r.count_reference(mask.data(), lr, orf);
    ASSERT_EQ(l, lr) << "trial " << trial;
    ASSERT_EQ(o, orf) << "trial " << trial;
  }
}

TEST(LabelRaster, SimdCountNotInEqualsTheReferenceAndTheUnionArea) {
  std::mt19937 rng(12);
  LabelRaster own, rest, both;
  for (LabelRaster* r : {&own, &rest, &both}) r->configure(161, 119);
  std::vector<uint8_t> mask(161 * 119);
  std::vector<float> x, y;
  for (int trial = 0; trial < 200; ++trial) {
    own.clear();
    rest.clear();
    both.clear();
    for (auto& m : mask) m = (rng() % 3 == 0) ? 0 : static_cast<uint8_t>(1 + rng() % 200);
    for (int p = 0; p < 1 + static_cast<int>(rng() % 6); ++p) {
      const int n = 3 + static_cast<int>(rng() % 8);
      random_polygon(rng, n, x, y);
      LabelRaster& dst = rng() % 2 ? own : rest;
      dst.fill(x.data(), y.data(), n, static_cast<uint8_t>(1 + p));
      both.fill(x.data(), y.data(), n, static_cast<uint8_t>(1 + p));
    }
    int a = -1, o = -1, ar = -2, orf = -2;
    own.count_not_in(rest, mask.data(), a, o);
    own.count_not_in_reference(rest, mask.data(), ar, orf);
    ASSERT_EQ(a, ar) << "trial " << trial;
    ASSERT_EQ(o, orf) << "trial " << trial;
    // |rest| + |own \ rest| is the area of the union, drawn in one raster.
    int lr = 0, lo = 0, lb = 0, ob = 0;
    rest.count(mask.data(), lr, lo);
    both.count(mask.data(), lb, ob);
    ASSERT_EQ(lr + a, lb) << "trial " << trial;
    ASSERT_EQ(lo + o, ob) << "trial " << trial;
  }
}

// The row extents the counts and clear() walk: every labelled pixel lies in
// its row's extent, whichever fill drew it (the edge walk, or the reference
// scan line that large polygons fall back to), and clear() leaves no pixel set.
TEST(LabelRaster, RowExtentsHoldEveryLabelledPixelAndClearResetsAll) {
  std::mt19937 rng(13);
  LabelRaster r;
  r.configure(161, 119);
  std::vector<float> x, y;
  for (int trial = 0; trial < 200; ++trial) {
    for (int p = 0; p < 1 + static_cast<int>(rng() % 6); ++p) {
      const int n = 3 + static_cast<int>(rng() % 24);  // beyond kMaxRowCrossings too
      random_polygon(rng, n, x, y);
      if (rng() % 3 == 0)
        r.fill_reference(x.data(), y.data(), n, static_cast<uint8_t>(1 + p));
      else
        r.fill(x.data(), y.data(), n, static_cast<uint8_t>(1 + p));
    }
    int labelled = 0;
    for (int yy = 0; yy < r.height(); ++yy)
      for (int xx = 0; xx < r.width(); ++xx) {
        if (r.at(xx, yy) == 0) continue;
        ++labelled;
        ASSERT_GE(xx, r.row_x0(yy)) << "trial " << trial;
        ASSERT_LE(xx, r.row_x1(yy)) << "trial " << trial;
        ASSERT_GE(yy, r.touched().y0);
        ASSERT_LE(yy, r.touched().y1);
      }
    std::vector<uint8_t> all(static_cast<size_t>(r.width() * r.height()), 1);
    int l = -1, o = -1;
    r.count(all.data(), l, o);
    ASSERT_EQ(l, labelled) << "trial " << trial;
    if (rng() % 2 == 0) continue;  // sometimes draw over the previous trial's pixels
    r.clear();
    for (int yy = 0; yy < r.height(); ++yy) {
      ASSERT_GT(r.row_x0(yy), r.row_x1(yy));
      for (int xx = 0; xx < r.width(); ++xx) ASSERT_EQ(r.at(xx, yy), 0) << "trial " << trial;
    }
  }
}

}  // namespace
}  // namespace handcap
