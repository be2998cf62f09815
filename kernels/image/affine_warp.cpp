#include "kernels/image/affine_warp.hpp"

#include <algorithm>
#include <cmath>
#include <cstring>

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
  // Far outside the image every tap is the border: bound the coordinates
  // before the float-to-int casts (the image is at most 8192 px a side).
  constexpr double kFar = 1e5;
  for (int j = 0; j < h; ++j) {
    uint8_t* out = dst + j * dst_stride;
    for (int i = 0; i < w; ++i, out += 3) {
      const double x = std::clamp(m[0] * i + m[1] * j + m[2], -kFar, kFar);
      const double y = std::clamp(m[3] * i + m[4] * j + m[5], -kFar, kFar);
      const double fx = std::floor(x), fy = std::floor(y);
      const int x0 = static_cast<int>(fx), y0 = static_cast<int>(fy);
      const double ax = x - fx, ay = y - fy;
      const double wt[4] = {(1 - ax) * (1 - ay), ax * (1 - ay), (1 - ax) * ay, ax * ay};
      const int xs[4] = {x0, x0 + 1, x0, x0 + 1}, ys[4] = {y0, y0, y0 + 1, y0 + 1};
      double acc[3] = {0, 0, 0};
      for (int t = 0; t < 4; ++t) {
        int xt = xs[t], yt = ys[t];
        if (xt < 0 || xt >= sw || yt < 0 || yt >= sh) {
          if (border == WarpBorder::kZero) continue;
          xt = std::clamp(xt, 0, sw - 1);
          yt = std::clamp(yt, 0, sh - 1);
        }
        const uint8_t* p = src.row(yt) + 3 * static_cast<std::ptrdiff_t>(xt);
        acc[0] += wt[t] * p[0];
        acc[1] += wt[t] * p[1];
        acc[2] += wt[t] * p[2];
      }
      for (int c = 0; c < 3; ++c) out[c] = static_cast<uint8_t>(std::min(255.0, std::floor(acc[c] + 0.5)));
    }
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
