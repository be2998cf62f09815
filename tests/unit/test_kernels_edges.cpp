// Edge-stage kernels (kernels/edges/edge_kernels.hpp): SIMD == scalar bit for
// bit on every compiled Highway target, small cases computed by hand or by a
// naive 2D implementation, NMS thinness, hysteresis, and the distance
// transform against brute force.
#include <algorithm>
#include <cmath>
#include <cstdint>
#include <functional>
#include <limits>
#include <random>
#include <vector>

#include <gtest/gtest.h>
#include <hwy/targets.h>

#include "kernels/edges/edge_kernels.hpp"

using namespace handcap::kernels;

namespace {

struct Frame {
  int w = 0, h = 0;
  std::vector<uint8_t> pixels;
  uint8_t& at(int x, int y) { return pixels[static_cast<std::size_t>(y) * w + x]; }
  uint8_t at(int x, int y) const { return pixels[static_cast<std::size_t>(y) * w + x]; }
};

Frame random_frame(int w, int h, uint32_t seed) {
  std::mt19937 rng(seed);
  Frame f{w, h, std::vector<uint8_t>(static_cast<std::size_t>(w) * h)};
  for (auto& p : f.pixels) p = static_cast<uint8_t>(rng() & 0xFF);
  return f;
}

// Runs `check` once per Highway target compiled into this binary and supported
// by the CPU (the dispatcher then picks exactly that target).
void for_each_target(const std::function<void(const char*)>& check) {
  for (const int64_t target : hwy::SupportedAndGeneratedTargets()) {
    hwy::SetSupportedTargetsForTest(target);
    check(hwy::TargetName(target));
  }
  hwy::SetSupportedTargetsForTest(0);
}

// Boxes with odd sizes and offsets, including one-pixel-wide and full-frame ones.
std::vector<PixelBox> test_boxes(int w, int h) {
  std::vector<PixelBox> boxes = {{0, 0, w - 1, h - 1}, {3, 5, w - 2, h - 4}, {1, 2, 1 + 36, 2 + 20}, {7, 1, 7, h - 2},
                                 {w - 2, 0, w - 1, 0}, {5, 3, 5 + 64, 3 + 2}, {2, 7, w - 1, 7 + 16}};
  for (PixelBox& b : boxes) {  // keep inside the frame
    b.x1 = std::min(b.x1, w - 1);
    b.y1 = std::min(b.y1, h - 1);
  }
  return boxes;
}

// Naive 2D references with clamped coordinates (independent of the separable code).
int naive_gaussian(const Frame& f, const PixelBox& b, int x, int y) {
  static const int k[5] = {1, 4, 6, 4, 1};
  int s = 0;
  for (int i = -2; i <= 2; ++i)
    for (int j = -2; j <= 2; ++j)
      s += k[i + 2] * k[j + 2] * f.at(std::clamp(x + j, b.x0, b.x1), std::clamp(y + i, b.y0, b.y1));
  return (s + 128) >> 8;
}

void naive_sobel(const Frame& f, const PixelBox& b, int x, int y, int& gx, int& gy) {
  auto p = [&](int dx, int dy) { return static_cast<int>(f.at(std::clamp(x + dx, b.x0, b.x1), std::clamp(y + dy, b.y0, b.y1))); };
  gx = (p(1, -1) + 2 * p(1, 0) + p(1, 1)) - (p(-1, -1) + 2 * p(-1, 0) + p(-1, 1));
  gy = (p(-1, 1) + 2 * p(0, 1) + p(1, 1)) - (p(-1, -1) + 2 * p(0, -1) + p(1, -1));
}

}  // namespace

TEST(KernelsEdges, GaussianImpulseAndConstantByHand) {
  EdgeScratch scratch;
  scratch.allocate(9, 9);
  Frame f{9, 9, std::vector<uint8_t>(81, 0)};
  f.at(4, 4) = 255;
  std::vector<uint8_t> out(81, 0);
  const PixelBox box{0, 0, 8, 8};
  gaussian5_scalar(f.pixels.data(), 9, out.data(), 9, box, scratch);
  // round(255 * b_i * b_j / 256), b = [1 4 6 4 1]: 255*36 -> 36, 255*24 -> 24,
  // 255*16 -> 16, 255*6 -> 6, 255*4 -> 4, 255*1 -> 1.
  EXPECT_EQ(out[4 * 9 + 4], 36);
  EXPECT_EQ(out[4 * 9 + 5], 24);
  EXPECT_EQ(out[5 * 9 + 5], 16);
  EXPECT_EQ(out[4 * 9 + 6], 6);
  EXPECT_EQ(out[5 * 9 + 6], 4);
  EXPECT_EQ(out[6 * 9 + 6], 1);
  EXPECT_EQ(out[4 * 9 + 7], 0);
  std::fill(f.pixels.begin(), f.pixels.end(), uint8_t{173});
  gaussian5_scalar(f.pixels.data(), 9, out.data(), 9, box, scratch);
  for (const uint8_t v : out) EXPECT_EQ(v, 173);
}

