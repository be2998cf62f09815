// Image headers read before decoding: the dimensions a file announces are
// checked (absurd, other than the stream's, 16-bit) before any big allocation,
// and the container is checked for truncation, so the decoder only ever sees
// files that can fit the frame buffer. PNG (IHDR), JPEG (SOFn), PGM/PPM/PBM
// (P1-P6) and BMP are recognised; anything else is "not an image".
#pragma once

#include <cstddef>
#include <cstdint>

namespace handcap::platform {

enum class ImageKind : uint8_t { kUnknown, kPng, kJpeg, kPnm, kBmp };

struct ImageHeader {
  ImageKind kind = ImageKind::kUnknown;
  int width = 0;
  int height = 0;
  int channels = 0;   // as stored: 1 grey, 2 grey+alpha, 3 colour (or palette), 4 colour+alpha
  int bit_depth = 0;  // bits per channel sample (PNG 1..16, JPEG 8/12, PNM 1/8/16, BMP 8)
  // Kind-specific facts check_image_complete() needs.
  size_t data_offset = 0;  // PNM: first pixel byte; BMP: pixel array offset
  int subtype = 0;         // PNM: 1..6 (P1..P6); BMP: compression; PNG: colour type
  int bits_per_pixel = 0;  // BMP
};

// Reads the header of an encoded image. Returns nullptr on success, otherwise a
// static reason from platform/sources/bad_frame_reasons.hpp (kNotAnImage,
// kTruncatedHeader, kCorruptHeader, kAbsurdDimensions, kSixteenBit, ...).
const char* probe_image_header(const uint8_t* data, size_t size, ImageHeader& out) noexcept;

// Checks that the encoded data is complete for its kind (PNG chunks up to IEND,
// JPEG end-of-image marker, PNM/BMP pixel data present). nullptr when complete.
const char* check_image_complete(const ImageHeader& header, const uint8_t* data, size_t size) noexcept;

const char* to_string(ImageKind kind) noexcept;

}  // namespace handcap::platform
