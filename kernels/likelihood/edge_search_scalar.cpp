#include <algorithm>
#include <cmath>

#include "kernels/likelihood/edge_search.hpp"

namespace handcap::kernels {

void PaddedEdgeMapBuffer::allocate(int width, int height, int pad) {
  width_ = width;
  height_ = height;
  pad_ = pad;
  stride_ = width + 2 * pad;
  data_.assign(static_cast<std::size_t>(stride_) * static_cast<std::size_t>(height + 2 * pad), 0.f);
}

void PaddedEdgeMapBuffer::clear_box(int x0, int y0, int x1, int y1) noexcept {
  x0 = std::max(0, x0);
  y0 = std::max(0, y0);
  x1 = std::min(width_ - 1, x1);
  y1 = std::min(height_ - 1, y1);
  for (int y = y0; y <= y1; ++y) std::fill(row(y) + x0, row(y) + x1 + 1, 0.f);
}

void EdgeSearchPoints::reserve(int capacity) {
  const int padded = (capacity + kEdgeSearchLanePadding - 1) / kEdgeSearchLanePadding * kEdgeSearchLanePadding;
  for (auto* v : {&x, &y, &nx, &ny}) v->assign(static_cast<std::size_t>(padded), 0);
  visible.assign(static_cast<std::size_t>(padded), 0.f);
  count = 0;
}

void EdgeSearchPoints::finish() noexcept {
  const int end = std::min(padded_count(), capacity());
  for (int i = count; i < end; ++i) {
    x[i] = y[i] = nx[i] = ny[i] = 0;
    visible[i] = 0.f;
  }
}

void edge_search_tap_weights(const EdgeSearchParams& params, float* weights) {
  const int L = std::clamp(params.half_length, 0, kEdgeSearchMaxHalfLength);
  const double s2 = 2.0 * static_cast<double>(params.sigma_e) * params.sigma_e;
  for (int d = -L; d <= L; ++d) weights[d + L] = static_cast<float>(std::exp(-(d * d) / s2));
}

void edge_search_sums_scalar(const PaddedEdgeMap& map, const EdgeSearchPoints& points, const float* tap_weights,
                             int half_length, float* sums) noexcept {
  const int n = points.padded_count();
  const int32_t half = kFixedOne / 2;
  for (int i = 0; i < n; ++i) {
    float acc = 0.f;
    for (int d = -half_length; d <= half_length; ++d) {
      // Nearest pixel of p + d n, in integers: floor((X + 1/2)), X in 24.8.
      const int32_t xi = (points.x[i] + d * points.nx[i] + half) >> kFixedShift;
      const int32_t yi = (points.y[i] + d * points.ny[i] + half) >> kFixedShift;
      const float e = map.data[(yi + map.pad) * map.stride + (xi + map.pad)];
      acc = acc + tap_weights[d + half_length] * e;
    }
    sums[i] = acc;
  }
}

float edge_log_likelihood_scalar(const PaddedEdgeMap& map, const EdgeSearchPoints& points, const float* tap_weights,
                                 int half_length, float clutter_gain, float* per_point) noexcept {
  const int n = points.padded_count();
  const int32_t half = kFixedOne / 2;
  float total = 0.f;
  for (int i = 0; i < n; ++i) {
    float acc = 0.f;
    for (int d = -half_length; d <= half_length; ++d) {
      const int32_t xi = (points.x[i] + d * points.nx[i] + half) >> kFixedShift;
      const int32_t yi = (points.y[i] + d * points.ny[i] + half) >> kFixedShift;
      acc = acc + tap_weights[d + half_length] * map.data[(yi + map.pad) * map.stride + (xi + map.pad)];
    }
    const float lp = points.visible[i] * std::log(1.0f + clutter_gain * acc);
    if (per_point) per_point[i] = lp;
    total += lp;
  }
  return total;
}

}  // namespace handcap::kernels
