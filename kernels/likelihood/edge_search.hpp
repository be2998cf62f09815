// Edge factor of the articulation likelihood (paper section 4.2, eq. 8):
// for each model sample point x_k on a patch lateral, edge pixels z_m are
// searched along the point's image normal and
//
//     p_k = 1 + C * sum_m exp(-(z_m - x_k)^2 / (2 sigma_e^2)),
//     C   = 1 / (sqrt(2 pi) sigma_e q lambda)        (Poisson clutter, density lambda)
//
// The search visits the 2L+1 pixels at offsets d = -L..L along the normal and
// sums w_d * e(pixel) with w_d = exp(-d^2 / (2 sigma_e^2)) and e the frame's
// edge map (1 at edge pixels, 0 elsewhere; it may also hold soft strengths).
// The kernel returns sum_k visible_k * log p_k: points hidden by a nearer patch
// (the occlusion map) have visible_k = 0 and contribute nothing.
//
// Exactness: tap positions are computed in 24.8 fixed point (integers), so the
// scalar reference and the SIMD version visit the same pixels; the per-point
// sums are accumulated in the same order with separate multiply and add
// (this library is built with -ffp-contract=off), so the per-point sums are
// bit-identical. log() differs: the SIMD version uses Highway's contrib Log
// (max error ~ 4 ulp), and the final sum is reduced in another order, so the
// totals agree to ~1e-6 relative.
#pragma once

#include <cstddef>
#include <cstdint>
#include <vector>

namespace handcap::kernels {

inline constexpr int kEdgeSearchMaxHalfLength = 32;
inline constexpr int kEdgeSearchLanePadding = 16;  // point counts are padded to this (AVX-512 float lanes)
inline constexpr int kFixedShift = 8;              // 24.8 fixed point
inline constexpr int32_t kFixedOne = 1 << kFixedShift;

// An edge map with a zero border of `pad` pixels on every side, so that every
// tap of a point inside the image is a valid read. Index of pixel (x, y):
// (y + pad) * stride + (x + pad).
struct PaddedEdgeMap {
  const float* data = nullptr;
  int width = 0, height = 0;  // image size (without the border)
  int pad = 0;
  int stride = 0;             // width + 2 * pad
};

// Owning storage for a PaddedEdgeMap (allocate once per configuration).
class PaddedEdgeMapBuffer {
 public:
  void allocate(int width, int height, int pad);
  // Writes strengths for the pixels of one row range; see fill_from_edges.
  float* row(int y) noexcept { return data_.data() + static_cast<std::size_t>(y + pad_) * stride_ + pad_; }
  void clear_box(int x0, int y0, int x1, int y1) noexcept;  // inclusive image coordinates
  PaddedEdgeMap view() const noexcept { return {data_.data(), width_, height_, pad_, stride_}; }

 private:
  std::vector<float> data_;
  int width_ = 0, height_ = 0, pad_ = 0, stride_ = 0;
};

// Sample points as structure-of-arrays, capacity fixed by reserve().
struct EdgeSearchPoints {
  std::vector<int32_t> x, y;    // image position * 256 (24.8 fixed point), inside the image
  std::vector<int32_t> nx, ny;  // unit normal * 256
  std::vector<float> visible;   // 1: searched; 0: skipped (hidden or outside)
  int count = 0;                // points in use (the rest up to padded_count() are invisible)

  void reserve(int capacity);
  int padded_count() const noexcept {
    return (count + kEdgeSearchLanePadding - 1) / kEdgeSearchLanePadding * kEdgeSearchLanePadding;
  }
  // Marks the padding lanes after `count` invisible at position (0, 0). No allocation.
  void finish() noexcept;
  int capacity() const noexcept { return static_cast<int>(x.size()); }
};

struct EdgeSearchParams {
  int half_length = 10;      // L: pixels searched on each side of the point
  float sigma_e = 2.0f;      // localisation noise of an edge, px
  float clutter_gain = 8.0f; // C of eq. 8's edge factor
};

// w_d for d = -L..L (2L+1 values).
void edge_search_tap_weights(const EdgeSearchParams& params, float* weights);

// Scalar reference. `per_point` (may be null) receives log p_k (0 for hidden points).
float edge_log_likelihood_scalar(const PaddedEdgeMap& map, const EdgeSearchPoints& points, const float* tap_weights,
                                 int half_length, float clutter_gain, float* per_point) noexcept;

// SIMD version (Highway, best target of this CPU chosen at run time); same result.
float edge_log_likelihood(const PaddedEdgeMap& map, const EdgeSearchPoints& points, const float* tap_weights,
                          int half_length, float clutter_gain, float* per_point) noexcept;

// Per-point weighted edge sums S_k = sum_d w_d e(p_k + d n_k) (before the log):
// exposed for the exactness tests.
void edge_search_sums_scalar(const PaddedEdgeMap& map, const EdgeSearchPoints& points, const float* tap_weights,
                             int half_length, float* sums) noexcept;
void edge_search_sums(const PaddedEdgeMap& map, const EdgeSearchPoints& points, const float* tap_weights,
                      int half_length, float* sums) noexcept;

}  // namespace handcap::kernels
