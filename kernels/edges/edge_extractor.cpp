#include "kernels/edges/edge_extractor.hpp"

#include <algorithm>
#include <cmath>
#include <cstdlib>
#include <stdexcept>
#include <string>

namespace handcap::kernels {

const char* to_string(EdgeStatus status) noexcept {
  switch (status) {
    case EdgeStatus::kOk: return "ok";
    case EdgeStatus::kEmpty: return "empty";
    case EdgeStatus::kBadSize: return "bad size";
    case EdgeStatus::kNotConfigured: return "not configured";
  }
  return "unknown";
}

namespace {

void require(bool ok, const char* what) {
  if (!ok) throw std::invalid_argument(std::string("edge parameters: ") + what);
}

PixelBox grown(const PixelBox& box, int margin, int width, int height) noexcept {
  if (box.empty()) return box;
  return {std::max(0, box.x0 - margin), std::max(0, box.y0 - margin), std::min(width - 1, box.x1 + margin),
          std::min(height - 1, box.y1 + margin)};
}

// Writes `value` over the pixels of `old_box` that are not in `keep` (the
// caller rewrites all of `keep`): clears exactly what the previous frame wrote.
template <class T>
void reset_outside(T* plane, int stride, const PixelBox& old_box, const PixelBox& keep, T value) noexcept {
  if (old_box.empty()) return;
  for (int y = old_box.y0; y <= old_box.y1; ++y) {
    T* row = plane + static_cast<std::ptrdiff_t>(y) * stride;
    if (keep.empty() || y < keep.y0 || y > keep.y1) {
      std::fill(row + old_box.x0, row + old_box.x1 + 1, value);
      continue;
    }
    if (old_box.x0 < keep.x0) std::fill(row + old_box.x0, row + std::min(old_box.x1, keep.x0 - 1) + 1, value);
    if (old_box.x1 > keep.x1) std::fill(row + std::max(old_box.x0, keep.x1 + 1), row + old_box.x1 + 1, value);
  }
}

// Smallest bin b with cumulative count > half of `total` (the lower median).
int median_bin(const std::array<uint32_t, 256>& histogram, uint64_t total) noexcept {
  uint64_t cumulative = 0;
  for (int b = 0; b < 256; ++b) {
    cumulative += histogram[static_cast<std::size_t>(b)];
    if (2 * cumulative > total) return b;
  }
  return 255;
}

bool maps_fit(const EdgeMaps& m, int width, int height, float max_distance, bool distance_maps) noexcept {
  const std::size_t n = static_cast<std::size_t>(width) * static_cast<std::size_t>(height);
  const std::size_t nd = distance_maps ? n : 0;
  return m.width == width && m.height == height && m.max_distance == max_distance && m.smooth.size() == n && m.gx.size() == n && m.gy.size() == n &&
         m.magnitude.size() == n && m.edge.size() == n && m.silhouette.size() == n && m.hand_probability.size() == n && m.distance.size() == nd &&
         m.nearest.size() == nd;
}

}  // namespace

void EdgeExtractor::check(int width, int height, const EdgeParams& params) {
  require(width >= 16 && height >= 16 && width <= 8192 && height <= 8192, "frame size must be 16..8192 per side");
  require(params.border_band >= 1 && 2 * params.border_band < std::min(width, height), "border_band out of range");
  require(params.noise_floor > 0.f && params.noise_floor < 64.f, "noise_floor must be in (0, 64)");
  require(params.min_contrast >= 1 && params.min_contrast <= 254, "min_contrast must be in [1, 254]");
  require(params.silhouette_sigmas > 0.f, "silhouette_sigmas must be > 0");
  require(params.contrast_fraction >= 0.f && params.contrast_fraction < 1.f, "contrast_fraction must be in [0, 1)");
  require(params.contrast_sample_step >= 1, "contrast_sample_step must be >= 1");
  require(params.min_silhouette_area >= 0, "min_silhouette_area must be >= 0");
  require(params.roi_margin >= 2, "roi_margin must be >= 2");
  require(params.edge_low_sigmas > 0.f && params.edge_high_sigmas >= params.edge_low_sigmas,
          "need 0 < edge_low_sigmas <= edge_high_sigmas");
  require(params.edge_low_min >= 0 && params.edge_high_min >= params.edge_low_min,
          "need 0 <= edge_low_min <= edge_high_min");
  require(params.scene_edge_quantile > 0.f && params.scene_edge_quantile < 1.f, "scene_edge_quantile must be in (0, 1)");
  require(params.colour_edge_contrast >= 0 && params.colour_edge_contrast <= 255, "colour_edge_contrast must be in [0, 255]");
  require(params.scene_low_ratio > 0.f && params.scene_low_ratio <= 1.f, "scene_low_ratio must be in (0, 1]");
  require(params.max_distance >= 1.f && params.max_distance <= static_cast<float>(kMaxDistanceCap),
          "max_distance must be in [1, 127]");
}

void EdgeExtractor::configure(int width, int height, const EdgeParams& params) {
  check(width, height, params);
  params_ = params;
  width_ = width;
  height_ = height;
  scratch_.allocate(width, height);
  configured_ = true;
}

void EdgeExtractor::prepare(EdgeMaps& maps) const {
  maps.max_distance = params_.max_distance;
  // Without the transform the distance maps are never read or written (2.4 MB
  // per 640x480 frame slot saved, and the time to zero and fault them in).
  maps.allocate(width_, height_, params_.distance_transform);
}

EdgeExtractor::Background EdgeExtractor::estimate_background(const GreyView& image) noexcept {
  // Median and MAD of the border band: robust to a hand reaching into it.
  histogram_.fill(0);
  const int band = params_.border_band;
  auto add_row = [&](int y, int x0, int x1) {
    const uint8_t* row = image.row(y);
    for (int x = x0; x < x1; ++x) ++histogram_[row[x]];
  };
  for (int y = 0; y < height_; ++y) {
    if (y < band || y >= height_ - band) {
      add_row(y, 0, width_);
    } else {
      add_row(y, 0, band);
      add_row(y, width_ - band, width_);
    }
  }
  uint64_t total = 0;
  for (const uint32_t c : histogram_) total += c;
  const int median = median_bin(histogram_, total);
  deviations_.fill(0);
  for (int v = 0; v < 256; ++v) deviations_[static_cast<std::size_t>(std::abs(v - median))] += histogram_[static_cast<std::size_t>(v)];
  const int mad = median_bin(deviations_, total);
  // 1.4826 * MAD estimates sigma for Gaussian noise.
  return {static_cast<uint8_t>(median), std::max(params_.noise_floor, 1.4826f * static_cast<float>(mad))};
}

uint8_t EdgeExtractor::silhouette_threshold(const GreyView& image, const Background& bg) noexcept {
  const int t0 = std::max(params_.min_contrast,
                          static_cast<int>(std::ceil(params_.silhouette_sigmas * bg.sigma)));
  // Median contrast of the foreground on a sparse grid.
  histogram_.fill(0);
  const int step = params_.contrast_sample_step;
  uint64_t count = 0;
  for (int y = step / 2; y < height_; y += step) {
    const uint8_t* row = image.row(y);
    for (int x = step / 2; x < width_; x += step) {
      const int d = std::abs(static_cast<int>(row[x]) - static_cast<int>(bg.level));
      if (d > t0) {
        ++histogram_[static_cast<std::size_t>(d)];
        ++count;
      }
    }
  }
  int t = t0;
  if (count > 0) t = std::max(t0, static_cast<int>(std::lround(params_.contrast_fraction * median_bin(histogram_, count))));
  return static_cast<uint8_t>(std::min(t, 254));
}

bool EdgeExtractor::fits(const GreyView& image, const EdgeMaps& out) const noexcept {
  return !image.empty() && image.width == width_ && image.height == height_ && image.stride >= image.width &&
         maps_fit(out, width_, height_, params_.max_distance, params_.distance_transform);
}

EdgeStatus EdgeExtractor::process(const GreyView& image, EdgeMaps& out) noexcept {
  if (!configured_) return EdgeStatus::kNotConfigured;
  if (!fits(image, out)) return EdgeStatus::kBadSize;
  const bool simd = path_ == KernelPath::kSimd;
  const int W = width_;
  // A scene frame before wrote hand probabilities in its roi.
  if (out.scene) reset_outside<uint8_t>(out.hand_probability.data(), W, out.roi, PixelBox{}, 0);
  out.scene = false;

  // (1) Silhouette against the estimated background.
  const Background bg = estimate_background(image);
  const uint8_t threshold = silhouette_threshold(image, bg);
  const SilhouetteResult sil =
      simd ? silhouette_simd(image.data, image.stride, W, height_, bg.level, threshold, out.silhouette.data(), W, scratch_)
           : silhouette_scalar(image.data, image.stride, W, height_, bg.level, threshold, out.silhouette.data(), W,
                               scratch_);
  EdgeStatus status = EdgeStatus::kOk;
  out.silhouette_area = sil.area;
  out.silhouette_box = sil.box;
  if (sil.area < params_.min_silhouette_area || sil.area == 0) {
    reset_outside<uint8_t>(out.silhouette.data(), W, sil.box, PixelBox{}, 0);
    out.silhouette_area = 0;
    out.silhouette_box = PixelBox{};
    status = EdgeStatus::kEmpty;
  }
  out.background_level = bg.level;
  out.noise_sigma = bg.sigma;
  out.silhouette_threshold = threshold;

  // (2) Region of interest.
  const PixelBox roi = status == EdgeStatus::kOk ? grown(out.silhouette_box, params_.roi_margin, W, height_)
                                                 : PixelBox{0, 0, W - 1, height_ - 1};
  edges_in(image, roi, bg.sigma, false, out);
  return status;
}

EdgeStatus EdgeExtractor::process_scene(const GreyView& grey, const RgbView& rgb, const HandRegion& region,
                                        const HandColourModel& colour, EdgeMaps& out) noexcept {
  if (!configured_) return EdgeStatus::kNotConfigured;
  if (!fits(grey, out) || rgb.width != width_ || rgb.height != height_ || rgb.empty() ||
      rgb.stride < 3 * static_cast<std::ptrdiff_t>(rgb.width))
    return EdgeStatus::kBadSize;
  if (!region.valid) return process(grey, out);
  const int W = width_;
  const PixelBox roi{std::clamp(region.box.x0, 0, W - 1), std::clamp(region.box.y0, 0, height_ - 1),
                     std::clamp(region.box.x1, 0, W - 1), std::clamp(region.box.y1, 0, height_ - 1)};
  // (1) Hand probability and silhouette inside the roi; what the previous
  // frame wrote elsewhere is cleared.
  reset_outside<uint8_t>(out.hand_probability.data(), W, out.scene ? out.roi : PixelBox{}, roi, 0);
  reset_outside<uint8_t>(out.silhouette.data(), W, out.silhouette_box, PixelBox{}, 0);
  colour.probability(rgb, roi, out.hand_probability.data(), W);
  int area = 0;
  PixelBox box{W, height_, -1, -1};
  for (int y = roi.y0; y <= roi.y1; ++y) {
    const uint8_t* p = out.hand_probability.data() + static_cast<std::ptrdiff_t>(y) * W;
    uint8_t* s = out.silhouette.data() + static_cast<std::ptrdiff_t>(y) * W;
    for (int x = roi.x0; x <= roi.x1; ++x) {
      if (p[x] < 128 || region.beyond_wrist(static_cast<float>(x), static_cast<float>(y))) continue;
      s[x] = 255;
      ++area;
      box.x0 = std::min(box.x0, x), box.y0 = std::min(box.y0, y);
      box.x1 = std::max(box.x1, x), box.y1 = std::max(box.y1, y);
    }
  }
  EdgeStatus status = EdgeStatus::kOk;
  out.silhouette_area = area;
  out.silhouette_box = area > 0 ? box : PixelBox{};
  if (area < params_.min_silhouette_area) {
    reset_outside<uint8_t>(out.silhouette.data(), W, out.silhouette_box, PixelBox{}, 0);
    out.silhouette_area = 0;
    out.silhouette_box = PixelBox{};
    status = EdgeStatus::kEmpty;
  }
  out.scene = true;
  out.background_level = 0.f;
  out.silhouette_threshold = 128;
  // (2)-(6) in the hand's box, thresholds from its own magnitudes.
  edges_in(grey, roi, 0.f, true, out);
  out.noise_sigma = 0.f;
  // Edges of the hand's outline separate hand colour from the rest: an edge
  // pixel is kept where the colour silhouette's boundary passes within 2 px
  // (its 5x5 neighbourhood holds P(hand) on both sides of 1/2, spanning at
  // least colour_edge_contrast); scene texture and creases inside the hand
  // are dropped, and so is the forearm beyond the wrist.
  if (params_.colour_edge_contrast > 0) {
    const int c = params_.colour_edge_contrast;
    int count = 0;
    for (int y = roi.y0; y <= roi.y1; ++y) {
      uint8_t* e = out.edge.data() + static_cast<std::ptrdiff_t>(y) * W;
      for (int x = roi.x0; x <= roi.x1; ++x) {
        if (e[x] == 0) continue;
        int lo = 255, hi = 0;
        for (int v = std::max(roi.y0, y - 2); v <= std::min(roi.y1, y + 2); ++v) {
          const uint8_t* p = out.hand_probability.data() + static_cast<std::ptrdiff_t>(v) * W;
          for (int u = std::max(roi.x0, x - 2); u <= std::min(roi.x1, x + 2); ++u) {
            lo = std::min<int>(lo, p[u]);
            hi = std::max<int>(hi, p[u]);
          }
        }
        if (hi < 128 || lo >= 128 || hi - lo < c || region.beyond_wrist(static_cast<float>(x), static_cast<float>(y)))
          e[x] = 0;
        else
          ++count;
      }
    }
    out.edge_count = count;
  }
  return status;
}

void EdgeExtractor::edges_in(const GreyView& image, const PixelBox& roi, float noise_sigma, bool from_roi,
                             EdgeMaps& out) noexcept {
  const bool simd = path_ == KernelPath::kSimd;
  const int W = width_;
  reset_outside<uint8_t>(out.smooth.data(), W, out.roi, roi, 0);
  reset_outside<int16_t>(out.gx.data(), W, out.roi, roi, 0);
  reset_outside<int16_t>(out.gy.data(), W, out.roi, roi, 0);
  reset_outside<uint16_t>(out.magnitude.data(), W, out.roi, roi, 0);
  reset_outside<uint8_t>(out.edge.data(), W, out.roi, roi, 0);
  out.roi = roi;

  // (3) Smoothing, (4) gradient.
  if (simd) {
    gaussian5_simd(image.data, image.stride, out.smooth.data(), W, roi, scratch_);
    sobel3_simd(out.smooth.data(), W, out.gx.data(), out.gy.data(), out.magnitude.data(), W, roi, scratch_);
  } else {
    gaussian5_scalar(image.data, image.stride, out.smooth.data(), W, roi, scratch_);
    sobel3_scalar(out.smooth.data(), W, out.gx.data(), out.gy.data(), out.magnitude.data(), W, roi, scratch_);
  }

  // (5) Canny with thresholds from the noise estimate, or (real scenes) from
  // the quantile of the roi's magnitudes (bins of 8).
  int low = 0, high = 0;
  if (from_roi) {
    histogram_.fill(0);
    uint64_t total = 0;
    for (int y = roi.y0; y <= roi.y1; ++y) {
      const uint16_t* m = out.magnitude.data() + static_cast<std::ptrdiff_t>(y) * W;
      for (int x = roi.x0; x <= roi.x1; ++x) ++histogram_[std::min<std::size_t>(255, m[x] >> 3)];
      total += static_cast<uint64_t>(roi.x1 - roi.x0 + 1);
    }
    const double want = std::clamp(static_cast<double>(params_.scene_edge_quantile), 0.0, 1.0) * static_cast<double>(total);
    uint64_t cumulative = 0;
    int bin = 255;
    for (int b = 0; b < 256; ++b) {
      cumulative += histogram_[static_cast<std::size_t>(b)];
      if (static_cast<double>(cumulative) >= want) {
        bin = b;
        break;
      }
    }
    high = std::max(params_.edge_high_min, 8 * bin + 4);
    low = std::max(params_.edge_low_min,
                   static_cast<int>(std::lround(std::clamp(params_.scene_low_ratio, 0.f, 1.f) * static_cast<float>(high))));
    high = std::max(high, low);
  } else {
    const double gradient_noise = kGradientNoiseGain * noise_sigma;
    low = std::max(params_.edge_low_min, static_cast<int>(std::lround(params_.edge_low_sigmas * gradient_noise)));
    high = std::max({low, params_.edge_high_min, static_cast<int>(std::lround(params_.edge_high_sigmas * gradient_noise))});
  }
  const CannyResult canny =
      simd ? canny_simd(out.gx.data(), out.gy.data(), out.magnitude.data(), W, roi, low, high, out.edge.data(), scratch_)
           : canny_scalar(out.gx.data(), out.gy.data(), out.magnitude.data(), W, roi, low, high, out.edge.data(),
                          scratch_);
  out.edge_count = canny.count;
  out.edge_low = low;
  out.edge_high = high;

  // (6) Distance transform around the edges (beyond the cap all is capped).
  // Consumers that search along normals only (the default palm ICP and the
  // likelihood) switch it off: it is most of this stage's cost.
  const PixelBox dist_box = params_.distance_transform
                                ? grown(canny.edge_box, static_cast<int>(std::floor(params_.max_distance)), W, height_)
                                : PixelBox{};
  reset_outside<float>(out.distance.data(), W, out.distance_box, dist_box, out.max_distance);
  reset_outside<int32_t>(out.nearest.data(), W, out.distance_box, dist_box, -1);
  out.distance_box = dist_box;
  if (!dist_box.empty()) {
    if (simd)
      distance_transform_simd(out.edge.data(), W, dist_box, out.max_distance, out.distance.data(), out.nearest.data(),
                              scratch_);
    else
      distance_transform_scalar(out.edge.data(), W, dist_box, out.max_distance, out.distance.data(),
                                out.nearest.data(), scratch_);
  }
}

}  // namespace handcap::kernels
