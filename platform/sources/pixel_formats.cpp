#include "platform/sources/pixel_formats.hpp"

#include <cstring>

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

}  // namespace handcap::platform