TEST(KernelsEdges, GaussianMatchesNaive2DWithBoxBorderReplicated) {
  const Frame f = random_frame(53, 41, 7);
  EdgeScratch scratch;
  scratch.allocate(f.w, f.h);
  for (const PixelBox& box : test_boxes(f.w, f.h)) {
    std::vector<uint8_t> out(f.pixels.size(), 0);
    gaussian5_scalar(f.pixels.data(), f.w, out.data(), f.w, box, scratch);
    for (int y = 0; y < f.h; ++y)
      for (int x = 0; x < f.w; ++x) {
        const bool inside = x >= box.x0 && x <= box.x1 && y >= box.y0 && y <= box.y1;
        ASSERT_EQ(out[static_cast<std::size_t>(y) * f.w + x], inside ? naive_gaussian(f, box, x, y) : 0)
            << x << "," << y;
      }
  }
}

TEST(KernelsEdges, SobelRampAndStepByHand) {
  EdgeScratch scratch;
  scratch.allocate(8, 6);
  Frame f{8, 6, std::vector<uint8_t>(48)};
  for (int y = 0; y < 6; ++y)
    for (int x = 0; x < 8; ++x) f.at(x, y) = static_cast<uint8_t>(10 + 3 * x + 20 * (y >= 3));
  std::vector<int16_t> gx(48), gy(48);
  std::vector<uint16_t> mag(48);
  sobel3_scalar(f.pixels.data(), 8, gx.data(), gy.data(), mag.data(), 8, {0, 0, 7, 5}, scratch);
  // Interior: gx = 4 * (2 * 3) = 24. At the box's left/right column the border
  // is replicated: gx = 4 * 3 = 12. Step of 20 between rows 2 and 3: gy = 4 * 20 = 80
  // on both rows, 0 elsewhere.
  EXPECT_EQ(gx[1 * 8 + 3], 24);
  EXPECT_EQ(gx[1 * 8 + 0], 12);
  EXPECT_EQ(gx[1 * 8 + 7], 12);
  EXPECT_EQ(gy[1 * 8 + 3], 0);
  EXPECT_EQ(gy[2 * 8 + 3], 80);
  EXPECT_EQ(gy[3 * 8 + 3], 80);
  EXPECT_EQ(gy[4 * 8 + 3], 0);
  EXPECT_EQ(gy[2 * 8 + 0], 80);  // replicated column: same vertical step
  EXPECT_EQ(mag[2 * 8 + 3], 24 + 80);
}

TEST(KernelsEdges, SobelMatchesNaive2D) {
  const Frame f = random_frame(47, 39, 11);
  EdgeScratch scratch;
  scratch.allocate(f.w, f.h);
  for (const PixelBox& box : test_boxes(f.w, f.h)) {
    std::vector<int16_t> gx(f.pixels.size(), 0), gy(f.pixels.size(), 0);
    std::vector<uint16_t> mag(f.pixels.size(), 0);
    sobel3_scalar(f.pixels.data(), f.w, gx.data(), gy.data(), mag.data(), f.w, box, scratch);
    for (int y = box.y0; y <= box.y1; ++y)
      for (int x = box.x0; x <= box.x1; ++x) {
        int ex, ey;
        naive_sobel(f, box, x, y, ex, ey);
        const std::size_t i = static_cast<std::size_t>(y) * f.w + x;
        ASSERT_EQ(gx[i], ex);
        ASSERT_EQ(gy[i], ey);
        ASSERT_EQ(mag[i], std::abs(ex) + std::abs(ey));
      }
  }
}

