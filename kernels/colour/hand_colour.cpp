#include "kernels/colour/hand_colour.hpp"

#include <algorithm>
#include <cmath>

#include "kernels/raster/raster_index.hpp"

namespace handcap::kernels {

namespace {

// Inside a convex polygon of n vertices (either winding): every edge's cross
// product has one sign.
bool inside_convex(const float* p, int n, float x, float y) noexcept {
  if (n < 3) return false;
  int sign = 0;
  for (int i = 0; i < n; ++i) {
    const int j = (i + 1) % n;
    const float ex = p[2 * j] - p[2 * i], ey = p[2 * j + 1] - p[2 * i + 1];
    const float c = ex * (y - p[2 * i + 1]) - ey * (x - p[2 * i]);
    const int s = c > 0 ? 1 : (c < 0 ? -1 : 0);
    if (s == 0) continue;
    if (sign == 0) sign = s;
    else if (s != sign) return false;
  }
  return true;
}

// Andrew's monotone chain over at most 21 points; writes the hull (counter-
// clockwise in image axes) to `out`, returns its vertex count.
int convex_hull(std::array<float, 42> pts, int n, float* out) noexcept {
  // Insertion sort by (x, y): n <= 21.
  for (int i = 1; i < n; ++i) {
    const float x = pts[2 * i], y = pts[2 * i + 1];
    int j = i - 1;
    while (j >= 0 && (pts[2 * j] > x || (pts[2 * j] == x && pts[2 * j + 1] > y))) {
      pts[2 * (j + 1)] = pts[2 * j];
      pts[2 * (j + 1) + 1] = pts[2 * j + 1];
      --j;
    }
    pts[2 * (j + 1)] = x;
    pts[2 * (j + 1) + 1] = y;
  }
  auto cross = [&](const float* o, const float* a, const float* b) {
    return (a[0] - o[0]) * (b[1] - o[1]) - (a[1] - o[1]) * (b[0] - o[0]);
  };
  std::array<float, 2 * 44> h{};
  int k = 0;
  for (int i = 0; i < n; ++i) {
    while (k >= 2 && cross(&h[2 * (k - 2)], &h[2 * (k - 1)], &pts[2 * i]) <= 0) --k;
    h[2 * k] = pts[2 * i], h[2 * k + 1] = pts[2 * i + 1], ++k;
  }
  for (int i = n - 2, t = k + 1; i >= 0; --i) {
    while (k >= t && cross(&h[2 * (k - 2)], &h[2 * (k - 1)], &pts[2 * i]) <= 0) --k;
    h[2 * k] = pts[2 * i], h[2 * k + 1] = pts[2 * i + 1], ++k;
  }
  const int m = std::min(k - 1, HandRegion::kMaxPolygon);
  std::copy(h.begin(), h.begin() + 2 * std::max(m, 0), out);
  return std::max(m, 0);
}

}  // namespace

bool HandRegion::inside_hand(float x, float y) const noexcept {
  if (inside_convex(palm.data(), palm_count, x, y)) return true;
  for (int i = 0; i < capsule_count; ++i) {
    const Capsule& c = capsules[static_cast<size_t>(i)];
    const float dx = c.bx - c.ax, dy = c.by - c.ay;
    const float len2 = dx * dx + dy * dy;
    float t = len2 > 0 ? ((x - c.ax) * dx + (y - c.ay) * dy) / len2 : 0.f;
    t = std::clamp(t, 0.f, 1.f);
    const float ex = x - (c.ax + t * dx), ey = y - (c.ay + t * dy);
    if (ex * ex + ey * ey <= c.radius * c.radius) return true;
  }
  return false;
}

bool HandRegion::inside_hull(float x, float y) const noexcept { return inside_convex(hull.data(), hull_count, x, y); }

HandRegion make_hand_region(const float* uv, int width, int height, float margin) noexcept {
  HandRegion r;
  constexpr int kPoints = 21;
  for (int k = 0; k < 2 * kPoints; ++k)
    if (!std::isfinite(uv[k]) || std::abs(uv[k]) > 1e6f) return r;
  auto px = [&](int k) { return uv[2 * k]; };
  auto py = [&](int k) { return uv[2 * k + 1]; };
  const float size = std::hypot(px(9) - px(0), py(9) - py(0));  // wrist to middle MCP
  if (!(size >= 8.f)) return r;
  // Fingers: capsules along the bones, as wide as a finger is for that palm.
  const float finger_r = 0.16f * size, thumb_r = 0.19f * size;
  static constexpr int kBones[][2] = {{1, 2}, {2, 3}, {3, 4}, {5, 6}, {6, 7}, {7, 8}, {9, 10}, {10, 11}, {11, 12},
                                      {13, 14}, {14, 15}, {15, 16}, {17, 18}, {18, 19}, {19, 20}, {0, 1}};
  for (const auto& b : kBones) {
    HandRegion::Capsule& c = r.capsules[static_cast<size_t>(r.capsule_count++)];
    c = {px(b[0]), py(b[0]), px(b[1]), py(b[1]), b[0] < 5 && b[1] < 5 ? thumb_r : finger_r};
  }
  // Palm: wrist, thumb CMC, the four MCPs (a convex hull of them).
  {
    std::array<float, 42> pts{};
    const int ids[] = {0, 1, 2, 5, 9, 13, 17};
    int n = 0;
    for (const int k : ids) pts[2 * n] = px(k), pts[2 * n + 1] = py(k), ++n;
    r.palm_count = convex_hull(pts, n, r.palm.data());
  }
  // Hull of all 21, grown about its centre by a gap of a finger's width:
  // outside it is background for sure.
  {
    std::array<float, 42> pts{};
    for (int k = 0; k < kPoints; ++k) pts[2 * k] = px(k), pts[2 * k + 1] = py(k);
    r.hull_count = convex_hull(pts, kPoints, r.hull.data());
    float cx = 0, cy = 0;
    for (int i = 0; i < r.hull_count; ++i) cx += r.hull[2 * i], cy += r.hull[2 * i + 1];
    cx /= static_cast<float>(std::max(1, r.hull_count));
    cy /= static_cast<float>(std::max(1, r.hull_count));
    const float gap = 0.3f * size;
    float x0 = 1e9f, y0 = 1e9f, x1 = -1e9f, y1 = -1e9f;
    for (int i = 0; i < r.hull_count; ++i) {
      float& x = r.hull[2 * i];
      float& y = r.hull[2 * i + 1];
      const float dx = x - cx, dy = y - cy, d = std::hypot(dx, dy);
      if (d > 0) x += gap * dx / d, y += gap * dy / d;
      x0 = std::min(x0, x), y0 = std::min(y0, y), x1 = std::max(x1, x), y1 = std::max(y1, y);
    }
    const float grow = margin * size;
    auto px_in = [](float v, int hi) { return std::clamp(floor_saturated(v), 0, hi); };
    r.box = {px_in(x0 - grow, width - 1), px_in(y0 - grow, height - 1), px_in(x1 + grow, width - 1),
             px_in(y1 + grow, height - 1)};
  }
  r.wrist_x = px(0);
  r.wrist_y = py(0);
  r.axis_x = (px(9) - px(0)) / size;
  r.axis_y = (py(9) - py(0)) / size;
  r.wrist_margin = 0.1f * size;
  r.valid = !r.box.empty();
  return r;
}

int HandColourModel::bin_of(uint8_t r, uint8_t g, uint8_t b, int min_luma, int max_luma) noexcept {
  const int R = r, G = g, B = b;
  const int y = (77 * R + 150 * G + 29 * B) >> 8;
  if (y < min_luma || y > max_luma) return kBins - 1;
  // Arithmetic shifts of possibly negative sums: floor division by 256.
  const int cr = std::clamp(128 + ((128 * R - 107 * G - 21 * B) >> 8), 0, 255);
  const int cb = std::clamp(128 + ((-43 * R - 85 * G + 128 * B) >> 8), 0, 255);
  return (cr >> 3) * kChromaBins + (cb >> 3);
}

void HandColourModel::reset() noexcept {
  hand_.fill(0.f);
  ring_.fill(0.f);
  frames_ = 0;
  rebuild_table();
}

bool HandColourModel::learn(const RgbView& rgb, const HandRegion& region) noexcept {
  if (!region.valid || rgb.empty()) return false;
  frame_hand_.fill(0);
  frame_ring_.fill(0);
  uint64_t n_hand = 0, n_ring = 0;
  const int step = std::max(1, params_.sample_step);
  const PixelBox& b = region.box;
  for (int y = std::max(0, b.y0); y <= std::min(rgb.height - 1, b.y1); y += step) {
    const uint8_t* row = rgb.row(y);
    for (int x = std::max(0, b.x0); x <= std::min(rgb.width - 1, b.x1); x += step) {
      const float fx = static_cast<float>(x), fy = static_cast<float>(y);
      const uint8_t* p = row + 3 * static_cast<std::ptrdiff_t>(x);
      // Beyond the wrist lies the forearm, hand-coloured and no hand: neither.
      if (region.beyond_wrist(fx, fy)) continue;
      if (region.inside_hand(fx, fy)) {
        ++frame_hand_[static_cast<size_t>(bin_of(p[0], p[1], p[2], params_.min_luma, params_.max_luma))];
        ++n_hand;
      } else if (!region.inside_hull(fx, fy)) {
        ++frame_ring_[static_cast<size_t>(bin_of(p[0], p[1], p[2], params_.min_luma, params_.max_luma))];
        ++n_ring;
      }
    }
  }
  if (n_hand < static_cast<uint64_t>(params_.min_samples) || n_ring < static_cast<uint64_t>(params_.min_samples))
    return false;
  const float a = frames_ == 0 ? 1.f : std::clamp(params_.learn_rate, 0.f, 1.f);
  const float ih = 1.f / static_cast<float>(n_hand), ir = 1.f / static_cast<float>(n_ring);
  for (int k = 0; k < kBins; ++k) {
    const auto i = static_cast<size_t>(k);
    hand_[i] = (1.f - a) * hand_[i] + a * static_cast<float>(frame_hand_[i]) * ih;
    ring_[i] = (1.f - a) * ring_[i] + a * static_cast<float>(frame_ring_[i]) * ir;
  }
  ++frames_;
  rebuild_table();
  return true;
}

void HandColourModel::rebuild_table() noexcept {
  const float prior = std::clamp(params_.prior, 0.01f, 0.99f);
  // Laplace smoothing: one pseudo-sample in 4096 spread over every bin.
  const float eps = 1.f / (4096.f * kBins);
  for (int k = 0; k < kBins; ++k) {
    const auto i = static_cast<size_t>(k);
    const float h = prior * (hand_[i] + eps), g = (1.f - prior) * (ring_[i] + eps);
    lut_[i] = static_cast<uint8_t>(std::lround(255.f * h / (h + g)));
  }
}

void HandColourModel::probability(const RgbView& rgb, const PixelBox& box, uint8_t* out,
                                  int out_stride) const noexcept {
  if (rgb.empty() || box.empty()) return;
  const int x0 = std::max(0, box.x0), x1 = std::min(rgb.width - 1, box.x1);
  const int y0 = std::max(0, box.y0), y1 = std::min(rgb.height - 1, box.y1);
  for (int y = y0; y <= y1; ++y) {
    const uint8_t* p = rgb.row(y) + 3 * static_cast<std::ptrdiff_t>(x0);
    uint8_t* o = out + static_cast<std::ptrdiff_t>(y) * out_stride;
    for (int x = x0; x <= x1; ++x, p += 3)
      o[x] = lut_[static_cast<size_t>(bin_of(p[0], p[1], p[2], params_.min_luma, params_.max_luma))];
  }
}

}  // namespace handcap::kernels
