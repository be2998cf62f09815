// Decodes encoded image files or buffers into an 8-bit grey (or, configured
// with FrameLayout::kRgb8, 8-bit RGB) frame of a fixed size, refusing bad input
// with a static reason instead of throwing:
//   1. the file is read into a byte buffer reserved in configure() (files larger
//      than the frame size can justify are refused before reading);
//   2. the header is checked (probe_image_header: absurd sizes, other sizes,
//      16-bit) and the container for truncation (check_image_complete);
//   3. platform/image's GreyDecoder (libpng, libjpeg-turbo, PNM/BMP readers)
//      decodes straight into the caller's frame buffer, colour converted to
//      grey as cvtColor(BGR2GRAY) does (JPEG: its luma plane), or to RGB
//      (grey replicated; JPEG through libjpeg's JCS_RGB).
// Per-frame allocations: none for PNG, PNM and BMP (libpng works in the
// decoder's arena); libjpeg's per-image working memory for JPEG (see
// platform/image/image_codecs.hpp). The byte buffer and the frame are reused.
#pragma once

#include <cstddef>
#include <cstdint>
#include <vector>

#include "platform/image/image_codecs.hpp"
#include "platform/sources/frame_source.hpp"
#include "platform/sources/image_header.hpp"

namespace handcap::platform {

class GreyFrameDecoder {
 public:
  // Sizes the byte buffer and the codec's scratch for frames of width x height
  // in `layout` (allocates; throws std::bad_alloc). A decoder
  // that only decodes memory (MJPEG capture buffers) needs no file buffer.
  void configure(int width, int height, bool reserve_file_buffer = true, FrameLayout layout = FrameLayout::kGrey8);

  int width() const noexcept { return width_; }
  int height() const noexcept { return height_; }
  FrameLayout layout() const noexcept { return layout_; }
  // Largest file accepted for this frame size (an uncompressed 16-byte-per-pixel
  // encoding plus 1 MiB of metadata covers every sane PNG/JPEG/PNM/BMP).
  size_t max_file_bytes() const noexcept { return max_file_bytes_; }

  // Reads and decodes one file into dst (width*height pixels of the layout's
  // bytes, no row padding). kOk or kBadFrame with `reason` set.
  FrameStatus decode_file(const char* path, uint8_t* dst, const char*& reason) noexcept;
  // Decodes an encoded buffer (e.g. an MJPEG capture buffer) without copying it.
  FrameStatus decode_memory(const uint8_t* data, size_t size, uint8_t* dst, const char*& reason) noexcept;

 private:
  int width_ = 0, height_ = 0;
  FrameLayout layout_ = FrameLayout::kGrey8;
  size_t max_file_bytes_ = 0;
  std::vector<uint8_t> bytes_;  // capacity reserved in configure(), resized within it per file
  image::GreyDecoder codec_;    // scratch sized in configure()
};

// Reads a whole regular file into `out` (at most `max_bytes`). Returns nullptr
// or a static reason (missing, not a regular file, empty, too large, unreadable).
// FIFOs and devices are refused without blocking. Allocates only when the file
// is larger than out.capacity().
const char* read_image_file(const char* path, size_t max_bytes, std::vector<uint8_t>& out) noexcept;

// Header of an image file (configure-time helper: learning a sequence's size).
// Returns nullptr or the static reason.
const char* probe_image_file(const char* path, ImageHeader& header) noexcept;

}  // namespace handcap::platform
