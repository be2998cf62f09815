// Grey from camera pixel layouts: the luma (Y) samples are the grey image, so
// every conversion is a strided copy (no colour maths). Shared by the V4L2 and
// libcamera sources. `src_stride` is the driver's bytes per line (>= the
// packed row), dst is width x height with stride = width.
#pragma once

#include <cstddef>
#include <cstdint>

namespace handcap::platform {

enum class PackedLayout : uint8_t {
  kGrey,  // 8-bit luma plane (V4L2 GREY, libcamera R8, Y plane of NV12/YUV420/NV16...)
  kYuyv,  // packed 4:2:2, Y at even bytes (YUYV, YVYU)
  kUyvy,  // packed 4:2:2, Y at odd bytes (UYVY, VYUY)
};

// Bytes one row needs in `layout` (the minimum stride).
constexpr size_t packed_row_bytes(PackedLayout layout, int width) noexcept {
  return layout == PackedLayout::kGrey ? static_cast<size_t>(width) : 2 * static_cast<size_t>(width);
}

// Bytes the last row ends at: what a buffer must hold for a complete frame.
constexpr size_t packed_frame_bytes(PackedLayout layout, int width, int height, size_t stride) noexcept {
  return height <= 0 ? 0 : stride * static_cast<size_t>(height - 1) + packed_row_bytes(layout, width);
}

void grey_from_grey(const uint8_t* src, size_t src_stride, uint8_t* dst, int width, int height) noexcept;
void grey_from_yuyv(const uint8_t* src, size_t src_stride, uint8_t* dst, int width, int height) noexcept;
void grey_from_uyvy(const uint8_t* src, size_t src_stride, uint8_t* dst, int width, int height) noexcept;
void grey_from_packed(PackedLayout layout, const uint8_t* src, size_t src_stride, uint8_t* dst, int width,
                      int height) noexcept;

}  // namespace handcap::platform
