// The per-frame edge stage: fills kernels::EdgeMaps from one grey frame taken
// against a clean background (the setting of the paper's experiments, 6.1):
//   (1) silhouette by background subtraction (A_I of the area term, paper 4.2),
//   (2) region of interest = silhouette box + margin,
//   (3) 5x5 Gaussian, (4) Sobel gradient, (5) Canny edges (the edge
//   observations of the palm ICP, 3.2, and of the edge likelihood, 4.2),
//   (6) capped Euclidean distance transform with the nearest edge pixel (the
//   closest-point query of ICP, 3.2).
// Steps (2)-(6) run inside the roi only, so the cost follows the hand's size.
// Algorithm, parameters and exactness: docs/edges.md.
//
// Lifecycle: configure() (allocates, may throw std::invalid_argument), then
// prepare() each EdgeMaps the extractor will fill (allocates), then process()
// per frame (no allocation, no exceptions, a status code). process() reads the
// maps' previous roi / distance_box to reset only what the previous frame wrote,
// so any number of prepared EdgeMaps may be filled alternately.
// Not thread-safe: one extractor per thread (it owns its scratch).
#pragma once

#include <array>
#include <cstdint>

#include "kernels/colour/hand_colour.hpp"
#include "kernels/edges/edge_kernels.hpp"
#include "kernels/edges/edge_maps.hpp"
#include "kernels/image/grey_image.hpp"

namespace handcap::kernels {

enum class EdgeStatus : uint8_t {
  kOk,             // maps filled, silhouette found
  kEmpty,          // maps filled (roi = whole frame), no silhouette: area 0
  kBadSize,        // image or maps do not match the configured size; maps untouched
  kNotConfigured,  // configure() was not called; maps untouched
};
const char* to_string(EdgeStatus status) noexcept;

struct EdgeParams {
  // Background statistics (step 1): median and MAD of a band along the frame border.
  int border_band = 2;                // px
  float noise_floor = 1.0f;           // lower bound of the noise sigma estimate (grey levels)
  // Foreground: |I - background| > T, T = max(T0, contrast_fraction * median
  // foreground contrast), T0 = max(min_contrast, silhouette_sigmas * sigma). The
  // median is taken over a sparse grid (every contrast_sample_step px) of the
  // pixels above T0; the fraction puts the cut near mid-contrast so blur does not
  // grow or shrink the silhouette.
  int min_contrast = 16;
  float silhouette_sigmas = 3.5f;
  float contrast_fraction = 0.4f;
  int contrast_sample_step = 4;
  int min_silhouette_area = 64;       // px; below this the frame is empty
  // Region of interest (step 2).
  int roi_margin = 8;                 // px around the silhouette box
  // Canny hysteresis (step 5) on magnitude = |gx| + |gy|: thresholds in units of
  // the gradient noise kGradientNoiseGain * sigma, with absolute floors.
  float edge_low_sigmas = 3.0f;
  float edge_high_sigmas = 7.0f;
  int edge_low_min = 12;
  int edge_high_min = 24;
  // Distance transform (step 6): cap in px, in [1, kMaxDistanceCap]. Off:
  // prepare() leaves `distance` and `nearest` empty (nearest-edge ICP needs it on).
  float max_distance = 32.f;
  bool distance_transform = true;
  // Real scenes (process_scene): Canny's high threshold is this quantile of
  // the gradient magnitudes inside the roi, the low one this share of it
  // (with the floors above).
  float scene_edge_quantile = 0.85f;
  float scene_low_ratio = 0.5f;
  // Real scenes: an edge pixel is kept only where the colour silhouette's
  // boundary passes within 2 px, P(hand) spanning at least this much (of
  // 255) over its 5x5 neighbourhood (0: every edge).
  int colour_edge_contrast = 64;
};

// Which implementation process() runs: the SIMD kernels, or their scalar
// references (tests and benchmarks compare the two).
enum class KernelPath : uint8_t { kSimd, kScalar };

class EdgeExtractor {
 public:
  // Sizes everything for width x height frames. Throws std::invalid_argument on
  // a size below 16x16 or above 8192 or an out-of-range parameter.
  void configure(int width, int height, const EdgeParams& params);
  // configure()'s checks alone (throws std::invalid_argument), allocating nothing.
  static void check(int width, int height, const EdgeParams& params);
  // Allocates `maps` for the configured size (all "no edge / background /
  // capped"). Call once per EdgeMaps, before its first process().
  void prepare(EdgeMaps& maps) const;
  // Fills `out` from `image` (the configured size, any stride). No allocation.
  EdgeStatus process(const GreyView& image, EdgeMaps& out) noexcept;
  // Real scenes (beyond the paper's clean background): the roi is
  // `region.box` (where the learned keypoints put the hand); the silhouette
  // is P(hand) >= 1/2 of `colour` inside it, the forearm cut at the wrist
  // (HandRegion::beyond_wrist), so no area or moment takes it in; the Canny
  // thresholds follow the gradient magnitudes inside the roi
  // (EdgeParams::scene_edge_quantile), which scene structure elsewhere cannot
  // inflate. `rgb` is the frame `grey` was made from. No allocation.
  EdgeStatus process_scene(const GreyView& grey, const RgbView& rgb, const HandRegion& region,
                           const HandColourModel& colour, EdgeMaps& out) noexcept;

  void set_kernel_path(KernelPath path) noexcept { path_ = path; }
  KernelPath kernel_path() const noexcept { return path_; }
  const EdgeParams& params() const noexcept { return params_; }
  int width() const noexcept { return width_; }
  int height() const noexcept { return height_; }

 private:
  struct Background {
    uint8_t level = 0;
    float sigma = 0.f;
  };
  Background estimate_background(const GreyView& image) noexcept;
  uint8_t silhouette_threshold(const GreyView& image, const Background& bg) noexcept;
  bool fits(const GreyView& image, const EdgeMaps& out) const noexcept;
  // Steps (3)-(6) on `roi`, the Canny thresholds from the magnitudes inside
  // it (`from_roi`, process_scene) or from `noise_sigma`.
  void edges_in(const GreyView& image, const PixelBox& roi, float noise_sigma, bool from_roi, EdgeMaps& out) noexcept;

  EdgeParams params_;
  int width_ = 0, height_ = 0;
  bool configured_ = false;
  KernelPath path_ = KernelPath::kSimd;
  EdgeScratch scratch_;
  std::array<uint32_t, 256> histogram_{};
  std::array<uint32_t, 256> deviations_{};
};

}  // namespace handcap::kernels
