// Image codecs on the libraries that do the job (libpng 1.6, libjpeg-turbo),
// without OpenCV's imgcodecs (whose dependencies - GDAL, OpenEXR, ... - cost
// every process ~0.5 s in the dynamic loader):
//   - decoding to 8-bit grey or RGB straight into a caller's buffer: PNG (grey,
//     grey+alpha, RGB, RGBA, palette; 1/2/4/8-bit), JPEG (grey, YCbCr, RGB,
//     CMYK), binary PGM/PPM/PBM (P4/P5/P6, maxval <= 255) and uncompressed BMP
//     (1/4/8-bit palette, 24/32-bit);
//   - encoding PNG (8-bit grey, 16-bit grey, 8-bit BGR/RGB) and JPEG (8-bit
//     grey, BGR/RGB) into a byte vector.
//
// Colour becomes grey with the weights and the rounding of OpenCV's
// cvtColor(BGR2GRAY) on 8-bit data, (9798 R + 19235 G + 3735 B + 2^14) >> 15
// (BT.601 luma 0.299/0.587/0.114 in 15-bit fixed point), so a frame decoded
// here equals cvtColor of the colour frame. JPEG is the exception: libjpeg
// hands out its luma plane (Y of YCbCr, the same BT.601 weights, computed by
// the encoder), which is also what the OpenCV decoder gave before and avoids
// upsampling the chroma planes only to throw them away. Alpha and tRNS
// transparency are ignored (frames are taken as stored, not composited).
//
// RGB (a target with channels = 3): R, G, B bytes per pixel as stored; grey
// images replicate their level to the three channels, palettes are looked up,
// alpha is dropped; JPEG asks libjpeg for JCS_RGB (its own YCbCr -> RGB and
// chroma upsampling), CMYK/YCCK as for grey. rgb_to_grey() of an RGB frame is
// then the grey frame exactly for PNG, PNM and BMP; for JPEG it may differ from
// the luma plane by a level (libjpeg's rounding in its colour conversion).
//
// Errors are a status and a static reason string; nothing here throws. The
// libpng/libjpeg error handlers longjmp back to the decode/encode function that
// set them up; that function keeps no C++ object with a destructor alive across
// the setjmp, so the jump skips no destructor.
//
// Allocation (the hot path of the file sources calls GreyDecoder::decode once
// per frame): configure() sizes every buffer. PNG decoding then allocates
// nothing: libpng's own state (png_struct, zlib's inflate window, row buffers)
// comes from an arena owned by the decoder, reset per image (a larger-than-
// expected request falls back to malloc). JPEG decoding creates a fresh
// decompressor per image (a reused one would lend an image the tables of the
// images before it) and libjpeg takes its per-image working memory (Huffman
// tables, IDCT row buffers, about 20-60 KiB) from malloc, freed at the end of
// the image. Interlaced colour PNGs need the whole colour image
// before the last pass: the decoder grows a colour buffer to that size the
// first time it meets one (once, not per frame). PNM and BMP decode in place.
#pragma once

#include <cstddef>
#include <cstdint>
#include <memory>
#include <vector>

namespace handcap::platform::image {

enum class CodecStatus : uint8_t {
  kOk,
  kNotAnImage,    // no PNG/JPEG/PNM/BMP signature
  kUnsupported,   // a layout this module does not read or write (16-bit input, ASCII PNM, RLE BMP, ...)
  kSizeMismatch,  // the encoded image is not the size of the destination
  kCorruptData,   // the decoder failed: bad header fields, bad compressed data, data ends early
  kBadArgument,   // caller error: null buffer, non-positive size, stride too small, bad option
  kOutOfMemory,
};

const char* to_string(CodecStatus status) noexcept;

// The outcome of a codec call: a status and a static reason (never freed,
// never formatted), e.g. {kCorruptData, "PNG: corrupt image data"}.
struct CodecResult {
  CodecStatus status = CodecStatus::kOk;
  const char* reason = "";
  bool ok() const noexcept { return status == CodecStatus::kOk; }
};

enum class ImageFormat : uint8_t { kUnknown, kPng, kJpeg, kPnm, kBmp };

// The format by signature (the content, not the file name, decides).
ImageFormat detect_format(const uint8_t* data, size_t size) noexcept;

// Where a decoder writes: `height` rows of `width` pixels of `channels` bytes
// (1: grey; 3: R, G, B), `stride` bytes apart (stride >= channels * width).
// Borrowed for the duration of the call.
struct GreyTarget {
  uint8_t* data = nullptr;
  int width = 0;
  int height = 0;
  std::ptrdiff_t stride = 0;
  int channels = 1;  // 1 or 3 (kBadArgument otherwise)
};

// Decodes PNG, JPEG, PNM and BMP into 8-bit grey or RGB (the target's
// channels). One decoder per thread (it owns scratch memory and a libjpeg
// decompressor); reuse it across frames.
//
// Lifecycle: configure(max_width) once (allocates), then decode() per image
// (noexcept; allocations as described in the file comment). An unconfigured
// decoder configures itself on first use (for tools; the hot path configures).
class GreyDecoder {
 public:
  GreyDecoder();
  ~GreyDecoder();
  GreyDecoder(const GreyDecoder&) = delete;
  GreyDecoder& operator=(const GreyDecoder&) = delete;

