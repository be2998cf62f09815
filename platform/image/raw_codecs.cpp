// The uncompressed formats, decoded here without a library: binary Netpbm
// (P4 bitmap, P5 grey, P6 colour; Netpbm spec, maxval <= 255) and BMP
// (BITMAPCOREHEADER or BITMAPINFOHEADER and later; uncompressed 1/4/8-bit
// palette, 24-bit BGR, 32-bit BGRX with BI_RGB or the standard BI_BITFIELDS
// masks). Every offset is checked against the buffer before it is read.
#include <cstring>

#include "platform/image/codec_state.hpp"

namespace handcap::platform::image {

namespace {

uint32_t le16(const uint8_t* p) noexcept { return uint32_t{p[0]} | (uint32_t{p[1]} << 8); }
uint32_t le32(const uint8_t* p) noexcept {
  return uint32_t{p[0]} | (uint32_t{p[1]} << 8) | (uint32_t{p[2]} << 16) | (uint32_t{p[3]} << 24);
}

bool pnm_space(uint8_t c) noexcept { return c == ' ' || c == '\t' || c == '\n' || c == '\r' || c == '\v' || c == '\f'; }

// Next decimal field of a Netpbm header (whitespace and # comments before it).
// False when the data ends or the field is not a number.
bool pnm_field(const uint8_t* d, size_t size, size_t& pos, long long& value) noexcept {
  while (pos < size && (pnm_space(d[pos]) || d[pos] == '#')) {
    if (d[pos] == '#') {
      while (pos < size && d[pos] != '\n' && d[pos] != '\r') ++pos;
    } else {
      ++pos;
    }
  }
  if (pos >= size || d[pos] < '0' || d[pos] > '9') return false;
  value = 0;
  while (pos < size && d[pos] >= '0' && d[pos] <= '9') {
    if (value < 1'000'000'000LL) value = value * 10 + (d[pos] - '0');
    ++pos;
  }
  return true;
}

constexpr CodecResult kPnmHeader{CodecStatus::kCorruptData, "PNM: corrupt header"};
constexpr CodecResult kPnmShort{CodecStatus::kCorruptData, "PNM: pixel data ends early"};
constexpr CodecResult kPnmSize{CodecStatus::kSizeMismatch, "PNM: image size differs from the destination"};
constexpr CodecResult kPnmAscii{CodecStatus::kUnsupported, "PNM: ASCII variants (P1-P3) are not read"};
constexpr CodecResult kPnmSixteen{CodecStatus::kUnsupported, "PNM: 16-bit samples (maxval above 255)"};

}  // namespace

CodecResult GreyDecoder::decode_pnm(const uint8_t* d, size_t size, const GreyTarget& dst) noexcept {
  if (d == nullptr || !detail::valid_target(dst)) return detail::kBadTarget;
  if (size < 3 || d[0] != 'P' || d[1] < '1' || d[1] > '6') return {CodecStatus::kNotAnImage, "PNM: no P1-P6 signature"};
  const int type = d[1] - '0';
  if (type <= 3) return kPnmAscii;
  if (!ensure_scratch(dst.width)) return detail::kNoMemory;
  size_t pos = 2;
  long long width = 0, height = 0, max_value = 1;
  if (!pnm_field(d, size, pos, width) || !pnm_field(d, size, pos, height)) return kPnmHeader;
  if (type != 4 && !pnm_field(d, size, pos, max_value)) return kPnmHeader;
  // Exactly one whitespace byte separates the header from the samples.
  if (pos >= size || !pnm_space(d[pos])) return kPnmHeader;
  ++pos;
  if (width <= 0 || height <= 0 || max_value <= 0) return kPnmHeader;
  if (max_value > 255) return kPnmSixteen;
  if (width != dst.width || height != dst.height) return kPnmSize;
  const size_t w = static_cast<size_t>(width), h = static_cast<size_t>(height);
  const size_t row_bytes = type == 4 ? (w + 7) / 8 : type == 5 ? w : 3 * w;
  if (size - pos < row_bytes * h) return kPnmShort;

  // Samples are 0..maxval: scaled to 0..255 (identity for maxval 255, the
  // common case), values above maxval saturate.
  uint8_t scale[256];
  for (int v = 0; v < 256; ++v)
    scale[v] = static_cast<uint8_t>(v >= max_value ? 255 : (v * 255 + max_value / 2) / max_value);
  uint8_t* scaled = state_->row.data();
  for (size_t y = 0; y < h; ++y) {
    const uint8_t* in = d + pos + y * row_bytes;
    // Samples as 8-bit grey (P4, P5) or RGB (P6) levels: in place for maxval
    // 255 grey and colour, else scaled into the scratch row.
    const uint8_t* samples = in;
    if (type == 4) {
      for (size_t x = 0; x < w; ++x) scaled[x] = (in[x >> 3] >> (7 - (x & 7)) & 1) ? 0 : 255;  // 1 is black
      samples = scaled;
    } else if (max_value != 255) {
      for (size_t i = 0; i < row_bytes; ++i) scaled[i] = scale[in[i]];
      samples = scaled;
    }
    detail::row_to_target(samples, type == 6 ? detail::RowLayout::kRgb : detail::RowLayout::kGrey, dst,
                          static_cast<int>(y));
  }
  return {};
}

namespace {

constexpr CodecResult kBmpHeader{CodecStatus::kCorruptData, "BMP: corrupt header"};
constexpr CodecResult kBmpShort{CodecStatus::kCorruptData, "BMP: palette or pixel data ends early"};
constexpr CodecResult kBmpSize{CodecStatus::kSizeMismatch, "BMP: image size differs from the destination"};
constexpr CodecResult kBmpLayout{CodecStatus::kUnsupported,
                                 "BMP: only uncompressed 1/4/8/24/32-bit images are read (not RLE or 16-bit)"};

constexpr uint32_t kBiRgb = 0, kBiBitfields = 3;

}  // namespace

CodecResult GreyDecoder::decode_bmp(const uint8_t* d, size_t size, const GreyTarget& dst) noexcept {
  if (d == nullptr || !detail::valid_target(dst)) return detail::kBadTarget;
  if (size < 2 || d[0] != 'B' || d[1] != 'M') return {CodecStatus::kNotAnImage, "BMP: no BM signature"};
  if (size < 14 + 12) return kBmpHeader;
  const uint32_t pixel_offset = le32(d + 10), dib = le32(d + 14);
  long long width = 0, height = 0;
  uint32_t planes = 0, bpp = 0, compression = kBiRgb, colours_used = 0;
  size_t palette_entry = 4;
  bool top_down = false;
  if (dib == 12) {  // BITMAPCOREHEADER: 16-bit sizes, RGBTRIPLE palette
    width = le16(d + 18);
    height = le16(d + 20);
    planes = le16(d + 22);
    bpp = le16(d + 24);
    palette_entry = 3;
  } else if (dib >= 40 && dib <= 256) {
    if (size < 14 + 40) return kBmpHeader;
    width = static_cast<int32_t>(le32(d + 18));
    height = static_cast<int32_t>(le32(d + 22));
    planes = le16(d + 26);
    bpp = le16(d + 28);
    compression = le32(d + 30);
    colours_used = le32(d + 46);
    if (height < 0) {  // top-down rows
      top_down = true;
      height = -height;
    }
  } else {
    return kBmpHeader;
  }
  if (planes != 1 || width <= 0 || height <= 0) return kBmpHeader;
  if (width != dst.width || height != dst.height) return kBmpSize;
  const bool palette = bpp == 1 || bpp == 4 || bpp == 8;
  bool layout_ok = (palette || bpp == 24 || bpp == 32) && compression == kBiRgb;
  if (bpp == 32 && compression == kBiBitfields) {
    // The masks follow a 40-byte header or sit inside a V4/V5 one: offset 54
    // either way. Only the BGRX byte order of BI_RGB is read.
    if (size < 54 + 12) return kBmpHeader;
    layout_ok = le32(d + 54) == 0x00ff0000u && le32(d + 58) == 0x0000ff00u && le32(d + 62) == 0x000000ffu;
  }
  if (!layout_ok) return kBmpLayout;
  if (!ensure_scratch(dst.width)) return detail::kNoMemory;

  const bool rgb = detail::rgb_target(dst);
  uint8_t lut[256] = {};
  uint8_t rgb_lut[256][3] = {};
  if (palette) {
    const uint32_t max_colours = 1u << bpp;
    const uint32_t colours = (colours_used == 0 || colours_used > max_colours) ? max_colours : colours_used;
    const size_t palette_at = 14 + static_cast<size_t>(dib);
    if (palette_at > size || (size - palette_at) / palette_entry < colours) return kBmpShort;
    for (uint32_t i = 0; i < colours; ++i) {
      const uint8_t* e = d + palette_at + i * palette_entry;  // blue, green, red (, reserved)
      lut[i] = detail::grey_of(e[2], e[1], e[0]);
      rgb_lut[i][0] = e[2];
      rgb_lut[i][1] = e[1];
      rgb_lut[i][2] = e[0];
    }
  }
  // A palette index to the target's pixel (grey level or RGB triple).
  const auto put = [&](uint8_t* out, size_t x, uint32_t index) {
    if (rgb)
      std::memcpy(out + 3 * x, rgb_lut[index], 3);
    else
      out[x] = lut[index];
  };
  const size_t w = static_cast<size_t>(width), h = static_cast<size_t>(height);
  const size_t row_bytes = (w * bpp + 31) / 32 * 4;  // rows are padded to 4 bytes
  if (pixel_offset > size || (size - pixel_offset) / row_bytes < h) return kBmpShort;
  for (size_t y = 0; y < h; ++y) {
    const uint8_t* in = d + pixel_offset + (top_down ? y : h - 1 - y) * row_bytes;
    uint8_t* out = detail::target_row(dst, static_cast<int>(y));
    switch (bpp) {
      case 1:
        for (size_t x = 0; x < w; ++x) put(out, x, in[x >> 3] >> (7 - (x & 7)) & 1);
        break;
      case 4:
        for (size_t x = 0; x < w; ++x) put(out, x, (x & 1) ? (in[x >> 1] & 0x0f) : (in[x >> 1] >> 4));
        break;
      case 8:
        for (size_t x = 0; x < w; ++x) put(out, x, in[x]);
        break;
      case 24:
        detail::row_to_target(in, detail::RowLayout::kBgr, dst, static_cast<int>(y));
        break;
      default:  // 32
        detail::row_to_target(in, detail::RowLayout::kBgrx, dst, static_cast<int>(y));
        break;
    }
  }
  return {};
}

}  // namespace handcap::platform::image
