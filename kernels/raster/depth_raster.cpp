#include "kernels/raster/depth_raster.hpp"

#include <algorithm>
#include <cmath>
#include <limits>

#include "kernels/raster/raster_index.hpp"

namespace handcap::kernels {

namespace {
constexpr float kFar = std::numeric_limits<float>::infinity();
}

void DepthRaster::configure(int width, int height, bool with_values) {
  width_ = std::max(0, width);
  height_ = std::max(0, height);
  const size_t n = static_cast<size_t>(width_) * static_cast<size_t>(height_);
  labels_.assign(n, 0);
  depth_.assign(n, kFar);
  values_.assign(with_values ? n : 0, 0.f);
  crossings_.assign(kMaxRasterVertices, 0.f);
  touched_ = PixelBox{};
}

void DepthRaster::clear() noexcept {
  if (touched_.empty()) return;
  const bool with_values = !values_.empty();
  for (int y = touched_.y0; y <= touched_.y1; ++y) {
    const size_t row = static_cast<size_t>(y) * width_;
    std::fill(labels_.begin() + row + touched_.x0, labels_.begin() + row + touched_.x1 + 1, uint8_t{0});
    std::fill(depth_.begin() + row + touched_.x0, depth_.begin() + row + touched_.x1 + 1, kFar);
    if (with_values)
      std::fill(values_.begin() + row + touched_.x0, values_.begin() + row + touched_.x1 + 1, 0.f);
  }
  touched_ = PixelBox{};
}

void DepthRaster::draw(const RasterPolygon& p) noexcept {
  if (p.n < 3 || p.n > kMaxRasterVertices || width_ == 0 || height_ == 0) return;
  float ymin = p.y[0], ymax = p.y[0];
  for (int i = 1; i < p.n; ++i) {
    ymin = std::min(ymin, p.y[i]);
    ymax = std::max(ymax, p.y[i]);
  }
  if (!(ymin == ymin) || !(ymax == ymax)) return;  // NaN vertices: nothing to draw
  const float hmax = static_cast<float>(height_), wmax = static_cast<float>(width_);
  const int row0 = ceil_clamped(ymin, hmax);
  const int row1 = ceil_clamped(ymax, hmax) - 1;
  const bool with_values = !values_.empty();
  float* xs = crossings_.data();
  for (int y = row0; y <= row1; ++y) {
    const float fy = static_cast<float>(y);
    int m = 0;
    for (int i = 0, j = p.n - 1; i < p.n; j = i++) {
      const float y0 = p.y[j], y1 = p.y[i];
      if ((y0 <= fy) != (y1 <= fy)) {
        const float t = (fy - y0) / (y1 - y0);
        xs[m++] = p.x[j] + t * (p.x[i] - p.x[j]);
      }
    }
    std::sort(xs, xs + m);  // m is small (2 for convex polygons)
    const size_t row = static_cast<size_t>(y) * width_;
    for (int k = 0; k + 1 < m; k += 2) {
      const int xa = ceil_clamped(xs[k], wmax);
      const int xb = ceil_clamped(xs[k + 1], wmax) - 1;
      if (xa > xb) continue;
      float z = p.za * static_cast<float>(xa) + p.zb * fy + p.zc;
      for (int x = xa; x <= xb; ++x, z += p.za) {
        const size_t idx = row + x;
        if (z < depth_[idx]) {
          depth_[idx] = z;
          labels_[idx] = p.label;
          if (with_values) values_[idx] = p.value;
        }
      }
      if (touched_.empty()) {
        touched_ = {xa, y, xb, y};
      } else {
        touched_.x0 = std::min(touched_.x0, xa);
        touched_.x1 = std::max(touched_.x1, xb);
        touched_.y0 = std::min(touched_.y0, y);
        touched_.y1 = std::max(touched_.y1, y);
      }
    }
  }
}

int DepthRaster::labelled_count() const noexcept {
  if (touched_.empty()) return 0;
  int count = 0;
  for (int y = touched_.y0; y <= touched_.y1; ++y) {
    const uint8_t* row = labels_.data() + static_cast<size_t>(y) * width_;
    for (int x = touched_.x0; x <= touched_.x1; ++x) count += row[x] != 0;
  }
  return count;
}

}  // namespace handcap::kernels