  // Sizes the colour row scratch for images up to `max_width` pixels wide and
  // the libpng arena. Throws std::bad_alloc.
  void configure(int max_width);

  // Decodes the image in `data` into `dst`, whose size must equal the image's
  // (kSizeMismatch otherwise, before any pixel is written).
  CodecResult decode(const uint8_t* data, size_t size, const GreyTarget& dst) noexcept;

  // The per-format entry points decode() dispatches to.
  CodecResult decode_png(const uint8_t* data, size_t size, const GreyTarget& dst) noexcept;
  CodecResult decode_jpeg(const uint8_t* data, size_t size, const GreyTarget& dst) noexcept;
  CodecResult decode_pnm(const uint8_t* data, size_t size, const GreyTarget& dst) noexcept;
  CodecResult decode_bmp(const uint8_t* data, size_t size, const GreyTarget& dst) noexcept;

  // Bytes libpng asked for beyond the arena in the last PNG decode (0 when the
  // arena held it all; tests and the docs' allocation claim rest on this).
  size_t last_png_heap_bytes() const noexcept;

  // Opaque outside platform/image (codec_state.hpp): libjpeg decompressor,
  // libpng arena, scratch rows.
  struct State;

 private:
  std::unique_ptr<State> state_;
  bool ensure_scratch(int width) noexcept;
};

// Pixel layouts the encoders take. kGrey16 samples are host-order uint16_t.
enum class PixelLayout : uint8_t { kGrey8, kGrey16, kBgr8, kRgb8 };

// A borrowed image to encode: `height` rows, `stride` bytes apart.
struct ImageView {
  const void* data = nullptr;
  int width = 0;
  int height = 0;
  std::ptrdiff_t stride = 0;
  PixelLayout layout = PixelLayout::kGrey8;
};

struct PngWriteOptions {
  // zlib level: 0 stores, 1 fastest .. 9 smallest. With the default filter
  // choice libpng picks a filter per row (best compression for photos).
  int compression_level = 3;
  // SUB filter on every row and zlib's Z_RLE strategy: about twice as fast and
  // somewhat larger (OpenCV imwrite's choice when given no parameters).
  bool fast = false;
};

struct JpegWriteOptions {
  int quality = 95;  // 1..100, libjpeg's quality scaling of the standard tables
};

// Encodes into `out` (replaced). The PNG stream is the one libpng writes with
// default settings (IHDR, IDAT chunks of 8 KiB, IEND; no ancillary chunks), so
// the same pixels give the same bytes. Allocates `out`; for tools, not for
// per-frame paths.
CodecResult encode_png(const ImageView& image, const PngWriteOptions& options, std::vector<uint8_t>& out) noexcept;
CodecResult encode_jpeg(const ImageView& image, const JpegWriteOptions& options, std::vector<uint8_t>& out) noexcept;

// Grey of a packed RGB frame (stride 3*w) into `grey` (stride w): cvtColor
// RGB2GRAY, whose 8-bit result is detail::grey_of(), so the grey of a PNG, PNM
// or BMP decoded as RGB equals that image decoded as grey. No allocation.
void rgb_to_grey(const uint8_t* rgb, int w, int h, uint8_t* grey) noexcept;

namespace detail {
// cvtColor(BGR2GRAY)'s 8-bit formula (see the file comment).
inline constexpr uint32_t kGreyR = 9798, kGreyG = 19235, kGreyB = 3735, kGreyShift = 15;
inline uint8_t grey_of(uint32_t r, uint32_t g, uint32_t b) noexcept {
  return static_cast<uint8_t>((r * kGreyR + g * kGreyG + b * kGreyB + (1u << (kGreyShift - 1))) >> kGreyShift);
}
}  // namespace detail

}  // namespace handcap::platform::image
