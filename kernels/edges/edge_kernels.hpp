// The per-frame kernels of the edge stage (docs/edges.md), each as a scalar
// reference (`*_scalar`) and a Highway SIMD version (`*_simd`, dynamic dispatch:
// compiled for every target of the architecture, the best chosen at run time).
// All kernels are integer (or, for the distance, sqrt of an exact integer) and
// the SIMD versions are bit-exact to the references (tests/unit/test_kernels_edges.cpp).
//
// Conventions shared by every kernel:
// - Planes are full-frame arrays addressed as p[y * stride + x]; a kernel reads
//   and writes only inside its `box` (inclusive PixelBox, non-empty, inside the
//   plane) unless stated otherwise.
// - Filters replicate the box's border (the box is treated as the whole image),
//   so a kernel's result inside the box does not depend on pixels outside it.
// - No allocation: scratch rows come from an EdgeScratch sized once.
#pragma once

#include <cstddef>
#include <cstdint>
#include <vector>

#include "kernels/raster/depth_raster.hpp"  // PixelBox

namespace handcap::kernels {

// Largest supported distance cap: squared distances plus offsets stay in 16 bits.
inline constexpr int kMaxDistanceCap = 127;

// Noise gain of the Sobel-of-Gaussian gradient: for white noise of sigma s on
// the input, gx and gy (of the 5x5 binomial-smoothed image) each have standard
// deviation kGradientNoiseGain * s (the L2 norm of the combined 7x7 kernel,
// sqrt(84 * 924) / 256; smoothing's rounding to 8 bits neglected).
inline constexpr double kGradientNoiseGain = 1.0883;

// Scratch rows and planes of the kernels, sized for a frame once (allocate).
// Owned by whoever runs the kernels (the EdgeExtractor); borrowed by each call.
struct EdgeScratch {
  // Elements of slack on each side of every padded row: room for two of the
  // widest SIMD vectors (2048-bit SVE: 256 bytes) plus the distance cap.
  static constexpr int kPad = 2 * 256 + kMaxDistanceCap + 1;

  int width = 0, height = 0;
  std::ptrdiff_t row_stride = 0;        // elements per padded row (width + 2 * kPad)
  std::vector<uint8_t> row_u8[7];       // padded byte rows
  std::vector<uint16_t> row_u16[3];     // padded 16-bit rows
  std::vector<int16_t> row_i16[4];      // padded signed 16-bit rows
  std::vector<float> row_f32;           // padded float row
  std::vector<int32_t> row_i32;         // padded int row
  std::vector<uint16_t> plane_u16;      // height padded rows: squared column distances
  std::vector<int16_t> plane_i16;       // height padded rows: signed column offsets
  std::vector<int32_t> stack;           // width * height pixel indices (hysteresis)

