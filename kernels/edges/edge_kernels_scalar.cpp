// Scalar references of the edge-stage kernels (edge_kernels.hpp).
#include <algorithm>
#include <cmath>
#include <cstdlib>
#include <cstring>

#include "kernels/edges/canny_detail.hpp"
#include "kernels/edges/edge_kernels.hpp"

namespace handcap::kernels {

void EdgeScratch::allocate(int frame_width, int frame_height) {
  width = std::max(0, frame_width);
  height = std::max(0, frame_height);
  row_stride = static_cast<std::ptrdiff_t>(width) + 2 * kPad;
  const auto row = static_cast<std::size_t>(row_stride);
  for (auto& r : row_u8) r.assign(row, 0);
  for (auto& r : row_u16) r.assign(row, 0);
  for (auto& r : row_i16) r.assign(row, 0);
  row_f32.assign(row, 0.f);
  row_i32.assign(row, 0);
  plane_u16.assign(row * static_cast<std::size_t>(height), 0);
  plane_i16.assign(row * static_cast<std::size_t>(height), 0);
  stack.assign(static_cast<std::size_t>(width) * static_cast<std::size_t>(height), 0);
}

using canny_detail::grow;

SilhouetteResult silhouette_scalar(const uint8_t* image, std::ptrdiff_t image_stride, int width, int height,
                                   uint8_t background, uint8_t threshold, uint8_t* silhouette,
                                   std::ptrdiff_t silhouette_stride, EdgeScratch& /*scratch*/) noexcept {
  auto foreground = [&](int x, int y) -> int {
    if (x < 0 || y < 0 || x >= width || y >= height) return 0;
    const int v = image[static_cast<std::ptrdiff_t>(y) * image_stride + x];
    return std::abs(v - static_cast<int>(background)) > static_cast<int>(threshold) ? 1 : 0;
  };
  SilhouetteResult result;
  for (int y = 0; y < height; ++y) {
    uint8_t* out = silhouette + static_cast<std::ptrdiff_t>(y) * silhouette_stride;
    for (int x = 0; x < width; ++x) {
      int votes = 0;
      for (int dy = -1; dy <= 1; ++dy)
        for (int dx = -1; dx <= 1; ++dx) votes += foreground(x + dx, y + dy);
      const bool on = votes >= 5;
      out[x] = on ? 255 : 0;
      if (on) {
        ++result.area;
        grow(result.box, x, y);
      }
    }
  }
  return result;
}

void gaussian5_scalar(const uint8_t* src, std::ptrdiff_t src_stride, uint8_t* dst, std::ptrdiff_t dst_stride,
                      const PixelBox& box, EdgeScratch& scratch) noexcept {
  const int w = box.x1 - box.x0 + 1;
  uint16_t* t = scratch.row_u16[0].data() + EdgeScratch::kPad;  // vertical sums, t[-2..w+1] valid
  for (int y = box.y0; y <= box.y1; ++y) {
    const uint8_t* r[5];
    for (int i = 0; i < 5; ++i) {
      const int yy = std::clamp(y + i - 2, box.y0, box.y1);
      r[i] = src + static_cast<std::ptrdiff_t>(yy) * src_stride + box.x0;
    }
    for (int i = 0; i < w; ++i)
      t[i] = static_cast<uint16_t>(r[0][i] + 4 * r[1][i] + 6 * r[2][i] + 4 * r[3][i] + r[4][i]);
    t[-2] = t[-1] = t[0];
    t[w] = t[w + 1] = t[w - 1];
    uint8_t* out = dst + static_cast<std::ptrdiff_t>(y) * dst_stride + box.x0;
    for (int i = 0; i < w; ++i) {
      const unsigned s = t[i - 2] + 4u * t[i - 1] + 6u * t[i] + 4u * t[i + 1] + t[i + 2];
      out[i] = static_cast<uint8_t>((s + 128u) >> 8);
    }
  }
}

void sobel3_scalar(const uint8_t* src, std::ptrdiff_t src_stride, int16_t* gx, int16_t* gy, uint16_t* magnitude,
                   std::ptrdiff_t stride, const PixelBox& box, EdgeScratch& scratch) noexcept {
  const int w = box.x1 - box.x0 + 1;
  int16_t* vsum = scratch.row_i16[0].data() + EdgeScratch::kPad;   // [1 2 1] down the column
  int16_t* vdiff = scratch.row_i16[1].data() + EdgeScratch::kPad;  // below - above
  for (int y = box.y0; y <= box.y1; ++y) {
    const uint8_t* a = src + static_cast<std::ptrdiff_t>(std::max(y - 1, box.y0)) * src_stride + box.x0;
    const uint8_t* b = src + static_cast<std::ptrdiff_t>(y) * src_stride + box.x0;
    const uint8_t* c = src + static_cast<std::ptrdiff_t>(std::min(y + 1, box.y1)) * src_stride + box.x0;
    for (int i = 0; i < w; ++i) {
      vsum[i] = static_cast<int16_t>(a[i] + 2 * b[i] + c[i]);
      vdiff[i] = static_cast<int16_t>(c[i] - a[i]);
    }
    vsum[-1] = vsum[0];
    vsum[w] = vsum[w - 1];
    vdiff[-1] = vdiff[0];
    vdiff[w] = vdiff[w - 1];
    const std::ptrdiff_t row = static_cast<std::ptrdiff_t>(y) * stride + box.x0;
    for (int i = 0; i < w; ++i) {
      const int sx = vsum[i + 1] - vsum[i - 1];
      const int sy = vdiff[i - 1] + 2 * vdiff[i] + vdiff[i + 1];
      gx[row + i] = static_cast<int16_t>(sx);
      gy[row + i] = static_cast<int16_t>(sy);
      magnitude[row + i] = static_cast<uint16_t>(std::abs(sx) + std::abs(sy));
    }
  }
}

CannyResult canny_scalar(const int16_t* gx, const int16_t* gy, const uint16_t* magnitude, std::ptrdiff_t stride,
                         const PixelBox& box, int low, int high, uint8_t* edge, EdgeScratch& scratch) noexcept {
  canny_detail::Tracker t(edge, stride, scratch.stack.data());
  // Pass 1: non-maximum suppression; strong maxima become edges at once.
  for (int y = box.y0; y <= box.y1; ++y) {
    const std::ptrdiff_t row = static_cast<std::ptrdiff_t>(y) * stride;
    uint8_t* e = edge + row;
    if (y == box.y0 || y == box.y1) {
      std::memset(e + box.x0, 0, static_cast<std::size_t>(box.x1 - box.x0 + 1));
      continue;
    }
    e[box.x0] = 0;
    e[box.x1] = 0;
    for (int x = box.x0 + 1; x < box.x1; ++x) {
      if (magnitude[row + x] <= low)
        e[x] = 0;
      else
        canny_detail::classify(gx, gy, magnitude, row + x, high, t);
    }
  }
  return canny_detail::finish(box, t);
}

void distance_transform_scalar(const uint8_t* edge, std::ptrdiff_t stride, const PixelBox& box, float max_distance,
                               float* distance, int32_t* nearest, EdgeScratch& scratch) noexcept {
  const int cap = std::clamp(static_cast<int>(std::floor(max_distance)), 1, kMaxDistanceCap);
  const int cap_sq = static_cast<int>(std::floor(static_cast<double>(max_distance) * max_distance));
  const int far = cap + 1;  // column offset meaning "no edge within the cap"
  const int w = box.x1 - box.x0 + 1, h = box.y1 - box.y0 + 1;
  const std::ptrdiff_t S = scratch.row_stride;
  constexpr int P = EdgeScratch::kPad;

  // Column pass: signed offset to the nearest edge of the column (ties: above).
  for (int r = 0; r < h; ++r) {
    const uint8_t* e = edge + static_cast<std::ptrdiff_t>(box.y0 + r) * stride + box.x0;
    int16_t* up = scratch.plane_i16.data() + r * S + P;
    const int16_t* up_prev = r > 0 ? up - S : up;  // unused in the first row
    for (int i = 0; i < w; ++i)
      up[i] = static_cast<int16_t>(e[i] ? 0 : (r == 0 ? far : std::min(up_prev[i] + 1, far)));
  }
  int16_t* down = scratch.row_i16[0].data() + P;
  for (int r = h - 1; r >= 0; --r) {
    const uint8_t* e = edge + static_cast<std::ptrdiff_t>(box.y0 + r) * stride + box.x0;
    int16_t* sdy = scratch.plane_i16.data() + r * S + P;
    uint16_t* sq = scratch.plane_u16.data() + r * S + P;
    for (int i = 0; i < w; ++i) {
      const int d = e[i] ? 0 : (r == h - 1 ? far : std::min(down[i] + 1, far));
      down[i] = static_cast<int16_t>(d);
      const int u = sdy[i];
      const int dy = u <= d ? u : d;
      sdy[i] = static_cast<int16_t>(u <= d ? -u : d);
      sq[i] = static_cast<uint16_t>(dy * dy);
    }
    // Beyond the box: no edge.
    std::fill(sq - cap, sq, static_cast<uint16_t>(far * far));
    std::fill(sq + w, sq + w + cap, static_cast<uint16_t>(far * far));
  }
  // Row pass: minimise dy(x')^2 + (x - x')^2 over the capped window.
  for (int r = 0; r < h; ++r) {
    const uint16_t* sq = scratch.plane_u16.data() + r * S + P;
    const int16_t* sdy = scratch.plane_i16.data() + r * S + P;
    const int y = box.y0 + r;
    float* dist = distance + static_cast<std::ptrdiff_t>(y) * stride + box.x0;
    int32_t* near = nearest + static_cast<std::ptrdiff_t>(y) * stride + box.x0;
    for (int i = 0; i < w; ++i) {
      int best = sq[i], best_k = 0, best_dy = sdy[i];
      for (int kk = 1; kk <= cap && best > kk * kk; ++kk) {
        for (const int k : {-kk, kk}) {
          const int v = sq[i + k] + kk * kk;
          if (v < best) {
            best = v;
            best_k = k;
            best_dy = sdy[i + k];
          }
        }
      }
      if (best <= cap_sq) {
        dist[i] = std::sqrt(static_cast<float>(best));
        near[i] = static_cast<int32_t>((y + best_dy) * stride + box.x0 + i + best_k);
      } else {
        dist[i] = max_distance;
        near[i] = -1;
      }
    }
  }
}

}  // namespace handcap::kernels
