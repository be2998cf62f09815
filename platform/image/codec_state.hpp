// Private to platform/image: the state a GreyDecoder owns (scratch rows, the
// libpng arena, the libjpeg decompressor) and the helpers its codec
// files share. Not part of the module's interface.
#pragma once

#include <csetjmp>
#include <cstddef>
#include <cstdint>
#include <cstdio>  // jpeglib.h needs FILE and size_t first
#include <vector>

#include <jpeglib.h>

#include "platform/image/image_codecs.hpp"

namespace handcap::platform::image::detail {

// Bump allocator for libpng's (and zlib's) allocations during one PNG decode.
// libpng frees everything when the read struct is destroyed, so reset() at the
// start of each decode reclaims the whole block; requests that do not fit go
// to malloc and are counted (heap_bytes) and freed individually.
class PngArena {
 public:
  void configure(size_t bytes);
  void reset() noexcept {
    used_ = 0;
    heap_bytes_ = 0;
  }
  void* allocate(size_t bytes) noexcept;
  void release(void* p) noexcept;
  size_t heap_bytes() const noexcept { return heap_bytes_; }

 private:
  std::vector<std::max_align_t> block_;
  size_t capacity_ = 0, used_ = 0, heap_bytes_ = 0;
};

// libjpeg reports fatal errors through error_exit, which must not return:
// it longjmps to `jump`, set by the function driving the decompressor.
struct JpegErrorManager {
  jpeg_error_mgr pub;  // first member: libjpeg sees a jpeg_error_mgr*
  std::jmp_buf jump;
};

void install_jpeg_error_handlers(JpegErrorManager& err) noexcept;

// A destination the decoders can write: non-null, positive size, 1 or 3
// channels, stride >= channels * width.
inline bool valid_target(const GreyTarget& t) noexcept {
  return t.data != nullptr && t.width > 0 && t.height > 0 && (t.channels == 1 || t.channels == 3) &&
         t.stride >= static_cast<std::ptrdiff_t>(t.channels) * t.width;
}
inline bool rgb_target(const GreyTarget& t) noexcept { return t.channels == 3; }
inline uint8_t* target_row(const GreyTarget& t, int y) noexcept { return t.data + static_cast<std::ptrdiff_t>(y) * t.stride; }

// Row layouts the decoders turn into grey or RGB (libpng, libjpeg and BMP hand
// out different channel orders).
enum class RowLayout : uint8_t { kGrey, kGreyAlpha, kRgb, kRgba, kBgr, kBgrx, kInvertedCmyk };

// One row of `width` pixels in `layout` to grey with grey_of() (alpha and the
// fourth BMP byte ignored). Inverted CMYK (Adobe's JPEG convention, 255 = no
// ink) becomes RGB as R = K - (255 - C) K / 256, as OpenCV's JPEG decoder did.
void row_to_grey(const uint8_t* in, RowLayout layout, int width, uint8_t* out) noexcept;
// The same row to packed RGB (3 * width bytes): grey replicated, alpha and the
// fourth BMP byte dropped, BGR swapped (cvtColor), inverted CMYK as above.
void row_to_rgb(const uint8_t* in, RowLayout layout, int width, uint8_t* out) noexcept;
// Writes one decoded row to the target's row y in its layout (grey or RGB).
inline void row_to_target(const uint8_t* in, RowLayout layout, const GreyTarget& t, int y) noexcept {
  uint8_t* out = target_row(t, y);
  if (rgb_target(t))
    row_to_rgb(in, layout, t.width, out);
  else
    row_to_grey(in, layout, t.width, out);
}

inline constexpr CodecResult kBadTarget{CodecStatus::kBadArgument, "destination buffer is null or too small"};
inline constexpr CodecResult kNoMemory{CodecStatus::kOutOfMemory, "out of memory for the decoder's scratch buffers"};

}  // namespace handcap::platform::image::detail

namespace handcap::platform::image {

struct GreyDecoder::State {
  int max_width = 0;
  // One decoded colour row (up to 4 bytes per pixel: RGBA, CMYK, BGRX).
  std::vector<uint8_t> row;
  // A whole interlaced colour PNG (its passes fill rows out of order); grown
  // on first need only.
  std::vector<uint8_t> interlaced;
  detail::PngArena png_arena;
  detail::JpegErrorManager jpeg_error{};
  jpeg_decompress_struct jpeg{};
  bool jpeg_created = false;

  ~State();
};

namespace detail {
// Destroys the decompressor (if any) and creates a fresh one. False when
// libjpeg is out of memory (no decompressor then; jpeg_created false).
bool renew_jpeg_decompressor(GreyDecoder::State& s) noexcept;
}  // namespace detail

}  // namespace handcap::platform::image
