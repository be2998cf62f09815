#include "platform/sources/pixel_formats.hpp"

#include <cstring>
#include <vector>

#include <opencv2/core.hpp>
#include <opencv2/imgproc.hpp>

namespace handcap::platform {

namespace {

// Y is every other byte starting at `offset`. The loop is a stride-2 gather the
// compiler vectorises; it runs once per frame at memory speed.
void luma_every_other(const uint8_t* src, size_t src_stride, uint8_t* dst, int width, int height,
                      int offset) noexcept {
  for (int y = 0; y < height; ++y) {
    const uint8_t* in = src + static_cast<size_t>(y) * src_stride + offset;
    uint8_t* out = dst + static_cast<size_t>(y) * static_cast<size_t>(width);
    for (int x = 0; x < width; ++x) out[x] = in[2 * x];
  }
}

}  // namespace

void grey_from_grey(const uint8_t* src, size_t src_stride, uint8_t* dst, int width, int height) noexcept {
  const auto w = static_cast<size_t>(width);
  if (src_stride == w) {
    std::memcpy(dst, src, w * static_cast<size_t>(height));
    return;
  }
  for (int y = 0; y < height; ++y) std::memcpy(dst + static_cast<size_t>(y) * w, src + static_cast<size_t>(y) * src_stride, w);
}

void grey_from_yuyv(const uint8_t* src, size_t src_stride, uint8_t* dst, int width, int height) noexcept {
  luma_every_other(src, src_stride, dst, width, height, 0);
}

void grey_from_uyvy(const uint8_t* src, size_t src_stride, uint8_t* dst, int width, int height) noexcept {
  luma_every_other(src, src_stride, dst, width, height, 1);
}

void grey_from_packed(PackedLayout layout, const uint8_t* src, size_t src_stride, uint8_t* dst, int width,
                      int height) noexcept {
  switch (layout) {
    case PackedLayout::kGrey: grey_from_grey(src, src_stride, dst, width, height); return;
    case PackedLayout::kYuyv: grey_from_yuyv(src, src_stride, dst, width, height); return;
    case PackedLayout::kUyvy: grey_from_uyvy(src, src_stride, dst, width, height); return;
  }
}

bool rgb_from_camera(RgbSource source, const uint8_t* luma, size_t luma_stride, const uint8_t* chroma,
                     size_t chroma_stride, uint8_t* dst, int width, int height) noexcept {
  if (source == RgbSource::kNone || luma == nullptr || dst == nullptr || width <= 0 || height <= 0) return false;
  try {
    // Headers over the caller's bytes; dst has the right size and type, so
    // cvtColor writes in place.
    cv::Mat rgb(height, width, CV_8UC3, dst);
    auto* y = const_cast<uint8_t*>(luma);
    switch (source) {
      case RgbSource::kNone: return false;
      case RgbSource::kGrey:
        cv::cvtColor(cv::Mat(height, width, CV_8UC1, y, luma_stride), rgb, cv::COLOR_GRAY2RGB);
        break;
      case RgbSource::kYuyv:
      case RgbSource::kYvyu:
      case RgbSource::kUyvy: {
        const int code = source == RgbSource::kYuyv   ? cv::COLOR_YUV2RGB_YUYV
                         : source == RgbSource::kYvyu ? cv::COLOR_YUV2RGB_YVYU
                                                      : cv::COLOR_YUV2RGB_UYVY;
        cv::cvtColor(cv::Mat(height, width, CV_8UC2, y, luma_stride), rgb, code);
        break;
      }
      case RgbSource::kNv12:
      case RgbSource::kNv21:
        if (chroma == nullptr) return false;
        cv::cvtColorTwoPlane(cv::Mat(height, width, CV_8UC1, y, luma_stride),
                             cv::Mat((height + 1) / 2, (width + 1) / 2, CV_8UC2, const_cast<uint8_t*>(chroma),
                                     chroma_stride),
                             rgb, source == RgbSource::kNv12 ? cv::COLOR_YUV2RGB_NV12 : cv::COLOR_YUV2RGB_NV21);
        break;
    }
    return rgb.data == dst;
  } catch (...) {
    return false;  // a size OpenCV refuses (odd sizes for 4:2:x)
  }
}

void warm_up_rgb_from_camera(RgbSource source, int width, int height) {
  if (source == RgbSource::kNone || width <= 0 || height <= 0) return;
  const auto w = static_cast<size_t>(width), h = static_cast<size_t>(height);
  const bool packed = source == RgbSource::kYuyv || source == RgbSource::kYvyu || source == RgbSource::kUyvy;
  const size_t luma_stride = packed ? 2 * w : w;
  const std::vector<uint8_t> luma(luma_stride * h, 16), chroma(w * ((h + 1) / 2), 128);
  std::vector<uint8_t> rgb(3 * w * h);
  rgb_from_camera(source, luma.data(), luma_stride, chroma.data(), w, rgb.data(), width, height);
}

}  // namespace handcap::platform