TEST(KernelsEdges, GaussianAndSobelSimdEqualScalarOnEveryTarget) {
  for (const auto& [w, h] : std::vector<std::pair<int, int>>{{77, 53}, {641, 17}, {16, 16}, {130, 67}}) {
    const Frame f = random_frame(w, h, static_cast<uint32_t>(w * 31 + h));
    EdgeScratch scratch;
    scratch.allocate(w, h);
    const std::size_t n = f.pixels.size();
    for (const PixelBox& box : test_boxes(w, h)) {
      std::vector<uint8_t> s_ref(n, 0);
      std::vector<int16_t> gx_ref(n, 0), gy_ref(n, 0);
      std::vector<uint16_t> m_ref(n, 0);
      gaussian5_scalar(f.pixels.data(), w, s_ref.data(), w, box, scratch);
      // Sobel on the raw random image (more varied gradients than the smoothed one).
      sobel3_scalar(f.pixels.data(), w, gx_ref.data(), gy_ref.data(), m_ref.data(), w, box, scratch);
      for_each_target([&](const char* target) {
        std::vector<uint8_t> s(n, 0);
        std::vector<int16_t> gx(n, 0), gy(n, 0);
        std::vector<uint16_t> m(n, 0);
        gaussian5_simd(f.pixels.data(), w, s.data(), w, box, scratch);
        sobel3_simd(f.pixels.data(), w, gx.data(), gy.data(), m.data(), w, box, scratch);
        EXPECT_EQ(s, s_ref) << target << " " << w << "x" << h << " box " << box.x0 << "," << box.y0;
        EXPECT_EQ(gx, gx_ref) << target;
        EXPECT_EQ(gy, gy_ref) << target;
        EXPECT_EQ(m, m_ref) << target;
      });
    }
  }
}

TEST(KernelsEdges, CannySimdEqualsScalarOnEveryTarget) {
  for (const auto& [w, h] : std::vector<std::pair<int, int>>{{77, 53}, {641, 17}, {16, 16}, {130, 67}}) {
    const Frame f = random_frame(w, h, static_cast<uint32_t>(w + 17 * h));
    EdgeScratch scratch;
    scratch.allocate(w, h);
    const std::size_t n = f.pixels.size();
    std::vector<uint8_t> smooth(n);
    std::vector<int16_t> gx(n), gy(n);
    std::vector<uint16_t> mag(n);
    const PixelBox frame_box{0, 0, w - 1, h - 1};
    gaussian5_scalar(f.pixels.data(), w, smooth.data(), w, frame_box, scratch);
    sobel3_scalar(smooth.data(), w, gx.data(), gy.data(), mag.data(), w, frame_box, scratch);
    for (const PixelBox& box : test_boxes(w, h)) {
      for (const auto& [low, high] : std::vector<std::pair<int, int>>{{10, 30}, {40, 80}, {0, 0}}) {
        std::vector<uint8_t> ref(n, 3), e(n, 3);
        const CannyResult a = canny_scalar(gx.data(), gy.data(), mag.data(), w, box, low, high, ref.data(), scratch);
        for_each_target([&](const char* target) {
          std::fill(e.begin(), e.end(), uint8_t{3});
          const CannyResult b = canny_simd(gx.data(), gy.data(), mag.data(), w, box, low, high, e.data(), scratch);
          EXPECT_EQ(e, ref) << target << " " << w << "x" << h << " thresholds " << low << "/" << high;
          EXPECT_EQ(a.count, b.count) << target;
          EXPECT_EQ(a.edge_box.x0, b.edge_box.x0) << target;
          EXPECT_EQ(a.edge_box.y1, b.edge_box.y1) << target;
        });
        if (low == 10 && box.x1 - box.x0 > 8 && box.y1 - box.y0 > 8) {
          EXPECT_GT(a.count, 0);
        }
      }
    }
  }
}

