#include "kernels/image/affine_warp.hpp"

#include <algorithm>
#include <cmath>
#include <cstring>

#include "kernels/raster/raster_index.hpp"

namespace handcap::kernels {

void warp_affine_rgb(const RgbView& src, const double m[6], uint8_t* dst, int w, int h, std::ptrdiff_t dst_stride,
                     WarpBorder border) noexcept {
  bool finite = !src.empty();
  for (int k = 0; k < 6; ++k) finite = finite && std::isfinite(m[k]);
  if (!finite) {
    for (int j = 0; j < h; ++j) std::memset(dst + j * dst_stride, 0, static_cast<size_t>(w) * 3);
    return;
  }
  const int sw = src.width, sh = src.height;
  // Positions in 1/1024 px, weights in 1/1024: products fit 32 bits
  // (255 * 2^20).
  constexpr double kFar = 1e5;
  constexpr int kBits = 10, kOne = 1 << kBits, kMask = kOne - 1;
  // Bilinear sample at (xq, yq) in 1/1024 px.
  auto sample = [&](int xq, int yq, uint8_t* out) {
    const int x0 = xq >> kBits, y0 = yq >> kBits;  // floor (arithmetic shift)
    const int ax = xq & kMask, ay = yq & kMask;
    if (x0 >= 0 && y0 >= 0 && x0 < sw - 1 && y0 < sh - 1) {
      // All four taps inside: the common case.
      const uint8_t* p = src.row(y0) + 3 * static_cast<std::ptrdiff_t>(x0);
      const uint8_t* q = p + src.stride;
      for (int c = 0; c < 3; ++c) {
        const int top = p[c] * (kOne - ax) + p[c + 3] * ax;
        const int bottom = q[c] * (kOne - ax) + q[c + 3] * ax;
        out[c] = static_cast<uint8_t>((top * (kOne - ay) + bottom * ay + (1 << (2 * kBits - 1))) >> (2 * kBits));
      }
      return;
    }
    const int wt[4] = {(kOne - ax) * (kOne - ay), ax * (kOne - ay), (kOne - ax) * ay, ax * ay};
    const int xs[4] = {x0, x0 + 1, x0, x0 + 1}, ys[4] = {y0, y0, y0 + 1, y0 + 1};
    int acc[3] = {0, 0, 0};
    for (int t = 0; t < 4; ++t) {
      int xt = xs[t], yt = ys[t];
      if (xt < 0 || xt >= sw || yt < 0 || yt >= sh) {
        if (border == WarpBorder::kZero) continue;
        xt = std::clamp(xt, 0, sw - 1);
        yt = std::clamp(yt, 0, sh - 1);
      }
      const uint8_t* p = src.row(yt) + 3 * static_cast<std::ptrdiff_t>(xt);
      for (int c = 0; c < 3; ++c) acc[c] += wt[t] * p[c];
    }
    for (int c = 0; c < 3; ++c) out[c] = static_cast<uint8_t>((acc[c] + (1 << (2 * kBits - 1))) >> (2 * kBits));
  };
  // When the whole destination maps within kFar of the image (any sensible
  // crop), positions step along a row in 1/65536 px (drift under 0.01 px over
  // 1000 px); else each is computed and bounded on its own.
  bool near = true;
  for (const double ci : {0.0, static_cast<double>(w)})
    for (const double cj : {0.0, static_cast<double>(h)})
      near = near && std::abs(m[0] * ci + m[1] * cj + m[2]) < kFar && std::abs(m[3] * ci + m[4] * cj + m[5]) < kFar;
  constexpr double k16 = 65536.0;
  for (int j = 0; j < h; ++j) {
    uint8_t* out = dst + j * dst_stride;
    if (near) {
      int64_t xq = std::llround((m[1] * j + m[2]) * k16), yq = std::llround((m[4] * j + m[5]) * k16);
      const int64_t dx = std::llround(m[0] * k16), dy = std::llround(m[3] * k16);
      for (int i = 0; i < w; ++i, out += 3, xq += dx, yq += dy)
        sample(static_cast<int>((xq + 32) >> 6), static_cast<int>((yq + 32) >> 6), out);
      continue;
    }
    // Saturated at 2^30 / 1024 px: far beyond the image, every tap the border.
    for (int i = 0; i < w; ++i, out += 3)
      sample(floor_saturated((m[0] * i + m[1] * j + m[2]) * kOne + 0.5),
             floor_saturated((m[3] * i + m[4] * j + m[5]) * kOne + 0.5), out);
  }
}

bool invert_affine(const double a[6], double inv[6]) noexcept {
  const double det = a[0] * a[4] - a[1] * a[3];
  if (!(std::abs(det) > 1e-12) || !std::isfinite(det)) return false;
  inv[0] = a[4] / det;
  inv[1] = -a[1] / det;
  inv[3] = -a[3] / det;
  inv[4] = a[0] / det;
  inv[2] = -(inv[0] * a[2] + inv[1] * a[5]);
  inv[5] = -(inv[3] * a[2] + inv[4] * a[5]);
  return true;
}

}  // namespace handcap::kernels
