// PNG through libpng 1.6 (the classic row API; the simplified png_image API
// converts colour to grey in linear light, which would not match cvtColor).
//
// setjmp discipline: libpng reports errors by calling our error handler, which
// png_longjmp()s back to the setjmp of the phase function that is running
// (read_png_header, read_png_pixels, write_png_stream). Those functions hold
// only trivially destructible locals set before their setjmp, so the jump
// skips no destructor; the C++ containers they fill live in the caller.
#include <bit>
#include <cstring>

#include <png.h>
#include <zlib.h>

#include "platform/image/codec_state.hpp"

namespace handcap::platform::image {

namespace {

using detail::PngArena;

constexpr CodecResult kPngCorrupt{CodecStatus::kCorruptData, "PNG: corrupt image data (libpng failed)"};
constexpr CodecResult kPngShort{CodecStatus::kCorruptData, "PNG: data ends before the image does"};
constexpr CodecResult kPngSize{CodecStatus::kSizeMismatch, "PNG: image size differs from the destination"};
constexpr CodecResult kPngSixteen{CodecStatus::kUnsupported, "PNG: 16-bit samples (8-bit expected)"};
constexpr CodecResult kPngLayout{CodecStatus::kUnsupported, "PNG: unsupported pixel layout"};
constexpr CodecResult kPngNoMemory{CodecStatus::kOutOfMemory, "PNG: out of memory"};

// libpng must not print (a frame source reports through its status) and must
// not return from an error: jump back to the active phase function.
[[noreturn]] void png_error_handler(png_structp png, png_const_charp /*message*/) { png_longjmp(png, 1); }
void png_warning_handler(png_structp, png_const_charp) {}

png_voidp png_arena_malloc(png_structp png, png_alloc_size_t bytes) {
  return static_cast<PngArena*>(png_get_mem_ptr(png))->allocate(bytes);
}
void png_arena_free(png_structp png, png_voidp p) { static_cast<PngArena*>(png_get_mem_ptr(png))->release(p); }

// The encoded bytes being read; `short_read` tells a cut file from bad data.
struct PngSource {
  const uint8_t* data;
  size_t size;
  size_t pos;
  bool short_read;
};

void png_read_from_memory(png_structp png, png_bytep out, size_t bytes) {
  auto* src = static_cast<PngSource*>(png_get_io_ptr(png));
  if (bytes > src->size - src->pos) {
    src->short_read = true;
    png_error(png, "read past the end of the data");
  }
  std::memcpy(out, src->data + src->pos, bytes);
  src->pos += bytes;
}

// One decode: the libpng objects and what the header said.
struct PngDecodeJob {
  png_structp png;
  png_infop info;
  PngSource src;
  GreyTarget dst;
  png_uint_32 width, height;
  int channels;  // after the expand transforms: 1 grey, 2 grey+alpha, 3 RGB, 4 RGBA
  int passes;    // 7 for Adam7 interlacing, else 1
  CodecResult early;  // refusal found in the header (not an error of libpng)
};

// Phase 1: signature and chunks up to the first IDAT; sets up the transforms
// that bring every layout to 8 bits per channel. Returns false after a libpng
// error; job->early is set when the header is fine but not decodable here.
bool read_png_header(PngDecodeJob* job) noexcept {
  if (setjmp(png_jmpbuf(job->png))) return false;
  png_set_read_fn(job->png, &job->src, png_read_from_memory);
  // Decompressed ancillary chunks (zTXt, iCCP) larger than the encoded bytes
  // are skipped rather than inflated into libpng's memory (chunk lengths
  // themselves are checked by chunks_fit() before libpng starts).
  png_set_chunk_malloc_max(job->png, job->src.size);
  png_read_info(job->png, job->info);
  int depth = 0, colour = 0;
  png_get_IHDR(job->png, job->info, &job->width, &job->height, &depth, &colour, nullptr, nullptr, nullptr);
  if (job->width != static_cast<png_uint_32>(job->dst.width) || job->height != static_cast<png_uint_32>(job->dst.height)) {
    job->early = kPngSize;
    return true;
  }
  if (depth > 8) {
    job->early = kPngSixteen;
    return true;
  }
  // Palette -> RGB (or RGBA with tRNS), grey 1/2/4-bit -> 8-bit. Transparency
  // is dropped later with the alpha channel.
  if (colour == PNG_COLOR_TYPE_PALETTE) png_set_palette_to_rgb(job->png);
  if (colour == PNG_COLOR_TYPE_GRAY && depth < 8) png_set_expand_gray_1_2_4_to_8(job->png);
  const bool rgb = detail::rgb_target(job->dst);
  if (rgb) {
    // Every layout to 8-bit RGB: grey replicated, alpha (and with it the tRNS
    // expansion) stripped, so rows decode straight into the target.
    if (colour == PNG_COLOR_TYPE_GRAY || colour == PNG_COLOR_TYPE_GRAY_ALPHA) png_set_gray_to_rgb(job->png);
    png_set_strip_alpha(job->png);
  }
  job->passes = png_set_interlace_handling(job->png);
  png_read_update_info(job->png, job->info);
  job->channels = png_get_channels(job->png, job->info);
  const size_t row_bytes = png_get_rowbytes(job->png, job->info);
  if (png_get_bit_depth(job->png, job->info) != 8 || job->channels < 1 || job->channels > 4 ||
      (rgb && job->channels != 3) || row_bytes != static_cast<size_t>(job->channels) * job->width)
    job->early = kPngLayout;
  return true;
}

// Rows libpng writes straight into the target: grey into a grey target, RGB
// (after the transforms above) into an RGB one.
bool png_rows_direct(const PngDecodeJob& job) noexcept { return job.channels == job.dst.channels; }

detail::RowLayout png_row_layout(int channels) noexcept {
  return channels == 2 ? detail::RowLayout::kGreyAlpha
         : channels == 3 ? detail::RowLayout::kRgb
                         : detail::RowLayout::kRgba;
}

// Phase 2: the pixels. Rows in the target's layout go straight into the
// destination (libpng combines the interlace passes there too); colour rows for
// a grey target go through `row` (one row) or, interlaced, through `image` (the
// whole colour image), then to grey. Reads the chunks after the image data (CRC
// checks) like any decoder.
bool read_png_pixels(PngDecodeJob* job, uint8_t* row, uint8_t* image) noexcept {
  if (setjmp(png_jmpbuf(job->png))) return false;
  const int h = static_cast<int>(job->height), w = static_cast<int>(job->width);
  const size_t colour_row_bytes = static_cast<size_t>(job->channels) * job->width;
  for (int pass = 0; pass < job->passes; ++pass) {
    for (int y = 0; y < h; ++y) {
      if (png_rows_direct(*job)) {
        png_read_row(job->png, detail::target_row(job->dst, y), nullptr);
      } else if (image != nullptr) {
        png_read_row(job->png, image + static_cast<size_t>(y) * colour_row_bytes, nullptr);
      } else {
        png_read_row(job->png, row, nullptr);
        detail::row_to_grey(row, png_row_layout(job->channels), w, detail::target_row(job->dst, y));
      }
    }
  }
  if (image != nullptr) {
    for (int y = 0; y < h; ++y)
      detail::row_to_grey(image + static_cast<size_t>(y) * colour_row_bytes, png_row_layout(job->channels), w,
                          detail::target_row(job->dst, y));
  }
  png_read_end(job->png, nullptr);
  return true;
}

// True when every chunk from the signature up to IEND lies within the data.
// libpng allocates an ancillary chunk's buffer from its length field before it
// reads the data (a 400-byte file announcing a 600 MB tEXt chunk got a 600 MB
// allocation); a length beyond the data is refused here instead.
bool chunks_fit(const uint8_t* d, size_t size) noexcept {
  const auto be32 = [](const uint8_t* p) {
    return (uint32_t{p[0]} << 24) | (uint32_t{p[1]} << 16) | (uint32_t{p[2]} << 8) | uint32_t{p[3]};
  };
  size_t pos = 8;
  while (pos + 12 <= size) {
    const uint32_t length = be32(d + pos);
    if (length > size - pos - 12) return false;
    if (std::memcmp(d + pos + 4, "IEND", 4) == 0) return true;
    pos += 12 + length;
  }
  return false;
}

}  // namespace

CodecResult GreyDecoder::decode_png(const uint8_t* data, size_t size, const GreyTarget& dst) noexcept {
  if (data == nullptr || size == 0 || !detail::valid_target(dst)) return detail::kBadTarget;
  if (!chunks_fit(data, size)) return kPngShort;
  if (!ensure_scratch(dst.width)) return detail::kNoMemory;
  State& s = *state_;
  s.png_arena.reset();
  PngDecodeJob job{};
  job.src = {data, size, 0, false};
  job.dst = dst;
  job.passes = 1;
  job.png = png_create_read_struct_2(PNG_LIBPNG_VER_STRING, nullptr, png_error_handler, png_warning_handler,
                                     &s.png_arena, png_arena_malloc, png_arena_free);
  if (job.png == nullptr) return kPngNoMemory;
  job.info = png_create_info_struct(job.png);
  CodecResult result{};
  if (job.info == nullptr) {
    result = kPngNoMemory;
  } else if (!read_png_header(&job)) {
    result = job.src.short_read ? kPngShort : kPngCorrupt;
  } else if (!job.early.ok()) {
    result = job.early;
  } else {
    uint8_t* image = nullptr;
    if (!png_rows_direct(job) && job.passes > 1) {
      try {
        const size_t bytes = static_cast<size_t>(job.channels) * job.width * job.height;
        if (s.interlaced.size() < bytes) s.interlaced.resize(bytes);
        image = s.interlaced.data();
      } catch (...) {
        result = kPngNoMemory;
      }
    }
    if (result.ok() && !read_png_pixels(&job, s.row.data(), image)) result = job.src.short_read ? kPngShort : kPngCorrupt;
  }
  png_destroy_read_struct(&job.png, job.info ? &job.info : nullptr, nullptr);
  return result;
}

namespace {

constexpr CodecResult kPngWriteFailed{CodecStatus::kCorruptData, "PNG: libpng could not encode the image"};

// Appends what libpng writes to a vector; an allocation failure is turned into
// a libpng error outside the catch block (never longjmp out of a handler).
struct PngSink {
  std::vector<uint8_t>* out;
  bool out_of_memory;
};

void png_write_to_vector(png_structp png, png_bytep data, size_t bytes) {
  auto* sink = static_cast<PngSink*>(png_get_io_ptr(png));
  bool failed = false;
  try {
    sink->out->insert(sink->out->end(), data, data + bytes);
  } catch (...) {
    failed = true;
  }
  if (failed) {
    sink->out_of_memory = true;
    png_error(png, "out of memory");
  }
}
void png_flush_nothing(png_structp) {}

struct PngEncodeJob {
  png_structp png;
  png_infop info;
  ImageView image;
  PngWriteOptions options;
  PngSink sink;
};

bool write_png_stream(PngEncodeJob* job) noexcept {
  if (setjmp(png_jmpbuf(job->png))) return false;
  const ImageView& img = job->image;
  png_set_write_fn(job->png, &job->sink, png_write_to_vector, png_flush_nothing);
  // An explicit strategy: libpng's own default for filtered rows is Z_FILTERED,
  // OpenCV's imwrite (whose files these replace byte for byte) sets
  // Z_DEFAULT_STRATEGY with a level, and SUB + Z_RLE in its fast mode.
  if (job->options.fast) png_set_filter(job->png, PNG_FILTER_TYPE_BASE, PNG_FILTER_SUB);
  png_set_compression_level(job->png, job->options.compression_level);
  png_set_compression_strategy(job->png, job->options.fast ? Z_RLE : Z_DEFAULT_STRATEGY);
  const bool grey = img.layout == PixelLayout::kGrey8 || img.layout == PixelLayout::kGrey16;
  png_set_IHDR(job->png, job->info, static_cast<png_uint_32>(img.width), static_cast<png_uint_32>(img.height),
               img.layout == PixelLayout::kGrey16 ? 16 : 8, grey ? PNG_COLOR_TYPE_GRAY : PNG_COLOR_TYPE_RGB,
               PNG_INTERLACE_NONE, PNG_COMPRESSION_TYPE_DEFAULT, PNG_FILTER_TYPE_DEFAULT);
  png_write_info(job->png, job->info);
  if (img.layout == PixelLayout::kBgr8) png_set_bgr(job->png);
  // PNG stores 16-bit samples big-endian.
  if (img.layout == PixelLayout::kGrey16 && std::endian::native == std::endian::little) png_set_swap(job->png);
  const auto* base = static_cast<const uint8_t*>(img.data);
  for (int y = 0; y < img.height; ++y)
    png_write_row(job->png, const_cast<png_bytep>(base + static_cast<std::ptrdiff_t>(y) * img.stride));
  png_write_end(job->png, job->info);
  return true;
}

size_t bytes_per_pixel(PixelLayout layout) noexcept {
  switch (layout) {
    case PixelLayout::kGrey8: return 1;
    case PixelLayout::kGrey16: return 2;
    case PixelLayout::kBgr8:
    case PixelLayout::kRgb8: return 3;
  }
  return 0;
}

}  // namespace

CodecResult encode_png(const ImageView& image, const PngWriteOptions& options, std::vector<uint8_t>& out) noexcept {
  out.clear();
  if (image.data == nullptr || image.width <= 0 || image.height <= 0 ||
      image.stride < static_cast<std::ptrdiff_t>(bytes_per_pixel(image.layout) * static_cast<size_t>(image.width)))
    return {CodecStatus::kBadArgument, "PNG: image is empty or its stride too small"};
  if (options.compression_level < 0 || options.compression_level > 9)
    return {CodecStatus::kBadArgument, "PNG: compression level outside 0..9"};
  PngEncodeJob job{};
  job.image = image;
  job.options = options;
  job.sink = {&out, false};
  job.png = png_create_write_struct(PNG_LIBPNG_VER_STRING, nullptr, png_error_handler, png_warning_handler);
  if (job.png == nullptr) return kPngNoMemory;
  job.info = png_create_info_struct(job.png);
  CodecResult result{};
  if (job.info == nullptr) {
    result = kPngNoMemory;
  } else if (!write_png_stream(&job)) {
    result = job.sink.out_of_memory ? kPngNoMemory : kPngWriteFailed;
  }
  png_destroy_write_struct(&job.png, job.info ? &job.info : nullptr);
  if (!result.ok()) out.clear();
  return result;
}

}  // namespace handcap::platform::image