TEST(KernelsEdges, SilhouetteMajorityByHandAndSimdEqualsScalar) {
  // Hand case: a 5x4 block of foreground plus an isolated noise pixel and a
  // one-pixel hole; the majority removes the pixel, fills the hole and rounds
  // the block's corners (a corner pixel sees only 4 of 9).
  Frame f{12, 10, std::vector<uint8_t>(120, 50)};
  for (int y = 2; y <= 5; ++y)
    for (int x = 3; x <= 7; ++x) f.at(x, y) = 90;
  f.at(5, 3) = 50;   // hole
  f.at(10, 8) = 10;  // isolated dark noise pixel (|10 - 50| > 20)
  EdgeScratch scratch;
  scratch.allocate(12, 10);
  std::vector<uint8_t> ref(120, 7);
  const SilhouetteResult r = silhouette_scalar(f.pixels.data(), 12, 12, 10, 50, 20, ref.data(), 12, scratch);
  EXPECT_EQ(r.area, 5 * 4 - 4);
  EXPECT_EQ(r.box.x0, 3);
  EXPECT_EQ(r.box.x1, 7);
  EXPECT_EQ(r.box.y0, 2);
  EXPECT_EQ(r.box.y1, 5);
  EXPECT_EQ(ref[3 * 12 + 5], 255);
  EXPECT_EQ(ref[2 * 12 + 3], 0);
  EXPECT_EQ(ref[8 * 12 + 10], 0);

  for (const auto& [w, h] : std::vector<std::pair<int, int>>{{12, 10}, {77, 53}, {641, 19}, {16, 16}}) {
    // Blobs on a noisy background, touching the frame border.
    Frame g = random_frame(w, h, static_cast<uint32_t>(3 * w + h));
    std::mt19937 rng(static_cast<uint32_t>(w));
    for (auto& p : g.pixels) p = static_cast<uint8_t>(100 + static_cast<int>(p % 31) - 15);
    for (int y = 0; y < h; ++y)
      for (int x = 0; x < w; ++x)
        if ((x - w / 3) * (x - w / 3) + (y - h / 2) * (y - h / 2) < (h * h) / 5 || x >= w - 2) g.at(x, y) = static_cast<uint8_t>(rng() % 2 ? 180 : 20);
    scratch.allocate(w, h);
    for (const uint8_t threshold : {uint8_t{10}, uint8_t{14}, uint8_t{60}}) {
      std::vector<uint8_t> s_ref(g.pixels.size(), 7), s(g.pixels.size(), 9);
      const SilhouetteResult a = silhouette_scalar(g.pixels.data(), w, w, h, 100, threshold, s_ref.data(), w, scratch);
      for_each_target([&](const char* target) {
        std::fill(s.begin(), s.end(), uint8_t{9});
        const SilhouetteResult b = silhouette_simd(g.pixels.data(), w, w, h, 100, threshold, s.data(), w, scratch);
        EXPECT_EQ(s, s_ref) << target << " " << w << "x" << h;
        EXPECT_EQ(a.area, b.area) << target;
        EXPECT_EQ(a.box.x0, b.box.x0) << target;
        EXPECT_EQ(a.box.x1, b.box.x1) << target;
        EXPECT_EQ(a.box.y0, b.box.y0) << target;
        EXPECT_EQ(a.box.y1, b.box.y1) << target;
      });
      EXPECT_GT(a.area, 0);
    }
  }
}

