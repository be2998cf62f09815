// The bad-input corpus of the image path: every case is generated here, placed
// between two good frames of an image list, and must give kBadFrame with a
// clear reason while the next good frame is still read (or kOk for the inputs
// that are acceptable: colour, JPEG under a .png name, BMP, PGM).
#include <gtest/gtest.h>

#include <cstring>
#include <filesystem>
#include <functional>

#include <sys/stat.h>

#include <fmt/format.h>
#include <opencv2/core.hpp>
#include <opencv2/imgproc.hpp>

#include "platform/sources/bad_frame_reasons.hpp"
#include "platform/sources/image_header.hpp"
#include "platform/sources/image_list_source.hpp"
#include "tests/support/test_support.hpp"
#include "tests/unit/test_image_encoders.hpp"

using namespace handcap;
using namespace handcap::platform;

namespace {

constexpr int kW = 32, kH = 24;

cv::Mat grey_frame(int seed, int w = kW, int h = kH) {
  cv::Mat m(h, w, CV_8UC1);
  for (int y = 0; y < h; ++y)
    for (int x = 0; x < w; ++x) m.at<uint8_t>(y, x) = static_cast<uint8_t>(x * 5 + y * 3 + seed * 17);
  return m;
}

std::string encode(const cv::Mat& m, const std::string& ext) { return test::encode_image(m, ext); }

uint32_t crc32(const uint8_t* data, size_t n) {
  uint32_t c = 0xffffffffu;
  for (size_t i = 0; i < n; ++i) {
    c ^= data[i];
    for (int k = 0; k < 8; ++k) c = (c >> 1) ^ (0xedb88320u & (0u - (c & 1u)));
  }
  return c ^ 0xffffffffu;
}

void put_be32(std::string& s, size_t at, uint32_t v) {
  for (int i = 0; i < 4; ++i) s[at + i] = static_cast<char>((v >> (24 - 8 * i)) & 0xff);
}
uint32_t get_be32(const std::string& s, size_t at) {
  uint32_t v = 0;
  for (int i = 0; i < 4; ++i) v = (v << 8) | static_cast<uint8_t>(s[at + i]);
  return v;
}

// Offset of the first chunk of `type` in a PNG (its length field).
size_t png_chunk(const std::string& png, const char* type) {
  size_t pos = 8;
  while (pos + 8 <= png.size()) {
    if (png.compare(pos + 4, 4, type) == 0) return pos;
    pos += 12 + get_be32(png, pos);
  }
  return std::string::npos;
}

void fix_crc(std::string& png, size_t chunk) {
  const uint32_t len = get_be32(png, chunk);
  put_be32(png, chunk + 8 + len, crc32(reinterpret_cast<const uint8_t*>(png.data()) + chunk + 4, len + 4));
}

struct Case {
  std::string name;
  // Writes the case at `path` (or leaves it missing).
  std::function<void(const std::string& path)> make;
  FrameStatus expected;
  const char* reason;  // expected reason (kBadFrame)
  // For kOk: the expected grey image and the largest per-pixel difference allowed.
  cv::Mat image;
  int tolerance = 0;
};

std::vector<Case> corpus() {
  const cv::Mat good = grey_frame(7);
  const std::string png = encode(good, ".png");
  std::vector<Case> cases;
  auto bad = [&](std::string name, std::function<void(const std::string&)> make, const char* why) {
    cases.push_back({std::move(name), std::move(make), FrameStatus::kBadFrame, why, {}, 0});
  };
  auto bytes = [](std::string content) { return [content](const std::string& p) { test::write_file(p, content); }; };

  bad("truncated PNG", bytes(png.substr(0, png.size() / 2)), reason::kTruncatedPng);
  bad("zero bytes", bytes(""), reason::kEmptyFile);
  bad("not an image", bytes("frame 12: the camera was off\n"), reason::kNotAnImage);
  bad("missing file", [](const std::string&) {}, reason::kMissingFile);
  bad("other size", bytes(encode(grey_frame(1, 48, 24), ".png")), reason::kOtherSize);
  {
    std::string absurd = png;  // IHDR says 100000 x 100000; the data stays tiny
    put_be32(absurd, 16, 100000);
    put_be32(absurd, 20, 100000);
    fix_crc(absurd, 8);
    bad("absurd IHDR 100000x100000", bytes(absurd), reason::kAbsurdDimensions);
  }
  bad("directory in place of a file", [](const std::string& p) { std::filesystem::create_directory(p); },
      reason::kNotRegularFile);
  bad("FIFO in place of a file (must not block)", [](const std::string& p) { ::mkfifo(p.c_str(), 0600); },
      reason::kNotRegularFile);
  {
    cv::Mat wide;
    good.convertTo(wide, CV_16U, 256.0);
    bad("16-bit PNG", bytes(encode(wide, ".png")), reason::kSixteenBit);
  }
  {
    std::string corrupt = png;  // valid CRC, garbage deflate stream
    const size_t idat = png_chunk(corrupt, "IDAT");
    const uint32_t len = get_be32(corrupt, idat);
    for (uint32_t i = 2; i < len; ++i) corrupt[idat + 8 + i] = static_cast<char>(0xa5 ^ i);
    fix_crc(corrupt, idat);
    bad("corrupt zlib data", bytes(corrupt), reason::kCorruptData);
  }
  bad("PNG header only (signature + IHDR)", bytes(png.substr(0, 8 + 25)), reason::kTruncatedPng);
  bad("cut inside the PNG signature", bytes(png.substr(0, 5)), reason::kTruncatedHeader);
  bad("PNG signature then garbage", bytes(png.substr(0, 8) + std::string(40, 'x')), reason::kCorruptHeader);
  {
    std::string no_data = png.substr(0, 8 + 25);  // IHDR then IEND, no IDAT
    no_data += png.substr(png.size() - 12);
    bad("PNG without IDAT", bytes(no_data), reason::kPngWithoutData);
  }
  {
    const std::string jpeg = encode(good, ".jpg");
    bad("truncated JPEG", bytes(jpeg.substr(0, jpeg.size() * 2 / 3)), reason::kTruncatedJpeg);
    std::string huge = jpeg;  // SOF0 says 60000 x 60000
    const size_t sof = huge.find("\xff\xc0");
    EXPECT_NE(sof, std::string::npos);
    huge[sof + 5] = static_cast<char>(0xea), huge[sof + 6] = 0x60;
    huge[sof + 7] = static_cast<char>(0xea), huge[sof + 8] = 0x60;
    bad("absurd JPEG SOF 60000x60000", bytes(huge), reason::kAbsurdDimensions);
    cases.push_back({"JPEG in a .png name", bytes(jpeg), FrameStatus::kOk, "", good, 12});
  }
  bad("16-bit PGM (maxval 65535)", bytes("P5\n32 24\n65535\n" + std::string(kW * kH * 2, '\x10')), reason::kSixteenBit);
  bad("truncated PGM pixels", bytes("P5\n32 24\n255\n" + std::string(100, '\x10')), reason::kTruncatedPixels);
  bad("truncated BMP", bytes(encode(good, ".bmp").substr(0, 200)), reason::kTruncatedPixels);
  {
    std::string big = png;  // a 2 MiB ancillary chunk: more than a 32x24 frame can justify
    std::string chunk(12, '\0');
    put_be32(chunk, 0, 2u << 20);
    chunk.replace(4, 4, "tEXt");
    chunk.insert(8, std::string(2u << 20, 'a'));
    big.insert(33, chunk);
    bad("file far larger than the frame", bytes(big), reason::kFileTooLarge);
  }
  {
    cv::Mat colour(kH, kW, CV_8UC3);
    for (int y = 0; y < kH; ++y)
      for (int x = 0; x < kW; ++x) colour.at<cv::Vec3b>(y, x) = cv::Vec3b(x * 7, y * 9, (x + y) * 3);
    cv::Mat expected;
    cv::cvtColor(colour, expected, cv::COLOR_BGR2GRAY);
    cases.push_back({"colour PNG", bytes(encode(colour, ".png")), FrameStatus::kOk, "", expected, 2});
  }
  cases.push_back({"grey BMP", bytes(encode(good, ".bmp")), FrameStatus::kOk, "", good, 0});
  cases.push_back({"grey PGM", bytes(encode(good, ".pgm")), FrameStatus::kOk, "", good, 0});
  cases.push_back({"palette-free 8-bit grey PNG", bytes(png), FrameStatus::kOk, "", good, 0});
  return cases;
}

int max_difference(const std::vector<uint8_t>& frame, const cv::Mat& expected) {
  int worst = 0;
  for (size_t i = 0; i < frame.size(); ++i) worst = std::max(worst, std::abs(frame[i] - expected.data[i]));
  return worst;
}

}  // namespace

