// Grey from camera pixel layouts: the luma (Y) samples are the grey image, so
// every conversion is a strided copy (no colour maths); and RGB through
// cv::cvtColor for colour mode. Shared by the V4L2 and libcamera sources.
// `src_stride` is the driver's bytes per line (>= the packed row), dst is
// width x height with stride = width.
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

// RGB from camera pixel layouts (colour mode): OpenCV's cvtColor conversions,
// BT.601 limited-range YUV as its COLOR_YUV2RGB_* codes define it.
enum class RgbSource : uint8_t {
  kNone,  // no RGB from this layout (e.g. VYUY, NV16: no cvtColor code)
  kGrey,  // 8-bit grey plane, replicated (V4L2 GREY, libcamera R8)
  kYuyv,  // packed 4:2:2 (V4L2 and libcamera YUYV)
  kYvyu,  // packed 4:2:2, V before U
  kUyvy,  // packed 4:2:2, chroma first
  kNv12,  // Y plane + interleaved U,V plane at half height (4:2:0)
  kNv21,  // Y plane + interleaved V,U plane
};

// Bytes the chroma plane of a complete frame occupies (0: no chroma plane).
constexpr size_t chroma_frame_bytes(RgbSource source, int width, int height, size_t chroma_stride) noexcept {
  return (source != RgbSource::kNv12 && source != RgbSource::kNv21) || height <= 0
             ? 0
             : chroma_stride * static_cast<size_t>((height + 1) / 2 - 1) + 2 * static_cast<size_t>((width + 1) / 2);
}

// One frame to packed RGB (dst stride 3 * width). `luma` is plane 0 (every
// layout; the whole frame for the packed ones) with `luma_stride` bytes a row;
// `chroma` the second plane of NV12/NV21 (ignored otherwise). The caller has
// checked the planes hold a complete frame (packed_frame_bytes,
// chroma_frame_bytes). False for kNone (dst untouched). No allocation.
bool rgb_from_camera(RgbSource source, const uint8_t* luma, size_t luma_stride, const uint8_t* chroma,
                     size_t chroma_stride, uint8_t* dst, int width, int height) noexcept;

// One conversion of a black width x height frame (configure time: allocates
// its scratch frames; throws std::bad_alloc). cvtColor runs large frames on
// OpenCV's thread pool, which starts (and allocates) on its first parallel
// loop: done here, that happens before the first frame rather than in it (a
// worker may still allocate once, the first time it joins a conversion).
void warm_up_rgb_from_camera(RgbSource source, int width, int height);

}  // namespace handcap::platform
