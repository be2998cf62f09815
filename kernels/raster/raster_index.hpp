// Pixel indices of raster coordinates, defined for every float: a coordinate
// far off the raster (a huge pose, an infinity) or a NaN is clamped before it
// is converted, so no input can produce an index outside [0, hi] or an
// undefined float-to-int conversion.
#pragma once

#include <cmath>

namespace handcap::kernels {

// (int) clamp(ceil(x), 0, hi) for hi a whole number below 2^24, without
// ceil (a dozen instructions on the baseline x86-64, which has no roundss):
// clamping first does not change the result (ceil is monotone and keeps
// whole numbers), and on [0, hi] truncation is floor, exact in float. A NaN
// gives 0.
inline int ceil_in_range(float x, float hi) noexcept {
  const float v = x > 0.f ? (x < hi ? x : hi) : 0.f;
  const int t = static_cast<int>(v);
  return t + (static_cast<float>(t) < v ? 1 : 0);
}

// The same value through std::ceil (the reference rasterisers' rule).
inline int ceil_clamped(float x, float hi) noexcept {
  const float v = x > 0.f ? (x < hi ? x : hi) : 0.f;
  return static_cast<int>(std::ceil(v));
}

// (int) floor(v) for v in [-2^30, 2^30]; v beyond saturates to that range,
// NaN gives -2^30 (outside every raster, so a lookup of it finds nothing).
inline int floor_saturated(double v) noexcept {
  constexpr double kLimit = 1073741824.0;  // 2^30
  const double c = v > -kLimit ? (v < kLimit ? v : kLimit) : -kLimit;
  const int t = static_cast<int>(c);
  return t - (static_cast<double>(t) > c ? 1 : 0);
}

// std::lround(v) as an int for v in [-2^30, 2^30]; v beyond saturates to
// that range, NaN gives -2^30.
inline int round_saturated(double v) noexcept {
  constexpr double kLimit = 1073741824.0;  // 2^30
  return static_cast<int>(std::lround(v > -kLimit ? (v < kLimit ? v : kLimit) : -kLimit));
}

}  // namespace handcap::kernels