TEST(PlatformBadFrames, EachCaseIsReportedAndTheNextGoodFrameIsRead) {
  test::TempDir tmp;
  const std::vector<Case> cases = corpus();
  ASSERT_GE(cases.size(), 12u);
  // One stream: good, case 0, good, case 1, ... good.
  std::vector<std::string> paths;
  for (size_t i = 0; i <= cases.size(); ++i) {
    paths.push_back(tmp.file(fmt::format("good{:02d}.png", i)));
    test::write_file(paths.back(), encode(grey_frame(static_cast<int>(i)), ".png"));
    if (i == cases.size()) break;
    paths.push_back(tmp.file(fmt::format("case{:02d}.png", i)));
    cases[i].make(paths.back());
  }
  ImageListSource src(paths, 30);
  const SourceInfo info = src.configure();
  ASSERT_EQ(info.width, kW);
  ASSERT_EQ(info.height, kH);
  src.start();
  std::vector<uint8_t> frame(kW * kH);
  for (size_t i = 0; i <= cases.size(); ++i) {
    FrameMeta meta;
    ASSERT_EQ(src.read(frame.data(), meta), FrameStatus::kOk)
        << "good frame after " << (i ? cases[i - 1].name : "start") << ": " << meta.reason;
    EXPECT_EQ(max_difference(frame, grey_frame(static_cast<int>(i))), 0) << "good frame " << i;
    if (i == cases.size()) break;
    const Case& c = cases[i];
    const FrameStatus s = src.read(frame.data(), meta);
    EXPECT_EQ(s, c.expected) << c.name << ": " << meta.reason;
    EXPECT_EQ(meta.status, s);
    if (c.expected == FrameStatus::kBadFrame) {
      EXPECT_STREQ(meta.reason, c.reason) << c.name;
    } else if (s == FrameStatus::kOk) {
      EXPECT_LE(max_difference(frame, c.image), c.tolerance) << c.name;
    }
  }
  FrameMeta meta;
  EXPECT_EQ(src.read(frame.data(), meta), FrameStatus::kEndOfStream);
}