TEST(KernelsEdges, CannyIsThinOnBlurredShapes) {
  // A blurred disc and a blurred straight step: after NMS the edges are one
  // pixel thick (no 2x2 block of edge pixels; one edge per row on the step).
  const int w = 96, h = 80;
  Frame f{w, h, std::vector<uint8_t>(static_cast<std::size_t>(w) * h)};
  const double cx = 40.3, cy = 39.7, radius = 24.0, blur = 1.6;
  for (int y = 0; y < h; ++y)
    for (int x = 0; x < w; ++x) {
      const double r = std::hypot(x - cx, y - cy);
      const double disc = 0.5 * std::erfc((r - radius) / (blur * std::sqrt(2.0)));
      const double step = 0.5 * std::erfc((x - 80.5) / (blur * std::sqrt(2.0)));
      f.at(x, y) = static_cast<uint8_t>(std::lround(30 + 150 * disc + 60 * (1 - step)));
    }
  EdgeScratch scratch;
  scratch.allocate(w, h);
  const std::size_t n = f.pixels.size();
  std::vector<uint8_t> smooth(n), edge(n, 0);
  std::vector<int16_t> gx(n), gy(n);
  std::vector<uint16_t> mag(n);
  const PixelBox box{0, 0, w - 1, h - 1};
  gaussian5_scalar(f.pixels.data(), w, smooth.data(), w, box, scratch);
  sobel3_scalar(smooth.data(), w, gx.data(), gy.data(), mag.data(), w, box, scratch);
  const CannyResult c = canny_scalar(gx.data(), gy.data(), mag.data(), w, box, 20, 40, edge.data(), scratch);
  auto e = [&](int x, int y) { return edge[static_cast<std::size_t>(y) * w + x] != 0; };
  for (int y = 0; y + 1 < h; ++y)
    for (int x = 0; x + 1 < w; ++x) EXPECT_FALSE(e(x, y) && e(x + 1, y) && e(x, y + 1) && e(x + 1, y + 1)) << x << "," << y;
  // Along its (quantised) gradient direction an edge pixel has no edge neighbour:
  // the curve is crossed by one edge pixel.
  int across = 0;
  for (int y = 1; y + 1 < h; ++y)
    for (int x = 1; x + 1 < w; ++x) {
      if (!e(x, y)) continue;
      const double angle = std::atan2(gy[static_cast<std::size_t>(y) * w + x], gx[static_cast<std::size_t>(y) * w + x]);
      const int dx = static_cast<int>(std::lround(std::cos(angle) * std::sqrt(2.0) * 0.99));
      const int dy = static_cast<int>(std::lround(std::sin(angle) * std::sqrt(2.0) * 0.99));
      across += e(x + dx, y + dy) || e(x - dx, y - dy);
    }
  EXPECT_EQ(across, 0);
  // Disc: every edge pixel within 1 px of the circle, and between the lengths of
  // an 8-connected (4 sqrt(2) r pixels) and a 4-connected (8 r) digital circle.
  int disc_edges = 0;
  for (int y = 0; y < h; ++y)
    for (int x = 0; x < 70; ++x)
      if (e(x, y)) {
        ++disc_edges;
        EXPECT_LT(std::abs(std::hypot(x - cx, y - cy) - radius), 1.0) << x << "," << y;
      }
  EXPECT_GT(disc_edges, static_cast<int>(4 * std::sqrt(2.0) * radius * 0.95));
  EXPECT_LE(disc_edges, static_cast<int>(8 * radius));
  // Step at x = 80.5: exactly one edge per interior row, at column 80 or 81.
  for (int y = 1; y < h - 1; ++y) {
    int count = 0;
    for (int x = 72; x < w; ++x) count += e(x, y);
    EXPECT_EQ(count, 1) << "row " << y;
    EXPECT_TRUE(e(80, y) || e(81, y)) << "row " << y;
  }
  // Count and box agree with the map; the frame's outer ring is never an edge.
  int total = 0;
  PixelBox b;
  for (int y = 0; y < h; ++y)
    for (int x = 0; x < w; ++x)
      if (e(x, y)) {
        ++total;
        if (b.empty()) b = {x, y, x, y};
        b = {std::min(b.x0, x), std::min(b.y0, y), std::max(b.x1, x), std::max(b.y1, y)};
        EXPECT_TRUE(x > 0 && y > 0 && x < w - 1 && y < h - 1);
      }
  EXPECT_EQ(c.count, total);
  EXPECT_EQ(c.edge_box.x0, b.x0);
  EXPECT_EQ(c.edge_box.y1, b.y1);
}

TEST(KernelsEdges, CannyHysteresisKeepsOnlyChainsTouchingAStrongPixel) {
  // Two horizontal ridges of weak maxima (vertical gradient, so NMS compares
  // up/down neighbours, which are 0); only the first contains a strong pixel.
  const int w = 30, h = 12;
  const std::size_t n = static_cast<std::size_t>(w) * h;
  std::vector<int16_t> gx(n, 0), gy(n, 0);
  std::vector<uint16_t> mag(n, 0);
  std::vector<uint8_t> edge(n, 77);
  auto set = [&](int x, int y, int m) {
    gy[static_cast<std::size_t>(y) * w + x] = static_cast<int16_t>(m);
    mag[static_cast<std::size_t>(y) * w + x] = static_cast<uint16_t>(m);
  };
  for (int x = 3; x < 20; ++x) set(x, 3, 30);
  set(12, 3, 90);
  for (int x = 3; x < 20; ++x) set(x, 8, 30);
  set(25, 8, 10);  // below the low threshold
  EdgeScratch scratch;
  scratch.allocate(w, h);
  const CannyResult c = canny_scalar(gx.data(), gy.data(), mag.data(), w, {0, 0, w - 1, h - 1}, 20, 60, edge.data(), scratch);
  EXPECT_EQ(c.count, 17);
  for (int x = 0; x < w; ++x) {
    EXPECT_EQ(edge[3 * w + x], (x >= 3 && x < 20) ? 255 : 0) << x;
    EXPECT_EQ(edge[8 * w + x], 0) << x;
  }
  for (std::size_t i = 0; i < n; ++i) EXPECT_TRUE(edge[i] == 0 || edge[i] == 255);
}

