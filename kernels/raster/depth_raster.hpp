// Scanline rasteriser of simple polygons with a per-pixel depth test: the
// cardboard model's silhouette, its per-pixel patch labels (the occlusion map
// of paper section 4.2) and shaded synthetic images all come from here.
//
// Sampling rule: a pixel is covered when its centre (integer coordinates, the
// spec's image convention) lies inside the polygon under the even-odd rule with
// half-open spans: rows y with y0 <= y < y1 cross an edge, columns x with
// xa <= x < xb are filled. Adjacent polygons sharing an edge therefore never
// both cover a pixel centre on it, and a polygon's pixel count approaches its
// area as the resolution grows.
#pragma once

#include <cstddef>
#include <cstdint>
#include <vector>

namespace handcap::kernels {

inline constexpr int kMaxRasterVertices = 256;

struct RasterPolygon {
  const float* x = nullptr;  // vertices in raster pixel coordinates
  const float* y = nullptr;
  int n = 0;
  // Depth plane: depth(x, y) = za * x + zb * y + zc; smaller is nearer.
  float za = 0.f, zb = 0.f, zc = 0.f;
  uint8_t label = 1;  // written to the label map (0 means background)
  float value = 0.f;  // written to the value map when configured with values
};

struct PixelBox {
  int x0 = 0, y0 = 0, x1 = -1, y1 = -1;  // inclusive; empty when x1 < x0
  bool empty() const { return x1 < x0 || y1 < y0; }
};

class DepthRaster {
 public:
  // Allocates the maps. Not for the hot path.
  void configure(int width, int height, bool with_values);

  // Resets the pixels touched since the last clear (all of them after configure).
  // No allocation.
  void clear() noexcept;

  // Draws one polygon with the depth test. No allocation. Polygons with more
  // than kMaxRasterVertices vertices or fewer than 3 are ignored.
  void draw(const RasterPolygon& poly) noexcept;

  int width() const noexcept { return width_; }
  int height() const noexcept { return height_; }
  const uint8_t* labels() const noexcept { return labels_.data(); }
  const float* depth() const noexcept { return depth_.data(); }
  const float* values() const noexcept { return values_.data(); }
  uint8_t label_at(int x, int y) const noexcept { return labels_[static_cast<std::size_t>(y) * width_ + x]; }
  float depth_at(int x, int y) const noexcept { return depth_[static_cast<std::size_t>(y) * width_ + x]; }

  // Bounding box of the pixels written since the last clear.
  const PixelBox& touched() const noexcept { return touched_; }
  // Number of labelled (non-background) pixels: the silhouette area in pixels.
  int labelled_count() const noexcept;

 private:
  int width_ = 0, height_ = 0;
  std::vector<uint8_t> labels_;
  std::vector<float> depth_;
  std::vector<float> values_;
  std::vector<float> crossings_;  // scratch: x of the edges crossing one row
  PixelBox touched_;
};

}  // namespace handcap::kernels
