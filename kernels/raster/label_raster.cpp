#include "kernels/raster/label_raster.hpp"

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <cstring>

#include "kernels/raster/raster_index.hpp"

namespace handcap::kernels {

namespace {

// p[0..n) = v, exactly memset(p, v, n), without a library call for the
// short spans of finger patches (a call per row cost the tracker time:
// docs/tuning.md, "Finer refinement steps"; GCC turns a plain byte loop back
// into that call). Up to 32 bytes:
// two possibly overlapping stores of the largest word that fits, so no byte
// outside p[0..n) is written.
inline void set_span(uint8_t* p, std::size_t n, uint8_t v) noexcept {
  const uint64_t w = 0x0101010101010101ull * v;
  if (n > 32) {
    std::memset(p, v, n);
  } else if (n >= 16) {
    const uint64_t q[2] = {w, w};
    std::memcpy(p, q, 16);
    std::memcpy(p + n - 16, q, 16);
  } else if (n >= 8) {
    std::memcpy(p, &w, 8);
    std::memcpy(p + n - 8, &w, 8);
  } else if (n >= 4) {
    const uint32_t d = static_cast<uint32_t>(w);
    std::memcpy(p, &d, 4);
    std::memcpy(p + n - 4, &d, 4);
  } else if (n >= 2) {
    const uint16_t h = static_cast<uint16_t>(w);
    std::memcpy(p, &h, 2);
    std::memcpy(p + n - 2, &h, 2);
  } else if (n == 1) {
    p[0] = v;
  }
}

}  // namespace

void LabelRaster::configure(int width, int height) {
  width_ = std::max(0, width);
  height_ = std::max(0, height);
  labels_.assign(static_cast<std::size_t>(width_) * static_cast<std::size_t>(height_), 0);
  crossings_.assign(kMaxRasterVertices, 0.f);
  row_crossings_.assign(static_cast<std::size_t>(height_) * kMaxRowCrossings, 0.f);
  row_counts_.assign(static_cast<std::size_t>(height_), 0);
  row_rising_.assign(static_cast<std::size_t>(height_), 0.f);
  row_falling_.assign(static_cast<std::size_t>(height_), 0.f);
  row_x0_.assign(static_cast<std::size_t>(height_), width_);
  row_x1_.assign(static_cast<std::size_t>(height_), -1);
  touched_ = PixelBox{};
}

void LabelRaster::clear() noexcept {
  if (touched_.empty()) return;
  for (int y = touched_.y0; y <= touched_.y1; ++y) {
    const std::size_t i = static_cast<std::size_t>(y);
    if (row_x1_[i] >= row_x0_[i])
      set_span(labels_.data() + i * width_ + row_x0_[i], static_cast<std::size_t>(row_x1_[i] - row_x0_[i] + 1), 0);
    row_x0_[i] = width_;
    row_x1_[i] = -1;
  }
  touched_ = PixelBox{};
}

// Same rows, crossings and spans as fill_reference(), computed edge by edge:
// x(fy) = x_j + (fy - y_j) * slope_j with the edge's slope computed once;
// an edge y0 -> y1 crosses the pixel-centre rows fy with (y0 <= fy) != (y1 <= fy),
// i.e. ceil(min) <= fy <= ceil(max) - 1, so each edge visits only its own rows
// instead of every edge being tested on every row. The crossing abscissa is
// the identical expression (kernels are built with -ffp-contract=off), and
// each row's crossings are stored in edge order as the reference finds them,
// so the spans are bit-identical.
void LabelRaster::fill(const float* px, const float* py, int n, uint8_t label) noexcept {
  if (n < 3 || width_ == 0) return;
  if (n > kMaxRowCrossings) {
    fill_reference(px, py, n, label);
    return;
  }
  float ymin = py[0], ymax = py[0];
  for (int i = 0; i < n; ++i) {
    if (!std::isfinite(px[i]) || !std::isfinite(py[i])) return;
    ymin = std::min(ymin, py[i]);
    ymax = std::max(ymax, py[i]);
  }
  // Clamp in float before converting: vertices far off the raster are legal.
  const float hmax = static_cast<float>(height_);
  const int row0 = ceil_in_range(ymin, hmax);
  const int row1 = ceil_in_range(ymax, hmax) - 1;
  if (row0 > row1) return;
  if (is_y_monotone(py, n)) {
    fill_y_monotone(px, py, n, row0, row1, label);
    return;
  }
  uint8_t* counts = row_counts_.data();
  float* xs = row_crossings_.data();
  std::fill(counts + row0, counts + row1 + 1, uint8_t{0});
  for (int i = 0, j = n - 1; i < n; j = i++) {
    const float y0 = py[j], y1 = py[i];
    if (y0 == y1) continue;
    const float lo = std::min(y0, y1), hi = std::max(y0, y1);
    const int a = std::max(row0, ceil_in_range(lo, hmax));
    const int b = std::min(row1, ceil_in_range(hi, hmax) - 1);
    const float slope = (px[i] - px[j]) / (y1 - y0);
    for (int y = a; y <= b; ++y) {
      const float fy = static_cast<float>(y);
      xs[static_cast<std::size_t>(y) * kMaxRowCrossings + counts[y]++] = px[j] + (fy - y0) * slope;
    }
  }
  const float wmax = static_cast<float>(width_);
  PixelBox box;  // what this polygon paints
  for (int y = row0; y <= row1; ++y) {
    const int m = counts[y];
    float* rx = xs + static_cast<std::size_t>(y) * kMaxRowCrossings;
    if (m == 2) {
      if (rx[0] > rx[1]) std::swap(rx[0], rx[1]);
    } else {
      std::sort(rx, rx + m);
    }
    uint8_t* row = labels_.data() + static_cast<std::size_t>(y) * width_;
    for (int k = 0; k + 1 < m; k += 2) {
      const int xa = ceil_in_range(rx[k], wmax);
      const int xb = ceil_in_range(rx[k + 1], wmax) - 1;
      paint_span(row, y, xa, xb, label, box);
    }
  }
  merge_touched(box);
}

void LabelRaster::paint_span(uint8_t* row, int y, int xa, int xb, uint8_t label, PixelBox& box) noexcept {
  if (xa > xb) return;
  set_span(row + xa, static_cast<std::size_t>(xb - xa + 1), label);
  extend_row(y, xa, xb);
  if (box.empty()) {
    box = {xa, y, xb, y};
  } else {
    box.x0 = std::min(box.x0, xa);
    box.x1 = std::max(box.x1, xb);
    box.y1 = y;  // rows are painted top to bottom
  }
}

void LabelRaster::merge_touched(const PixelBox& box) noexcept {
  if (box.empty()) return;
  if (touched_.empty()) {
    touched_ = box;
  } else {
    touched_.x0 = std::min(touched_.x0, box.x0);
    touched_.x1 = std::max(touched_.x1, box.x1);
    touched_.y0 = std::min(touched_.y0, box.y0);
    touched_.y1 = std::max(touched_.y1, box.y1);
  }
}


// True when the cyclic sequence py[0..n) rises and falls at most once
// (equal neighbours ignored): every convex polygon, e.g. a projected patch.
bool LabelRaster::is_y_monotone(const float* py, int n) noexcept {
  int changes = 0, first = 0, last = 0;
  for (int i = 0; i < n; ++i) {
    const float a = py[i], b = py[i + 1 < n ? i + 1 : 0];
    const int dir = (b > a) - (b < a);
    if (dir == 0) continue;
    if (first == 0) first = dir;
    else if (dir != last) ++changes;
    last = dir;
  }
  if (first != 0 && last != first) ++changes;
  return changes <= 2;
}

// A y-monotone polygon crosses every row fy in [ymin, ymax) exactly twice
// under the half-open rule (y0 <= fy) != (y1 <= fy): once on the chain where
// y rises, once where it falls (each chain's predicate switches once; flat
// edges never qualify). So fill()'s per-row crossing lists always hold two
// entries, and min / max of the two are its sorted pair: the spans, the
// crossing expression and the order of the writes are fill()'s, without the
// per-row counters and lists (measured: the refinement's finger patches are
// all this case).
void LabelRaster::fill_y_monotone(const float* px, const float* py, int n, int row0, int row1,
                                  uint8_t label) noexcept {
  const float hmax = static_cast<float>(height_);
  float* rising = row_rising_.data();
  float* falling = row_falling_.data();
  for (int i = 0, j = n - 1; i < n; j = i++) {
    const float y0 = py[j], y1 = py[i];
    if (y0 == y1) continue;
    const float lo = std::min(y0, y1), hi = std::max(y0, y1);
    const int a = std::max(row0, ceil_in_range(lo, hmax));
    const int b = std::min(row1, ceil_in_range(hi, hmax) - 1);
    const float slope = (px[i] - px[j]) / (y1 - y0);
    float* out = y1 > y0 ? rising : falling;
    for (int y = a; y <= b; ++y) {
      const float fy = static_cast<float>(y);
      out[y] = px[j] + (fy - y0) * slope;
    }
  }
  const float wmax = static_cast<float>(width_);
  PixelBox box;  // what this polygon paints
  for (int y = row0; y <= row1; ++y) {
    const float r = rising[y], f = falling[y];
    const float lo = r > f ? f : r, hi = r > f ? r : f;
    const int xa = ceil_in_range(lo, wmax);
    const int xb = ceil_in_range(hi, wmax) - 1;
    paint_span(labels_.data() + static_cast<std::size_t>(y) * width_, y, xa, xb, label, box);
  }
  merge_touched(box);
}

void LabelRaster::fill_reference(const float* px, const float* py, int n, uint8_t label) noexcept {
  if (n < 3 || n > kMaxRasterVertices || width_ == 0) return;
  float ymin = py[0], ymax = py[0];
  for (int i = 1; i < n; ++i) {
    ymin = std::min(ymin, py[i]);
    ymax = std::max(ymax, py[i]);
  }
  if (!(ymin == ymin) || !(ymax == ymax)) return;
  const float hmax = static_cast<float>(height_), wmax = static_cast<float>(width_);
  const int row0 = ceil_clamped(ymin, hmax);
  const int row1 = ceil_clamped(ymax, hmax) - 1;
  float* xs = crossings_.data();
  for (int y = row0; y <= row1; ++y) {
    const float fy = static_cast<float>(y);
    int m = 0;
    for (int i = 0, j = n - 1; i < n; j = i++) {
      const float y0 = py[j], y1 = py[i];
      if ((y0 <= fy) != (y1 <= fy)) xs[m++] = px[j] + (fy - y0) * ((px[i] - px[j]) / (y1 - y0));
    }
    if (m == 2) {
      if (xs[0] > xs[1]) std::swap(xs[0], xs[1]);
    } else {
      std::sort(xs, xs + m);
    }
    uint8_t* row = labels_.data() + static_cast<std::size_t>(y) * width_;
    for (int k = 0; k + 1 < m; k += 2) {
      const int xa = ceil_clamped(xs[k], wmax);
      const int xb = ceil_clamped(xs[k + 1], wmax) - 1;
      if (xa > xb) continue;
      std::memset(row + xa, label, static_cast<std::size_t>(xb - xa + 1));
      extend_row(y, xa, xb);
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

// count() is in label_raster_simd.cpp.
void LabelRaster::count_reference(const uint8_t* mask, int& labelled, int& overlap) const noexcept {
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

void LabelRaster::count_not_in_reference(const LabelRaster& other, const uint8_t* mask, int& added,
                                         int& overlap) const noexcept {
  added = 0;
  overlap = 0;
  if (touched_.empty() || other.width_ != width_ || other.height_ != height_) return;
  for (int y = touched_.y0; y <= touched_.y1; ++y) {
    const std::size_t off = static_cast<std::size_t>(y) * width_;
    for (int x = touched_.x0; x <= touched_.x1; ++x) {
      const bool on = labels_[off + x] != 0 && other.labels_[off + x] == 0;
      added += on;
      overlap += on && mask[off + x] != 0;
    }
  }
}

}  // namespace handcap::kernels
