// A hand-colour model for real scenes (beyond the paper: its silhouette,
// section 4.2's A_I, came from a clean background, section 6.1).
//
// Where the hand is comes from outside (HandRegion: the learned keypoints'
// skeleton as capsules plus the palm polygon); what it looks like is learned
// here, per user and per scene, and kept up to date:
//   chroma  Cr = 128 + (128 R - 107 G - 21 B) / 256,
//           Cb = 128 + (-43 R - 85 G + 128 B) / 256   (ITU-R BT.601, 8-bit)
//   bin     (Cr / 8) * 32 + Cb / 8, one of 1024; pixels whose luma
//           Y = (77 R + 150 G + 29 B) / 256 is outside [min_luma, max_luma]
//           (chroma meaningless) share bin 1024
//   learn   per frame, normalised histograms of the hand's pixels (inside
//           the region) and of a ring around it (inside the region's box,
//           outside its hull grown by a gap), both on the fingers' side of
//           the wrist (the forearm is hand-coloured and no hand); H <- (1 - a) H + a h, a = 1
//           on the first frame, learn_rate after
//   P(hand | bin) = prior Hh / (prior Hh + (1 - prior) Hb)   (Bayes),
//           with Laplace smoothing; stored as 0..255 in a table.
// probability() is a table lookup per pixel.
//
// Lifecycle: reset() forgets; learn() and probability() allocate nothing and
// never throw. Not thread-safe (one model per stream, in frame order: results
// are the same for any thread count).
#pragma once

#include <array>
#include <cstdint>

#include "kernels/image/rgb_image.hpp"
#include "kernels/raster/depth_raster.hpp"  // PixelBox

namespace handcap::kernels {

struct HandColourParams {
  float learn_rate = 0.1f;   // weight of a new frame in the histograms
  float prior = 0.3f;        // P(hand) of a pixel of the region's box
  int min_luma = 24;         // darker pixels: chroma bin 1024
  int max_luma = 250;        // brighter pixels (specular, blown out): bin 1024
  int min_samples = 64;      // a frame with fewer hand or ring samples teaches nothing
  int sample_step = 4;       // learn from every n-th pixel of every n-th row
};

// The hand where the keypoints put it, in image pixels (formats.md frame).
struct HandRegion {
  struct Capsule {
    float ax = 0, ay = 0, bx = 0, by = 0, radius = 0;
  };
  static constexpr int kMaxCapsules = 24;
  static constexpr int kMaxPolygon = 24;
  std::array<Capsule, kMaxCapsules> capsules{};
  int capsule_count = 0;
  std::array<float, 2 * kMaxPolygon> palm{};  // convex polygon x0, y0, x1, y1, ... (either winding)
  int palm_count = 0;
  std::array<float, 2 * kMaxPolygon> hull{};  // convex hull of the keypoints, grown by ring_gap: outside is ring
  int hull_count = 0;
  // The forearm is not the hand: pixels with (p - wrist) . axis < -wrist_margin
  // are cut (axis: unit vector from the wrist towards the fingers).
  float wrist_x = 0, wrist_y = 0, axis_x = 0, axis_y = 1, wrist_margin = 0;
  PixelBox box;  // the region of interest: the hull's box grown, clipped to the frame
  bool valid = false;

  bool inside_hand(float x, float y) const noexcept;
  bool inside_hull(float x, float y) const noexcept;
  bool beyond_wrist(float x, float y) const noexcept {
    return (x - wrist_x) * axis_x + (y - wrist_y) * axis_y < -wrist_margin;
  }
};

// The region of 21 keypoints in MediaPipe order (formats.md section 6: 0
// wrist, 1-4 thumb, 5-8 index, 9-12 middle, 13-16 ring, 17-20 little); uv as
// x0, y0, x1, y1, ... Capsule radii follow the hand's size (wrist to middle
// MCP); the box is the hull's box grown by `margin` of that size. Invalid
// (valid = false) when the points are not finite or the hand is under 8 px.
HandRegion make_hand_region(const float* uv, int width, int height, float margin = 0.35f) noexcept;

class HandColourModel {
 public:
  static constexpr int kChromaBins = 32;
  static constexpr int kBins = kChromaBins * kChromaBins + 1;  // + the luma-out-of-range bin

  explicit HandColourModel(const HandColourParams& params = {}) noexcept : params_(params) { reset(); }
  void set_params(const HandColourParams& params) noexcept { params_ = params; }
  const HandColourParams& params() const noexcept { return params_; }
  void reset() noexcept;

  // Adds one frame's evidence (rgb: the frame, region within it). False when
  // the frame had too few hand or ring samples (nothing learned).
  bool learn(const RgbView& rgb, const HandRegion& region) noexcept;
  bool learned() const noexcept { return frames_ > 0; }
  int frames() const noexcept { return frames_; }

  // P(hand) * 255 of every pixel of `box` into `out` (a plane of the frame's
  // size, row stride `out_stride`); pixels outside `box` are not written.
  // Before any learn(): prior everywhere.
  void probability(const RgbView& rgb, const PixelBox& box, uint8_t* out, int out_stride) const noexcept;

  static int bin_of(uint8_t r, uint8_t g, uint8_t b, int min_luma, int max_luma) noexcept;
  uint8_t table(int bin) const noexcept { return lut_[static_cast<size_t>(bin)]; }

 private:
  void rebuild_table() noexcept;

  HandColourParams params_;
  std::array<float, kBins> hand_{}, ring_{};          // the model's normalised histograms
  std::array<uint32_t, kBins> frame_hand_{}, frame_ring_{};  // one frame's counts
  std::array<uint8_t, kBins> lut_{};
  int frames_ = 0;
};

}  // namespace handcap::kernels