  void allocate(int frame_width, int frame_height);
};

// --- (1) Silhouette: threshold + 3x3 majority --------------------------------
// Foreground f(x, y) = |I(x, y) - background| > threshold; the silhouette is
// 255 where at least 5 of the 9 pixels of the 3x3 neighbourhood are foreground
// (pixels outside the frame count as background), else 0. Reads and writes the
// whole frame (width x height). Returns the silhouette area; `box` receives its
// bounding box (empty when the area is 0).
struct SilhouetteResult {
  int area = 0;
  PixelBox box;
};
SilhouetteResult silhouette_scalar(const uint8_t* image, std::ptrdiff_t image_stride, int width, int height,
                                   uint8_t background, uint8_t threshold, uint8_t* silhouette,
                                   std::ptrdiff_t silhouette_stride, EdgeScratch& scratch) noexcept;
SilhouetteResult silhouette_simd(const uint8_t* image, std::ptrdiff_t image_stride, int width, int height,
                                 uint8_t background, uint8_t threshold, uint8_t* silhouette,
                                 std::ptrdiff_t silhouette_stride, EdgeScratch& scratch) noexcept;

// --- (3) Gaussian smoothing: 5x5 binomial -------------------------------------
// dst = round(sum_ij b_i b_j src(x+j, y+i) / 256), b = [1 4 6 4 1], replicate
// border at the box edge, rounding half up ((s + 128) >> 8). Exact in 16 bits.
void gaussian5_scalar(const uint8_t* src, std::ptrdiff_t src_stride, uint8_t* dst, std::ptrdiff_t dst_stride,
                      const PixelBox& box, EdgeScratch& scratch) noexcept;
void gaussian5_simd(const uint8_t* src, std::ptrdiff_t src_stride, uint8_t* dst, std::ptrdiff_t dst_stride,
                    const PixelBox& box, EdgeScratch& scratch) noexcept;

// --- (4) Sobel gradient and L1 magnitude --------------------------------------
// gx = [1 2 1]^T (x) [-1 0 1], gy = [-1 0 1]^T (x) [1 2 1] (y down), replicate
// border at the box edge; magnitude = |gx| + |gy| (<= 2040). gx, gy and
// magnitude share `stride`.
void sobel3_scalar(const uint8_t* src, std::ptrdiff_t src_stride, int16_t* gx, int16_t* gy, uint16_t* magnitude,
                   std::ptrdiff_t stride, const PixelBox& box, EdgeScratch& scratch) noexcept;
void sobel3_simd(const uint8_t* src, std::ptrdiff_t src_stride, int16_t* gx, int16_t* gy, uint16_t* magnitude,
                 std::ptrdiff_t stride, const PixelBox& box, EdgeScratch& scratch) noexcept;

// --- (5) Canny: non-maximum suppression + hysteresis ----------------------------
// A pixel of the box's interior (its outer ring is never an edge) is a maximum
// when its magnitude exceeds the neighbour against the gradient direction and is
// at least the one along it, the direction quantised to 0/45/90/135 degrees
// (tan 22.5 in Q15, as OpenCV). Maxima above `high` seed edges; maxima above
// `low` join when 8-connected to an edge. Writes 255/0 over the whole box and
// returns the edge count; `edge_box` receives the edges' bounding box.
struct CannyResult {
  int count = 0;
  PixelBox edge_box;
};
// The SIMD version finds the candidates (magnitude > low) with vector compares
// and runs the same per-pixel decision and growth on them (identical output).
CannyResult canny_scalar(const int16_t* gx, const int16_t* gy, const uint16_t* magnitude, std::ptrdiff_t stride,
                         const PixelBox& box, int low, int high, uint8_t* edge, EdgeScratch& scratch) noexcept;
CannyResult canny_simd(const int16_t* gx, const int16_t* gy, const uint16_t* magnitude, std::ptrdiff_t stride,
                       const PixelBox& box, int low, int high, uint8_t* edge, EdgeScratch& scratch) noexcept;

// --- (6) Capped Euclidean distance transform with nearest pixel ---------------
// For every pixel of `box`: d = distance to the nearest edge pixel (edge != 0)
// inside `box`, nearest = its index y * stride + x. Exact: a column pass finds
// the vertical offset to the nearest edge of each column, a row pass minimises
// dy(x')^2 + (x - x')^2 over |x - x'| <= cap (the separable decomposition of
// Saito/Felzenszwalb-Huttenlocher, brute-forced over the capped window with an
// early exit). When d > max_distance: distance = max_distance, nearest = -1.
// Ties: the column pass prefers the edge above, the row pass the offset
// 0, -1, +1, -2, +2, ... seen first; scalar and SIMD pick the same pixel.
// max_distance must lie in [1, kMaxDistanceCap].
void distance_transform_scalar(const uint8_t* edge, std::ptrdiff_t stride, const PixelBox& box, float max_distance,
                               float* distance, int32_t* nearest, EdgeScratch& scratch) noexcept;
void distance_transform_simd(const uint8_t* edge, std::ptrdiff_t stride, const PixelBox& box, float max_distance,
                             float* distance, int32_t* nearest, EdgeScratch& scratch) noexcept;

}  // namespace handcap::kernels
