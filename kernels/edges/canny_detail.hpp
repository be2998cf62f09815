// Internal to kernels/edges: the parts of Canny shared by canny_scalar and
// canny_simd (which differ only in how pass 1 finds the candidates above `low`).
#pragma once

#include <algorithm>
#include <cstddef>
#include <cstdint>
#include <cstdlib>

#include "kernels/edges/edge_kernels.hpp"

namespace handcap::kernels::canny_detail {

inline constexpr uint8_t kWeak = 1, kEdge = 255;
inline constexpr int kTan22Q15 = 13573;  // tan(22.5 deg) * 2^15

inline void grow(PixelBox& box, int x, int y) noexcept {
  if (box.empty()) {
    box = {x, y, x, y};
    return;
  }
  box.x0 = std::min(box.x0, x);
  box.x1 = std::max(box.x1, x);
  box.y0 = std::min(box.y0, y);
  box.y1 = std::max(box.y1, y);
}

// Edge growth state: the stack of edge pixels whose neighbours are unexamined.
struct Tracker {
  Tracker(uint8_t* edge_plane, std::ptrdiff_t plane_stride, int32_t* stack_storage) noexcept
      : edge(edge_plane), stride(plane_stride), stack(stack_storage), inv_stride(1.0 / static_cast<double>(plane_stride)) {}
  uint8_t* edge;
  std::ptrdiff_t stride;
  int32_t* stack;
  double inv_stride;  // y = p / stride without an integer division per edge pixel
  std::size_t top = 0;
  CannyResult result;
  void mark(std::ptrdiff_t p) noexcept {
    edge[p] = kEdge;
    stack[top++] = static_cast<int32_t>(p);
    ++result.count;
    auto y = static_cast<std::ptrdiff_t>(static_cast<double>(p) * inv_stride);
    if (y * stride > p) --y;  // correct the rounding of the reciprocal
    if ((y + 1) * stride <= p) ++y;
    grow(result.edge_box, static_cast<int>(p - y * stride), static_cast<int>(y));
  }
};

// Pass 1 for one candidate p (magnitude mv > low, not on the box's outer
// ring): non-maximum suppression along the quantised gradient direction.
inline void classify(const int16_t* gx, const int16_t* gy, const uint16_t* m, std::ptrdiff_t p, int high,
                     Tracker& t) noexcept {
  const std::ptrdiff_t stride = t.stride;
  const int mv = m[p];
  const int sx = gx[p], sy = gy[p];
  const int ax = std::abs(sx), ay = std::abs(sy);
  const int tg22x = ax * kTan22Q15;
  const int y15 = ay << 15;
  bool maximum;
  if (y15 < tg22x) {  // gradient within 22.5 deg of horizontal
    maximum = mv > m[p - 1] && mv >= m[p + 1];
  } else if (y15 > tg22x + (ax << 16)) {  // within 22.5 deg of vertical
    maximum = mv > m[p - stride] && mv >= m[p + stride];
  } else {  // diagonal: down-right when gx and gy share a sign
    const std::ptrdiff_t s = (sx ^ sy) < 0 ? -1 : 1;
    maximum = mv > m[p - stride - s] && mv >= m[p + stride + s];
  }
  if (!maximum)
    t.edge[p] = 0;
  else if (mv > high)
    t.mark(p);
  else
    t.edge[p] = kWeak;
}

// Passes 2 and 3: 8-connected growth from the strong edges through weak
// maxima, then weak maxima not reached are cleared.
inline CannyResult finish(const PixelBox& box, Tracker& t) noexcept {
  const std::ptrdiff_t s = t.stride;
  const std::ptrdiff_t offsets[8] = {-s - 1, -s, -s + 1, -1, 1, s - 1, s, s + 1};
  while (t.top > 0) {
    const std::ptrdiff_t p = t.stack[--t.top];
    for (const std::ptrdiff_t o : offsets)
      if (t.edge[p + o] == kWeak) t.mark(p + o);
  }
  // Locals: byte stores could alias `box` and `t` and block vectorisation.
  const int x0 = box.x0 + 1, x1 = box.x1, y0 = box.y0 + 1, y1 = box.y1;
  uint8_t* const plane = t.edge;
  for (int y = y0; y < y1; ++y) {
    uint8_t* e = plane + static_cast<std::ptrdiff_t>(y) * s;
    for (int x = x0; x < x1; ++x) e[x] = e[x] == kEdge ? kEdge : 0;
  }
  return t.result;
}

}  // namespace handcap::kernels::canny_detail
