// A label raster drawn in painter's order (no per-pixel depth): the caller
// draws polygons far to near and each span overwrites with memset. This is the
// per-hypothesis occlusion map and silhouette of the articulation likelihood
// (paper section 4.2): far cheaper than the z-buffered DepthRaster, and exact
// whenever the patches do not interpenetrate (cardboard patches ordered by
// their depth). Same sampling rule as DepthRaster (pixel centres, half-open).
#pragma once

#include <cstddef>
#include <cstdint>
#include <vector>

#include "kernels/raster/depth_raster.hpp"  // PixelBox, kMaxRasterVertices

namespace handcap::kernels {

class LabelRaster {
 public:
  void configure(int width, int height);  // allocates
  void clear() noexcept;                  // resets the labelled extent of each touched row only
  // Fills the polygon's pixels with `label` (overwrites). n <= kMaxRasterVertices.
  void fill(const float* x, const float* y, int n, uint8_t label) noexcept;
  // The straightforward scan-line fill (every edge tested on every row): the
  // reference fill() must match pixel for pixel (tests/unit/test_label_raster.cpp).
  void fill_reference(const float* x, const float* y, int n, uint8_t label) noexcept;

  int width() const noexcept { return width_; }
  int height() const noexcept { return height_; }
  const uint8_t* labels() const noexcept { return labels_.data(); }
  uint8_t at(int x, int y) const noexcept { return labels_[static_cast<std::size_t>(y) * width_ + x]; }
  // Label at an arbitrary position (0 outside the raster).
  uint8_t at_clamped(int x, int y) const noexcept {
    return (x < 0 || y < 0 || x >= width_ || y >= height_) ? uint8_t{0} : at(x, y);
  }
  const PixelBox& touched() const noexcept { return touched_; }
  // Row y's labelled extent [row_x0(y), row_x1(y)] since the last clear():
  // every labelled pixel of the row lies in it (x1 < x0: none). A tilted
  // finger's rows span a few pixels of a much wider box, so clear() and the
  // counts walk these extents instead of the touched box (the saving:
  // docs/tuning.md, "Less refinement work per frame").
  int row_x0(int y) const noexcept { return row_x0_[static_cast<std::size_t>(y)]; }
  int row_x1(int y) const noexcept { return row_x1_[static_cast<std::size_t>(y)]; }

  // Number of labelled pixels, and of labelled pixels where `mask` (same size,
  // row stride = width) is non-zero: model area A_M and model-image overlap.
  // SIMD (Highway, dynamic dispatch) over the row extents; exact: integer
  // counts, identical to count_reference() (which walks the touched box).
  void count(const uint8_t* mask, int& labelled, int& overlap) const noexcept;
  void count_reference(const uint8_t* mask, int& labelled, int& overlap) const noexcept;
  // The same for the pixels labelled here and unlabelled in `other` (same
  // size; nothing when the sizes differ), within this raster's row extents:
  // |this \ other| and |(this \ other) and mask|. SIMD, exactly
  // count_not_in_reference().
  void count_not_in(const LabelRaster& other, const uint8_t* mask, int& added, int& overlap) const noexcept;
  void count_not_in_reference(const LabelRaster& other, const uint8_t* mask, int& added, int& overlap) const noexcept;

  // fill() walks each edge over its own rows; polygons with more than this
  // many crossings on a row fall back to fill_reference().
  static constexpr int kMaxRowCrossings = 16;

 private:
  int width_ = 0, height_ = 0;
  std::vector<uint8_t> labels_;
  std::vector<float> crossings_;      // fill_reference: one row's crossings
  std::vector<float> row_crossings_;  // fill: kMaxRowCrossings per raster row
  std::vector<uint8_t> row_counts_;   // fill: crossings found per raster row
  std::vector<float> row_rising_, row_falling_;  // fill_y_monotone: each row's two crossings
  std::vector<int> row_x0_, row_x1_;  // labelled extent per row (empty: x0 = width, x1 = -1)
  PixelBox touched_;
  static bool is_y_monotone(const float* py, int n) noexcept;
  void fill_y_monotone(const float* px, const float* py, int n, int row0, int row1, uint8_t label) noexcept;
  // Labels row[xa..xb] (nothing when xa > xb) and grows `box` (rows in
  // increasing order) and the row's extent; merge_touched adds `box` to touched_.
  void paint_span(uint8_t* row, int y, int xa, int xb, uint8_t label, PixelBox& box) noexcept;
  void merge_touched(const PixelBox& box) noexcept;
  void extend_row(int y, int xa, int xb) noexcept {
    const std::size_t i = static_cast<std::size_t>(y);
    if (xa < row_x0_[i]) row_x0_[i] = xa;
    if (xb > row_x1_[i]) row_x1_[i] = xb;
  }
};

}  // namespace handcap::kernels
