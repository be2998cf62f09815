// Test inputs in every format the frame sources read: PNG and JPEG through
// platform/image's encoders, BMP and binary PGM/PPM written here (the product
// reads these but never writes them). Layouts follow the files OpenCV's
// imencode wrote for the same Mats: BMP with a BITMAPINFOHEADER, bottom-up
// rows padded to 4 bytes, an 8-bit grey palette for grey images; P5 / P6 with
// maxval 255.
#pragma once

#include <cstdint>
#include <stdexcept>
#include <string>
#include <vector>

#include <opencv2/core.hpp>

#include "platform/image/image_files.hpp"

namespace handcap::test {

inline void put_le(std::string& s, uint32_t v, int bytes) {
  for (int i = 0; i < bytes; ++i) s.push_back(static_cast<char>((v >> (8 * i)) & 0xff));
}

// CV_8UC1 -> 8-bit palette BMP (grey ramp palette), CV_8UC3 (BGR) -> 24-bit,
// CV_8UC4 (BGRA) -> 32-bit BI_RGB.
inline std::string encode_bmp(const cv::Mat& m, bool top_down = false) {
  const int channels = m.channels();
  if (m.depth() != CV_8U || (channels != 1 && channels != 3 && channels != 4))
    throw std::invalid_argument("encode_bmp: 8-bit grey, BGR or BGRA");
  const uint32_t bpp = 8u * static_cast<uint32_t>(channels);
  const uint32_t row_bytes = (static_cast<uint32_t>(m.cols) * bpp + 31) / 32 * 4;
  const uint32_t palette_bytes = channels == 1 ? 256 * 4 : 0;
  const uint32_t offset = 14 + 40 + palette_bytes;
  std::string s = "BM";
  put_le(s, offset + row_bytes * static_cast<uint32_t>(m.rows), 4);
  put_le(s, 0, 4);
  put_le(s, offset, 4);
  put_le(s, 40, 4);  // BITMAPINFOHEADER
  put_le(s, static_cast<uint32_t>(m.cols), 4);
  put_le(s, top_down ? static_cast<uint32_t>(-m.rows) : static_cast<uint32_t>(m.rows), 4);
  put_le(s, 1, 2);  // planes
  put_le(s, bpp, 2);
  put_le(s, 0, 4);  // BI_RGB
  put_le(s, row_bytes * static_cast<uint32_t>(m.rows), 4);
  put_le(s, 2835, 4);  // 72 dpi
  put_le(s, 2835, 4);
  put_le(s, channels == 1 ? 256 : 0, 4);
  put_le(s, 0, 4);
  for (uint32_t i = 0; i < palette_bytes / 4; ++i) put_le(s, i | (i << 8) | (i << 16), 4);
  for (int r = 0; r < m.rows; ++r) {
    const int y = top_down ? r : m.rows - 1 - r;
    const auto* row = m.ptr<uint8_t>(y);
    s.append(reinterpret_cast<const char*>(row), static_cast<size_t>(m.cols) * channels);
    s.append(row_bytes - static_cast<size_t>(m.cols) * channels, '\0');
  }
  return s;
}

// CV_8UC1 -> P5, CV_8UC3 (BGR) -> P6 (RGB samples).
inline std::string encode_pnm(const cv::Mat& m) {
  if (m.type() != CV_8UC1 && m.type() != CV_8UC3) throw std::invalid_argument("encode_pnm: 8-bit grey or BGR");
  std::string s = (m.channels() == 1 ? "P5\n" : "P6\n") + std::to_string(m.cols) + " " + std::to_string(m.rows) + "\n255\n";
  for (int y = 0; y < m.rows; ++y) {
    const auto* row = m.ptr<uint8_t>(y);
    for (int x = 0; x < m.cols; ++x) {
      if (m.channels() == 1) {
        s.push_back(static_cast<char>(row[x]));
      } else {
        for (int c = 2; c >= 0; --c) s.push_back(static_cast<char>(row[3 * x + c]));
      }
    }
  }
  return s;
}

// By extension, like cv::imencode: ".png", ".jpg", ".bmp", ".pgm", ".ppm".
inline std::string encode_image(const cv::Mat& m, const std::string& ext) {
  std::vector<uint8_t> bytes;
  if (ext == ".png") {
    bytes = platform::image::encode_png(m);
  } else if (ext == ".jpg") {
    bytes = platform::image::encode_jpeg(m);
  } else if (ext == ".bmp") {
    return encode_bmp(m);
  } else if (ext == ".pgm" || ext == ".ppm") {
    return encode_pnm(m);
  } else {
    throw std::invalid_argument("encode_image: unknown extension " + ext);
  }
  return std::string(bytes.begin(), bytes.end());
}

}  // namespace handcap::test
