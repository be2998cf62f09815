#include "platform/sources/image_header.hpp"

#include <cstring>

#include "platform/sources/bad_frame_reasons.hpp"
#include "platform/sources/frame_source.hpp"

namespace handcap::platform {

namespace {

uint32_t be32(const uint8_t* p) noexcept {
  return (uint32_t{p[0]} << 24) | (uint32_t{p[1]} << 16) | (uint32_t{p[2]} << 8) | uint32_t{p[3]};
}
uint32_t be16(const uint8_t* p) noexcept { return (uint32_t{p[0]} << 8) | uint32_t{p[1]}; }
uint32_t le32(const uint8_t* p) noexcept {
  return uint32_t{p[0]} | (uint32_t{p[1]} << 8) | (uint32_t{p[2]} << 16) | (uint32_t{p[3]} << 24);
}
uint32_t le16(const uint8_t* p) noexcept { return uint32_t{p[0]} | (uint32_t{p[1]} << 8); }

// True when `size` bytes are a prefix of `signature` (a file cut inside its magic).
bool is_prefix_of(const uint8_t* data, size_t size, const uint8_t* signature, size_t sig_size) noexcept {
  return size < sig_size && std::memcmp(data, signature, size) == 0;
}

const char* check_dimensions(long long width, long long height) noexcept {
  if (width <= 0 || height <= 0) return reason::kCorruptHeader;
  if (width > kMaxImageSide || height > kMaxImageSide || width * height > kMaxImagePixels)
    return reason::kAbsurdDimensions;
  return nullptr;
}

constexpr uint8_t kPngSignature[8] = {0x89, 'P', 'N', 'G', '\r', '\n', 0x1a, '\n'};

const char* probe_png(const uint8_t* d, size_t size, ImageHeader& out) noexcept {
  // Signature, IHDR length and type, 13 bytes of IHDR data (PNG spec 11.2.2).
  if (size < 8 + 8 + 13) return reason::kTruncatedHeader;
  if (be32(d + 8) != 13 || std::memcmp(d + 12, "IHDR", 4) != 0) return reason::kCorruptHeader;
  const uint32_t width = be32(d + 16), height = be32(d + 20);
  if (width > 0x7fffffffu || height > 0x7fffffffu) return reason::kCorruptHeader;
  const int depth = d[24], colour = d[25];
  bool valid = false;
  int channels = 0;
  switch (colour) {
    case 0: valid = depth == 1 || depth == 2 || depth == 4 || depth == 8 || depth == 16; channels = 1; break;
    case 2: valid = depth == 8 || depth == 16; channels = 3; break;
    case 3: valid = depth == 1 || depth == 2 || depth == 4 || depth == 8; channels = 3; break;
    case 4: valid = depth == 8 || depth == 16; channels = 2; break;
    case 6: valid = depth == 8 || depth == 16; channels = 4; break;
    default: break;
  }
  if (!valid || d[26] != 0 || d[27] != 0 || d[28] > 1) return reason::kCorruptHeader;
  if (const char* r = check_dimensions(width, height)) return r;
  if (depth == 16) return reason::kSixteenBit;
  out.kind = ImageKind::kPng;
  out.width = static_cast<int>(width);
  out.height = static_cast<int>(height);
  out.channels = channels;
  out.bit_depth = depth;
  out.subtype = colour;
  return nullptr;
}

bool is_jpeg_sof(uint8_t m) noexcept { return m >= 0xc0 && m <= 0xcf && m != 0xc4 && m != 0xc8 && m != 0xcc; }

const char* probe_jpeg(const uint8_t* d, size_t size, ImageHeader& out) noexcept {
  // Walk the marker segments after SOI up to the frame header (ITU T.81 B.2).
  size_t pos = 2;
  while (true) {
    if (pos >= size) return reason::kTruncatedHeader;
    if (d[pos] != 0xff) return reason::kCorruptHeader;
    while (pos < size && d[pos] == 0xff) ++pos;  // fill bytes
    if (pos >= size) return reason::kTruncatedHeader;
    const uint8_t marker = d[pos++];
    if (marker == 0x01 || (marker >= 0xd0 && marker <= 0xd7)) continue;  // no length
    if (marker == 0xd8 || marker == 0xd9 || marker == 0xda || marker == 0x00) return reason::kCorruptHeader;
    if (pos + 2 > size) return reason::kTruncatedHeader;
    const size_t length = be16(d + pos);
    if (length < 2) return reason::kCorruptHeader;
    if (pos + length > size) return reason::kTruncatedHeader;
    if (is_jpeg_sof(marker)) {
      if (length < 8) return reason::kCorruptHeader;
      const int precision = d[pos + 2];
      const uint32_t height = be16(d + pos + 3), width = be16(d + pos + 5);
      const int components = d[pos + 7];
      if (components != 1 && components != 3 && components != 4) return reason::kUnsupportedLayout;
      if (height == 0) return reason::kUnsupportedLayout;  // height given later by a DNL marker
      if (const char* r = check_dimensions(width, height)) return r;
      if (precision != 8) return precision > 8 ? reason::kSixteenBit : reason::kCorruptHeader;
      out.kind = ImageKind::kJpeg;
      out.width = static_cast<int>(width);
      out.height = static_cast<int>(height);
      out.channels = components;
      out.bit_depth = precision;
      out.subtype = marker;
      return nullptr;
    }
    pos += length;
  }
}

bool is_space(uint8_t c) noexcept { return c == ' ' || c == '\t' || c == '\n' || c == '\r' || c == '\v' || c == '\f'; }

// Next decimal token of a PNM header (whitespace and # comments skipped).
// Returns false when the data ends first or the token is not a number.
bool pnm_number(const uint8_t* d, size_t size, size_t& pos, long long& value, bool& truncated) noexcept {
  truncated = false;
  while (pos < size) {
    if (is_space(d[pos])) {
      ++pos;
    } else if (d[pos] == '#') {
      while (pos < size && d[pos] != '\n' && d[pos] != '\r') ++pos;
    } else {
      break;
    }
  }
  if (pos >= size) {
    truncated = true;
    return false;
  }
  if (d[pos] < '0' || d[pos] > '9') return false;
  value = 0;
  while (pos < size && d[pos] >= '0' && d[pos] <= '9') {
    if (value < 1'000'000'000LL) value = value * 10 + (d[pos] - '0');
    ++pos;
  }
  if (pos >= size) {
    truncated = true;  // the number may go on, and pixel data must follow anyway
    return false;
  }
  return true;
}

const char* probe_pnm(const uint8_t* d, size_t size, ImageHeader& out) noexcept {
  const int type = d[1] - '0';
  size_t pos = 2;
  long long width = 0, height = 0, max_value = 1;
  bool truncated = false;
  if (!pnm_number(d, size, pos, width, truncated) || !pnm_number(d, size, pos, height, truncated))
    return truncated ? reason::kTruncatedHeader : reason::kCorruptHeader;
  const bool bitmap = type == 1 || type == 4;
  if (!bitmap && !pnm_number(d, size, pos, max_value, truncated))
    return truncated ? reason::kTruncatedHeader : reason::kCorruptHeader;
  // Exactly one whitespace byte separates the header from binary pixel data.
  if (!is_space(d[pos])) return reason::kCorruptHeader;
  ++pos;
  if (const char* r = check_dimensions(width, height)) return r;
  if (max_value <= 0 || max_value > 65535) return reason::kCorruptHeader;
  if (max_value > 255) return reason::kSixteenBit;
  out.kind = ImageKind::kPnm;
  out.width = static_cast<int>(width);
  out.height = static_cast<int>(height);
  out.channels = (type == 3 || type == 6) ? 3 : 1;
  out.bit_depth = bitmap ? 1 : 8;
  out.subtype = type;
  out.data_offset = pos;
  return nullptr;
}

const char* probe_bmp(const uint8_t* d, size_t size, ImageHeader& out) noexcept {
  // BITMAPFILEHEADER (14 bytes) then BITMAPCOREHEADER (12) or BITMAPINFOHEADER (>= 40).
  if (size < 14 + 4) return reason::kTruncatedHeader;
  const uint32_t dib = le32(d + 14);
  long long width = 0, height = 0;
  uint32_t planes = 0, bpp = 0, compression = 0;
  if (dib == 12) {
    if (size < 14 + 12) return reason::kTruncatedHeader;
    width = le16(d + 18);
    height = le16(d + 20);
    planes = le16(d + 22);
    bpp = le16(d + 24);
  } else if (dib >= 40 && dib <= 256) {
    if (size < 14 + 40) return reason::kTruncatedHeader;
    width = static_cast<int32_t>(le32(d + 18));
    height = static_cast<int32_t>(le32(d + 22));
    if (height < 0) height = -height;  // top-down rows
    planes = le16(d + 26);
    bpp = le16(d + 28);
    compression = le32(d + 30);
  } else {
    return reason::kCorruptHeader;
  }
  if (planes != 1) return reason::kCorruptHeader;
  if (const char* r = check_dimensions(width, height)) return r;
  if (bpp != 1 && bpp != 4 && bpp != 8 && bpp != 16 && bpp != 24 && bpp != 32) return reason::kUnsupportedLayout;
  // BI_RGB, BI_RLE8, BI_RLE4, BI_BITFIELDS: what OpenCV's BMP decoder reads.
  if (compression > 3) return reason::kUnsupportedLayout;
  out.kind = ImageKind::kBmp;
  out.width = static_cast<int>(width);
  out.height = static_cast<int>(height);
  out.channels = bpp == 32 ? 4 : 3;
  out.bit_depth = 8;
  out.bits_per_pixel = static_cast<int>(bpp);
  out.subtype = static_cast<int>(compression);
  out.data_offset = le32(d + 10);
  return nullptr;
}

const char* png_complete(const uint8_t* d, size_t size) noexcept {
  size_t pos = 8;
  bool has_data = false;
  while (pos + 12 <= size) {
    const uint32_t length = be32(d + pos);
    if (length > 0x7fffffffu) return reason::kCorruptData;
    if (length > size - pos - 12) return reason::kTruncatedPng;
    if (std::memcmp(d + pos + 4, "IDAT", 4) == 0) has_data = true;
    if (std::memcmp(d + pos + 4, "IEND", 4) == 0) return has_data ? nullptr : reason::kPngWithoutData;
    pos += 12 + length;
  }
  return reason::kTruncatedPng;
}

const char* jpeg_complete(const uint8_t* d, size_t size) noexcept {
  // Some cameras pad MJPEG buffers with zeros after the end-of-image marker.
  while (size > 2 && d[size - 1] == 0) --size;
  return (size >= 4 && d[size - 2] == 0xff && d[size - 1] == 0xd9) ? nullptr : reason::kTruncatedJpeg;
}

}  // namespace

const char* probe_image_header(const uint8_t* data, size_t size, ImageHeader& out) noexcept {
  out = ImageHeader{};
  if (data == nullptr || size == 0) return reason::kEmptyFile;
  static constexpr uint8_t kJpegSoi[3] = {0xff, 0xd8, 0xff};
  if (size >= 8 && std::memcmp(data, kPngSignature, 8) == 0) return probe_png(data, size, out);
  if (size >= 3 && std::memcmp(data, kJpegSoi, 3) == 0) return probe_jpeg(data, size, out);
  if (size >= 3 && data[0] == 'P' && data[1] >= '1' && data[1] <= '6' && is_space(data[2]))
    return probe_pnm(data, size, out);
  if (size >= 2 && data[0] == 'B' && data[1] == 'M') return probe_bmp(data, size, out);
  if (is_prefix_of(data, size, kPngSignature, 8) || is_prefix_of(data, size, kJpegSoi, 3))
    return reason::kTruncatedHeader;
  return reason::kNotAnImage;
}

const char* check_image_complete(const ImageHeader& h, const uint8_t* data, size_t size) noexcept {
  const auto w = static_cast<unsigned long long>(h.width), rows = static_cast<unsigned long long>(h.height);
  switch (h.kind) {
    case ImageKind::kPng:
      return png_complete(data, size);
    case ImageKind::kJpeg:
      return jpeg_complete(data, size);
    case ImageKind::kPnm: {
      unsigned long long need = 0;  // ASCII variants (P1-P3) are left to the decoder
      if (h.subtype == 4) need = (w + 7) / 8 * rows;
      if (h.subtype == 5) need = w * rows;
      if (h.subtype == 6) need = 3 * w * rows;
      return h.data_offset + need > size ? reason::kTruncatedPixels : nullptr;
    }
    case ImageKind::kBmp: {
      if (h.subtype != 0 && h.subtype != 3) return h.data_offset >= size ? reason::kTruncatedPixels : nullptr;
      const unsigned long long row_bytes = (w * static_cast<unsigned long long>(h.bits_per_pixel) + 31) / 32 * 4;
      return h.data_offset + row_bytes * rows > size ? reason::kTruncatedPixels : nullptr;
    }
    case ImageKind::kUnknown:
      break;
  }
  return reason::kNotAnImage;
}

const char* to_string(ImageKind kind) noexcept {
  switch (kind) {
    case ImageKind::kPng: return "PNG";
    case ImageKind::kJpeg: return "JPEG";
    case ImageKind::kPnm: return "PNM";
    case ImageKind::kBmp: return "BMP";
    case ImageKind::kUnknown: break;
  }
  return "unknown";
}

}  // namespace handcap::platform
