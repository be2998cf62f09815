// GreyDecoder's lifecycle and format dispatch, the libpng arena and the libjpeg
// error manager (the codecs themselves: png_codec.cpp, jpeg_codec.cpp,
// raw_codecs.cpp).
#include <algorithm>
#include <cstdlib>
#include <cstring>
#include <new>

#include <opencv2/core.hpp>
#include <opencv2/imgproc.hpp>

#include "platform/image/codec_state.hpp"

#include <jerror.h>

namespace handcap::platform::image {

namespace detail {

void PngArena::configure(size_t bytes) {
  block_.assign((bytes + sizeof(std::max_align_t) - 1) / sizeof(std::max_align_t), std::max_align_t{});
  capacity_ = block_.size() * sizeof(std::max_align_t);
  reset();
}

void* PngArena::allocate(size_t bytes) noexcept {
  constexpr size_t kAlign = alignof(std::max_align_t);
  const size_t rounded = (bytes + kAlign - 1) / kAlign * kAlign;
  if (rounded >= bytes && capacity_ - used_ >= rounded) {
    void* p = reinterpret_cast<uint8_t*>(block_.data()) + used_;
    used_ += rounded;
    return p;
  }
  heap_bytes_ += bytes;
  return std::malloc(bytes);
}

void PngArena::release(void* p) noexcept {
  const auto* base = reinterpret_cast<const uint8_t*>(block_.data());
  const auto* q = static_cast<const uint8_t*>(p);
  // Inside the block: reclaimed by the next reset(). Comparing through
  // uintptr_t: p may point into another object.
  const auto a = reinterpret_cast<uintptr_t>(q), lo = reinterpret_cast<uintptr_t>(base);
  if (p != nullptr && (a < lo || a >= lo + capacity_)) std::free(p);
}

namespace {

[[noreturn]] void jpeg_error_exit(j_common_ptr cinfo) {
  auto* err = reinterpret_cast<JpegErrorManager*>(cinfo->err);
  std::longjmp(err->jump, 1);
}

// Warnings are not printed: a frame source reports through its status, never
// on stderr. num_warnings counts those about corrupt entropy-coded data the
// decoder filled in (decode_jpeg refuses the image then); extraneous bytes
// before a marker, which many MJPEG cameras send, leave the picture whole and
// are not counted.
void jpeg_emit_message(j_common_ptr cinfo, int level) {
  if (level < 0 && cinfo->err->msg_code != JWRN_EXTRANEOUS_DATA) ++cinfo->err->num_warnings;
}

void jpeg_output_message(j_common_ptr) {}

}  // namespace

void install_jpeg_error_handlers(JpegErrorManager& err) noexcept {
  jpeg_std_error(&err.pub);
  err.pub.error_exit = jpeg_error_exit;
  err.pub.emit_message = jpeg_emit_message;
  err.pub.output_message = jpeg_output_message;
}

namespace {

// Adobe's inverted CMYK (255 = no ink) to RGB: R = K - (255 - C) K / 256.
void inverted_cmyk_to_rgb(const uint8_t* cmyk, uint32_t rgb[3]) noexcept {
  const uint32_t k = cmyk[3];
  for (int c = 0; c < 3; ++c) rgb[c] = k - ((255 - uint32_t{cmyk[c]}) * k >> 8);
}

// cvtColor over one row: Mat headers on the caller's bytes (the destination has
// the right size and type, so cvtColor writes in place and allocates nothing).
void cvt_row(const uint8_t* in, int in_channels, int width, int code, uint8_t* out) noexcept {
  try {
    const cv::Mat src(1, width, CV_8UC(in_channels), const_cast<uint8_t*>(in));
    cv::Mat dst(1, width, CV_8UC3, out);
    cv::cvtColor(src, dst, code);
  } catch (...) {
    // Only on a caller error (sizes are checked before): the row is left as is.
  }
}

}  // namespace

void row_to_grey(const uint8_t* in, RowLayout layout, int width, uint8_t* out) noexcept {
  switch (layout) {
    case RowLayout::kGrey:
      std::memcpy(out, in, static_cast<size_t>(width));
      return;
    case RowLayout::kGreyAlpha:
      for (int x = 0; x < width; ++x) out[x] = in[2 * x];
      return;
    case RowLayout::kRgb:
      for (int x = 0; x < width; ++x, in += 3) out[x] = grey_of(in[0], in[1], in[2]);
      return;
    case RowLayout::kRgba:
      for (int x = 0; x < width; ++x, in += 4) out[x] = grey_of(in[0], in[1], in[2]);
      return;
    case RowLayout::kBgr:
      for (int x = 0; x < width; ++x, in += 3) out[x] = grey_of(in[2], in[1], in[0]);
      return;
    case RowLayout::kBgrx:
      for (int x = 0; x < width; ++x, in += 4) out[x] = grey_of(in[2], in[1], in[0]);
      return;
    case RowLayout::kInvertedCmyk:
      for (int x = 0; x < width; ++x, in += 4) {
        uint32_t rgb[3];
        inverted_cmyk_to_rgb(in, rgb);
        out[x] = grey_of(rgb[0], rgb[1], rgb[2]);
      }
      return;
  }
}

void row_to_rgb(const uint8_t* in, RowLayout layout, int width, uint8_t* out) noexcept {
  switch (layout) {
    case RowLayout::kGrey: cvt_row(in, 1, width, cv::COLOR_GRAY2RGB, out); return;
    case RowLayout::kGreyAlpha:
      for (int x = 0; x < width; ++x, in += 2, out += 3) out[0] = out[1] = out[2] = in[0];
      return;
    case RowLayout::kRgb: std::memcpy(out, in, 3 * static_cast<size_t>(width)); return;
    case RowLayout::kRgba: cvt_row(in, 4, width, cv::COLOR_RGBA2RGB, out); return;
    case RowLayout::kBgr: cvt_row(in, 3, width, cv::COLOR_BGR2RGB, out); return;
    case RowLayout::kBgrx: cvt_row(in, 4, width, cv::COLOR_BGRA2RGB, out); return;
    case RowLayout::kInvertedCmyk:
      for (int x = 0; x < width; ++x, in += 4, out += 3) {
        uint32_t rgb[3];
        inverted_cmyk_to_rgb(in, rgb);
        for (int c = 0; c < 3; ++c) out[c] = static_cast<uint8_t>(rgb[c]);
      }
      return;
  }
}

}  // namespace detail

namespace {

// jpeg_create_decompress can fail (out of memory) and then longjmps: kept in a
// function of its own with nothing but the state pointer live across setjmp.
bool create_jpeg_decompressor(GreyDecoder::State* s) noexcept {
  detail::install_jpeg_error_handlers(s->jpeg_error);
  s->jpeg.err = &s->jpeg_error.pub;
  if (setjmp(s->jpeg_error.jump)) return false;
  jpeg_create_decompress(&s->jpeg);
  return true;
}

}  // namespace

bool detail::renew_jpeg_decompressor(GreyDecoder::State& s) noexcept {
  if (s.jpeg_created) jpeg_destroy_decompress(&s.jpeg);
  s.jpeg = jpeg_decompress_struct{};
  s.jpeg_created = create_jpeg_decompressor(&s);
  return s.jpeg_created;
}

GreyDecoder::State::~State() {
  if (jpeg_created) jpeg_destroy_decompress(&jpeg);
}

GreyDecoder::GreyDecoder() : state_(std::make_unique<State>()) {}
GreyDecoder::~GreyDecoder() = default;

void GreyDecoder::configure(int max_width) {
  if (max_width <= 0) max_width = 1;
  State& s = *state_;
  const size_t row_bytes = 4 * static_cast<size_t>(max_width) + 64;
  s.row.assign(row_bytes, 0);
  // libpng's struct (~1.5 KiB) and info (~0.5 KiB), zlib's inflate state
  // (~7 KiB) and 32 KiB window, the 8 KiB IDAT read buffer, a palette, and two
  // rows of up to 8 bytes per pixel (before the strip/expand transforms).
  s.png_arena.configure((size_t{96} << 10) + 4 * (8 * static_cast<size_t>(max_width) + 64));
  if (!s.jpeg_created) {
    if (!create_jpeg_decompressor(&s)) throw std::bad_alloc();
    s.jpeg_created = true;
  }
  s.max_width = max_width;
}

bool GreyDecoder::ensure_scratch(int width) noexcept {
  if (state_->jpeg_created && width <= state_->max_width) return true;
  try {
    configure(std::max(width, state_->max_width));
  } catch (...) {
    return false;
  }
  return true;
}

size_t GreyDecoder::last_png_heap_bytes() const noexcept { return state_->png_arena.heap_bytes(); }

ImageFormat detect_format(const uint8_t* data, size_t size) noexcept {
  static constexpr uint8_t kPng[8] = {0x89, 'P', 'N', 'G', '\r', '\n', 0x1a, '\n'};
  if (data == nullptr) return ImageFormat::kUnknown;
  if (size >= 8 && std::memcmp(data, kPng, 8) == 0) return ImageFormat::kPng;
  if (size >= 3 && data[0] == 0xff && data[1] == 0xd8 && data[2] == 0xff) return ImageFormat::kJpeg;
  if (size >= 2 && data[0] == 'P' && data[1] >= '1' && data[1] <= '6') return ImageFormat::kPnm;
  if (size >= 2 && data[0] == 'B' && data[1] == 'M') return ImageFormat::kBmp;
  return ImageFormat::kUnknown;
}

CodecResult GreyDecoder::decode(const uint8_t* data, size_t size, const GreyTarget& dst) noexcept {
  if (data == nullptr || size == 0) return {CodecStatus::kBadArgument, "no encoded bytes"};
  if (!detail::valid_target(dst))
    return {CodecStatus::kBadArgument, "destination buffer is null, not 1 or 3 channels, or its stride is too small"};
  switch (detect_format(data, size)) {
    case ImageFormat::kPng: return decode_png(data, size, dst);
    case ImageFormat::kJpeg: return decode_jpeg(data, size, dst);
    case ImageFormat::kPnm: return decode_pnm(data, size, dst);
    case ImageFormat::kBmp: return decode_bmp(data, size, dst);
    case ImageFormat::kUnknown: break;
  }
  return {CodecStatus::kNotAnImage, "not an image (PNG, JPEG, PGM/PPM or BMP expected)"};
}

void rgb_to_grey(const uint8_t* rgb, int w, int h, uint8_t* grey) noexcept {
  if (rgb == nullptr || grey == nullptr || w <= 0 || h <= 0) return;
  try {
    const cv::Mat src(h, w, CV_8UC3, const_cast<uint8_t*>(rgb));
    cv::Mat dst(h, w, CV_8UC1, grey);
    cv::cvtColor(src, dst, cv::COLOR_RGB2GRAY);
  } catch (...) {
    // Headers over valid buffers of the stated size: cvtColor has nothing to refuse.
  }
}

const char* to_string(CodecStatus status) noexcept {
  switch (status) {
    case CodecStatus::kOk: return "ok";
    case CodecStatus::kNotAnImage: return "not an image";
    case CodecStatus::kUnsupported: return "unsupported";
    case CodecStatus::kSizeMismatch: return "size mismatch";
    case CodecStatus::kCorruptData: return "corrupt data";
    case CodecStatus::kBadArgument: return "bad argument";
    case CodecStatus::kOutOfMemory: return "out of memory";
  }
  return "unknown";
}

}  // namespace handcap::platform::image
