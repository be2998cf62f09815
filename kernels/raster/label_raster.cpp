#include "kernels/raster/label_raster.hpp"

#include <algorithm>
#include <cmath>
#include <cstring>

namespace handcap::kernels {

void LabelRaster::configure(int width, int height) {
  width_ = std::max(0, width);
  height_ = std::max(0, height);
  labels_.assign(static_cast<std::size_t>(width_) * static_cast<std::size_t>(height_), 0);
  crossings_.assign(kMaxRasterVertices, 0.f);
  touched_ = PixelBox{};
}

void LabelRaster::clear() noexcept {
  if (touched_.empty()) return;
  const std::size_t len = static_cast<std::size_t>(touched_.x1 - touched_.x0 + 1);
  for (int y = touched_.y0; y <= touched_.y1; ++y)
    std::memset(labels_.data() + static_cast<std::size_t>(y) * width_ + touched_.x0, 0, len);
  touched_ = PixelBox{};
}

void LabelRaster::fill(const float* px, const float* py, int n, uint8_t label) noexcept {
  if (n < 3 || n > kMaxRasterVertices || width_ == 0) return;
  float ymin = py[0], ymax = py[0];
  for (int i = 1; i < n; ++i) {
    ymin = std::min(ymin, py[i]);
    ymax = std::max(ymax, py[i]);
  }
  if (!(ymin == ymin) || !(ymax == ymax)) return;
  const int row0 = std::max(0, static_cast<int>(std::ceil(ymin)));
  const int row1 = std::min(height_ - 1, static_cast<int>(std::ceil(ymax)) - 1);
  float* xs = crossings_.data();
  for (int y = row0; y <= row1; ++y) {
    const float fy = static_cast<float>(y);
    int m = 0;
    for (int i = 0, j = n - 1; i < n; j = i++) {
      const float y0 = py[j], y1 = py[i];
      if ((y0 <= fy) != (y1 <= fy)) xs[m++] = px[j] + (fy - y0) / (y1 - y0) * (px[i] - px[j]);
    }
    if (m == 2) {
      if (xs[0] > xs[1]) std::swap(xs[0], xs[1]);
    } else {
      std::sort(xs, xs + m);
    }
    uint8_t* row = labels_.data() + static_cast<std::size_t>(y) * width_;
    for (int k = 0; k + 1 < m; k += 2) {
      const int xa = std::max(0, static_cast<int>(std::ceil(xs[k])));
      const int xb = std::min(width_ - 1, static_cast<int>(std::ceil(xs[k + 1])) - 1);
      if (xa > xb) continue;
      std::memset(row + xa, label, static_cast<std::size_t>(xb - xa + 1));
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

void LabelRaster::count(const uint8_t* mask, int& labelled, int& overlap) const noexcept {
  labelled = 0;
  overlap = 0;
  if (touched_.empty()) return;
  for (int y = touched_.y0; y <= touched_.y1; ++y) {
    const std::size_t off = static_cast<std::size_t>(y) * width_;
    const uint8_t* row = labels_.data() + off;
    const uint8_t* m = mask + off;
    int l = 0, o = 0;
    for (int x = touched_.x0; x <= touched_.x1; ++x) {
      const int on = row[x] != 0;
      l += on;
      o += on & (m[x] != 0);
    }
    labelled += l;
    overlap += o;
  }
}

}  // namespace handcap::kernels