TEST(PlatformBadFrames, HeaderProbeReadsEveryRecognisedKind) {
  const cv::Mat good = grey_frame(3);
  cv::Mat colour;
  cv::cvtColor(good, colour, cv::COLOR_GRAY2BGR);
  struct Expect {
    std::string bytes;
    ImageKind kind;
    int channels;
  };
  const std::vector<Expect> all = {{encode(good, ".png"), ImageKind::kPng, 1},
                                   {encode(colour, ".png"), ImageKind::kPng, 3},
                                   {encode(good, ".jpg"), ImageKind::kJpeg, 1},
                                   {encode(colour, ".jpg"), ImageKind::kJpeg, 3},
                                   {encode(good, ".pgm"), ImageKind::kPnm, 1},
                                   {encode(colour, ".ppm"), ImageKind::kPnm, 3},
                                   {encode(colour, ".bmp"), ImageKind::kBmp, 3}};
  for (const auto& e : all) {
    ImageHeader h;
    const auto* data = reinterpret_cast<const uint8_t*>(e.bytes.data());
    ASSERT_EQ(probe_image_header(data, e.bytes.size(), h), nullptr) << to_string(e.kind);
    EXPECT_EQ(h.kind, e.kind);
    EXPECT_EQ(h.width, kW) << to_string(e.kind);
    EXPECT_EQ(h.height, kH) << to_string(e.kind);
    EXPECT_EQ(h.channels, e.channels) << to_string(e.kind);
    EXPECT_EQ(check_image_complete(h, data, e.bytes.size()), nullptr) << to_string(e.kind);
    // Every prefix of a header is refused, never read past its end.
    for (size_t n = 1; n < std::min<size_t>(e.bytes.size(), 40); ++n) {
      ImageHeader partial;
      const char* why = probe_image_header(data, n, partial);
      if (why == nullptr) {
        EXPECT_NE(check_image_complete(partial, data, n), nullptr) << to_string(e.kind) << " " << n;
      }
    }
  }
}