namespace {

// Brute-force check of one distance map over `box`: exact distance (or the cap)
// and a nearest index that is an edge pixel at that distance.
void expect_exact_distance(const std::vector<uint8_t>& edge, int w, const PixelBox& box, float max_distance,
                           const std::vector<float>& dist, const std::vector<int32_t>& near) {
  std::vector<std::pair<int, int>> edges;
  for (int y = box.y0; y <= box.y1; ++y)
    for (int x = box.x0; x <= box.x1; ++x)
      if (edge[static_cast<std::size_t>(y) * w + x]) edges.emplace_back(x, y);
  for (int y = box.y0; y <= box.y1; ++y)
    for (int x = box.x0; x <= box.x1; ++x) {
      int best = std::numeric_limits<int>::max();
      for (const auto& [ex, ey] : edges) best = std::min(best, (ex - x) * (ex - x) + (ey - y) * (ey - y));
      const std::size_t i = static_cast<std::size_t>(y) * w + x;
      if (static_cast<double>(best) <= static_cast<double>(max_distance) * max_distance) {
        ASSERT_EQ(dist[i], std::sqrt(static_cast<float>(best))) << x << "," << y;
        ASSERT_GE(near[i], 0);
        const int nx = near[i] % w, ny = near[i] / w;
        ASSERT_TRUE(edge[static_cast<std::size_t>(near[i])] != 0) << x << "," << y;
        ASSERT_EQ((nx - x) * (nx - x) + (ny - y) * (ny - y), best) << x << "," << y;
      } else {
        ASSERT_EQ(dist[i], max_distance) << x << "," << y;
        ASSERT_EQ(near[i], -1) << x << "," << y;
      }
    }
}

}  // namespace

TEST(KernelsEdges, DistanceTransformExactAgainstBruteForceScalarAndSimd) {
  std::mt19937 rng(5);
  struct Case {
    int w, h;
    PixelBox box;
    float cap;
    double density;
  };
  const std::vector<Case> cases = {
      {61, 47, {0, 0, 60, 46}, 32.f, 0.004},  {61, 47, {3, 5, 58, 40}, 7.5f, 0.01},
      {90, 33, {1, 2, 88, 31}, 12.f, 0.0015}, {40, 40, {5, 5, 5 + 20, 5 + 30}, 3.f, 0.03},
      {70, 30, {0, 0, 69, 29}, 127.f, 0.0005}, {50, 50, {9, 11, 49, 20}, 20.f, 0.0},
      {130, 25, {1, 1, 128, 23}, 9.f, 0.05}};
  for (const Case& c : cases) {
    EdgeScratch scratch;
    scratch.allocate(c.w, c.h);
    const std::size_t n = static_cast<std::size_t>(c.w) * c.h;
    std::vector<uint8_t> edge(n, 0);
    std::bernoulli_distribution on(c.density);
    for (std::size_t i = 0; i < n; ++i) edge[i] = on(rng) ? 255 : 0;
    // Plus a line segment (ties between many equidistant pixels).
    for (int x = c.box.x0; x <= std::min(c.box.x1, c.box.x0 + 15); ++x) edge[static_cast<std::size_t>(c.box.y0 + (c.box.y1 - c.box.y0) / 2) * c.w + x] = c.density > 0 ? 255 : 0;
    std::vector<float> d_ref(n, -1.f), d(n);
    std::vector<int32_t> n_ref(n, -5), nn(n);
    distance_transform_scalar(edge.data(), c.w, c.box, c.cap, d_ref.data(), n_ref.data(), scratch);
    expect_exact_distance(edge, c.w, c.box, c.cap, d_ref, n_ref);
    for_each_target([&](const char* target) {
      std::fill(d.begin(), d.end(), -1.f);
      std::fill(nn.begin(), nn.end(), -5);
      distance_transform_simd(edge.data(), c.w, c.box, c.cap, d.data(), nn.data(), scratch);
      EXPECT_EQ(d, d_ref) << target << " case " << c.w << "x" << c.h << " cap " << c.cap;
      EXPECT_EQ(nn, n_ref) << target;
    });
    // Outside the box nothing is written.
    for (int y = 0; y < c.h; ++y)
      for (int x = 0; x < c.w; ++x)
        if (x < c.box.x0 || x > c.box.x1 || y < c.box.y0 || y > c.box.y1) {
          ASSERT_EQ(d_ref[static_cast<std::size_t>(y) * c.w + x], -1.f);
          ASSERT_EQ(n_ref[static_cast<std::size_t>(y) * c.w + x], -5);
        }
  }
}
