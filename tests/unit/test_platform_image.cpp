// platform/image: PNG/JPEG round trips in grey and colour, the PNG layouts the
// encoder does not write (palette, alpha, low bit depths, interlacing; written
// here with libpng), CMYK JPEG (written with libjpeg), PGM/PPM/BMP (1/4/8-bit
// colour palettes too), grey conversion equal to cvtColor, statuses
// (never a crash or an exception) for corrupt and cut data, the allocation-free
// PNG path, and the video plug-in's loader and its failure messages. Every
// decode is also checked into an RGB target (the colour sources' mode).
#include <gtest/gtest.h>

#include <csetjmp>
#include <cstdlib>
#include <cstring>
#include <functional>
#include <random>

#include <opencv2/core.hpp>
#include <opencv2/imgproc.hpp>
#include <png.h>
// jpeglib.h needs FILE and size_t first.
#include <cstdio>
#include <jpeglib.h>

#include "platform/errors.hpp"
#include "platform/image/image_codecs.hpp"
#include "platform/image/image_files.hpp"
#include "platform/video/video_io.hpp"
#include "tests/support/test_support.hpp"
#include "tests/unit/test_image_encoders.hpp"
#include "tests/unit/test_platform_alloc.hpp"

using namespace handcap;
using namespace handcap::platform::image;

namespace {

cv::Mat noise_image(int w, int h, int type, uint32_t seed) {
  cv::Mat m(h, w, type);
  std::mt19937 rng(seed);
  for (size_t i = 0; i < m.total() * m.elemSize(); ++i) m.data[i] = static_cast<uint8_t>(rng());
  return m;
}

// A smooth colour image (JPEG's lossy coding stays within a few levels on it).
cv::Mat smooth_bgr(int w, int h) {
  cv::Mat m(h, w, CV_8UC3);
  for (int y = 0; y < h; ++y)
    for (int x = 0; x < w; ++x)
      m.at<cv::Vec3b>(y, x) = cv::Vec3b(static_cast<uint8_t>(40 + 3 * x), static_cast<uint8_t>(60 + 2 * y),
                                        static_cast<uint8_t>(200 - x - y));
  return m;
}

cv::Mat bgr_to_grey(const cv::Mat& bgr) {
  cv::Mat grey;
  cv::cvtColor(bgr, grey, cv::COLOR_BGR2GRAY);
  return grey;
}

// Decodes into a fresh w x h frame of `channels` bytes a pixel whose rows are
// padded by 7 bytes of 0xA5 (the padding must survive: decoders honour the
// stride).
struct Decoded {
  CodecResult result;
  cv::Mat grey;  // w x h view into `padded` (channels 1)
  cv::Mat rgb;   // w x h CV_8UC3 view into `padded`, R first (channels 3)
  cv::Mat padded;
  bool padding_intact = true;
};

Decoded decode(GreyDecoder& decoder, const std::vector<uint8_t>& bytes, int w, int h, int channels = 1) {
  Decoded d;
  const int row = w * channels;
  d.padded = cv::Mat(h, row + 7, CV_8UC1, cv::Scalar(0xa5));
  d.result = decoder.decode(bytes.data(), bytes.size(), {d.padded.data, w, h, row + 7, channels});
  if (channels == 1) d.grey = d.padded(cv::Rect(0, 0, w, h));
  if (channels == 3) d.rgb = cv::Mat(h, w, CV_8UC3, d.padded.data, d.padded.step[0]);
  const cv::Mat pad = d.padded(cv::Rect(row, 0, 7, h));
  d.padding_intact = cv::countNonZero(pad != 0xa5) == 0;
  return d;
}

Decoded decode(const std::vector<uint8_t>& bytes, int w, int h) {
  GreyDecoder decoder;
  return decode(decoder, bytes, w, h);
}

Decoded decode_rgb(GreyDecoder& decoder, const std::vector<uint8_t>& bytes, int w, int h) {
  return decode(decoder, bytes, w, h, 3);
}

// rgb_to_grey() of an RGB Mat (any stride).
cv::Mat grey_of_rgb(const cv::Mat& rgb) {
  const cv::Mat packed = rgb.clone();
  cv::Mat grey(rgb.rows, rgb.cols, CV_8UC1);
  rgb_to_grey(packed.data, rgb.cols, rgb.rows, grey.data);
  return grey;
}

cv::Mat converted(const cv::Mat& m, int code) {
  cv::Mat out;
  cv::cvtColor(m, out, code);
  return out;
}

std::vector<uint8_t> to_bytes(const std::string& s) { return {s.begin(), s.end()}; }

int max_difference(const cv::Mat& a, const cv::Mat& b) {
  cv::Mat diff;
  cv::absdiff(a, b, diff);
  double worst = 0;
  cv::minMaxLoc(diff, nullptr, &worst);
  return static_cast<int>(worst);
}

bool equal(const cv::Mat& a, const cv::Mat& b) {
  return a.size() == b.size() && a.type() == b.type() && max_difference(a, b) == 0;
}

// A PNG in any layout, written with libpng directly (the product's encoder
// only writes 8/16-bit grey and RGB). `rows` are packed samples as PNG stores
// them; `palette` RGB triples for colour type 3, `trns` its alpha entries.
struct RawPng {
  int width = 0, height = 0, bit_depth = 8, colour_type = PNG_COLOR_TYPE_GRAY;
  bool interlaced = false;
  std::vector<std::vector<uint8_t>> rows;
  std::vector<png_color> palette;
  std::vector<uint8_t> trns;
};

void append_png_bytes(png_structp png, png_bytep data, size_t n) {
  auto* out = static_cast<std::vector<uint8_t>*>(png_get_io_ptr(png));
  out->insert(out->end(), data, data + n);
}

// Kept apart from any C++ object with a destructor (setjmp).
bool write_raw_png(const RawPng* p, std::vector<uint8_t>* out) {
  png_structp png = png_create_write_struct(PNG_LIBPNG_VER_STRING, nullptr, nullptr, nullptr);
  png_infop info = png_create_info_struct(png);
  if (setjmp(png_jmpbuf(png))) {
    png_destroy_write_struct(&png, &info);
    return false;
  }
  png_set_write_fn(png, out, append_png_bytes, nullptr);
  png_set_IHDR(png, info, static_cast<png_uint_32>(p->width), static_cast<png_uint_32>(p->height), p->bit_depth,
               p->colour_type, p->interlaced ? PNG_INTERLACE_ADAM7 : PNG_INTERLACE_NONE, PNG_COMPRESSION_TYPE_DEFAULT,
               PNG_FILTER_TYPE_DEFAULT);
  if (!p->palette.empty()) png_set_PLTE(png, info, p->palette.data(), static_cast<int>(p->palette.size()));
  if (!p->trns.empty()) png_set_tRNS(png, info, p->trns.data(), static_cast<int>(p->trns.size()), nullptr);
  png_write_info(png, info);
  const int passes = png_set_interlace_handling(png);
  for (int pass = 0; pass < passes; ++pass)
    for (const auto& row : p->rows) png_write_row(png, row.data());
  png_write_end(png, info);
  png_destroy_write_struct(&png, &info);
  return true;
}

std::vector<uint8_t> raw_png(const RawPng& p) {
  std::vector<uint8_t> out;
  EXPECT_TRUE(write_raw_png(&p, &out));
  return out;
}

// A 4-component (CMYK) JPEG of `cmyk` (w x h x 4 bytes), written with libjpeg
// directly (the product's encoder writes grey and colour only); libjpeg marks
// it with an Adobe segment, as Photoshop's CMYK files are.
std::vector<uint8_t> cmyk_jpeg(const std::vector<uint8_t>& cmyk, int w, int h) {
  jpeg_compress_struct c{};
  jpeg_error_mgr err{};
  c.err = jpeg_std_error(&err);
  jpeg_create_compress(&c);
  unsigned char* buffer = nullptr;
  unsigned long size = 0;
  jpeg_mem_dest(&c, &buffer, &size);
  c.image_width = static_cast<JDIMENSION>(w);
  c.image_height = static_cast<JDIMENSION>(h);
  c.input_components = 4;
  c.in_color_space = JCS_CMYK;
  jpeg_set_defaults(&c);
  jpeg_set_quality(&c, 100, TRUE);
  jpeg_start_compress(&c, TRUE);
  while (c.next_scanline < c.image_height) {
    JSAMPROW row = const_cast<JSAMPROW>(cmyk.data() + static_cast<size_t>(c.next_scanline) * 4 * w);
    jpeg_write_scanlines(&c, &row, 1);
  }
  jpeg_finish_compress(&c);
  jpeg_destroy_compress(&c);
  std::vector<uint8_t> out(buffer, buffer + size);
  std::free(buffer);
  return out;
}

// Rows of a Mat as PNG sample rows (8-bit channels, BGR swapped to RGB).
std::vector<std::vector<uint8_t>> png_rows(const cv::Mat& m) {
  std::vector<std::vector<uint8_t>> rows;
  for (int y = 0; y < m.rows; ++y) {
    const uint8_t* r = m.ptr<uint8_t>(y);
    std::vector<uint8_t> row(r, r + m.cols * m.channels());
    if (m.channels() >= 3)
      for (int x = 0; x < m.cols; ++x) std::swap(row[x * m.channels()], row[x * m.channels() + 2]);
    rows.push_back(std::move(row));
  }
  return rows;
}

}  // namespace

TEST(PlatformImage, GreyConversionIsCvtColorForEveryColour) {
  // All 2^24 colours: the decoders' formula against OpenCV's own.
  cv::Mat bgr(4096, 4096, CV_8UC3);
  for (int i = 0; i < (1 << 24); ++i)
    bgr.at<cv::Vec3b>(i >> 12, i & 4095) = cv::Vec3b(static_cast<uint8_t>(i), static_cast<uint8_t>(i >> 8),
                                                     static_cast<uint8_t>(i >> 16));
  const cv::Mat grey = bgr_to_grey(bgr);
  long long mismatches = 0;
  for (int i = 0; i < (1 << 24); ++i) {
    const cv::Vec3b& p = bgr.at<cv::Vec3b>(i >> 12, i & 4095);
    mismatches += detail::grey_of(p[2], p[1], p[0]) != grey.at<uint8_t>(i >> 12, i & 4095);
  }
  EXPECT_EQ(mismatches, 0);
}

TEST(PlatformImage, RgbToGreyIsGreyOfForEveryColour) {
  // All 2^24 colours, R first: the consumers' helper against the decoders' formula.
  std::vector<uint8_t> rgb(size_t{3} << 24);
  for (size_t i = 0; i < (size_t{1} << 24); ++i) {
    rgb[3 * i] = static_cast<uint8_t>(i);
    rgb[3 * i + 1] = static_cast<uint8_t>(i >> 8);
    rgb[3 * i + 2] = static_cast<uint8_t>(i >> 16);
  }
  std::vector<uint8_t> grey(size_t{1} << 24, 0);
  rgb_to_grey(rgb.data(), 4096, 4096, grey.data());
  long long mismatches = 0;
  for (size_t i = 0; i < (size_t{1} << 24); ++i)
    mismatches += detail::grey_of(rgb[3 * i], rgb[3 * i + 1], rgb[3 * i + 2]) != grey[i];
  EXPECT_EQ(mismatches, 0);
}

TEST(PlatformImage, PngGreyRoundTripIsExactAtEveryLevel) {
  const cv::Mat grey = noise_image(37, 23, CV_8UC1, 1);
  for (const PngWriteOptions o : {PngWriteOptions{0, false}, PngWriteOptions{3, false}, PngWriteOptions{9, false},
                                  PngWriteOptions{1, true}}) {
    const std::vector<uint8_t> png = encode_png(grey, o);
    ASSERT_EQ(detect_format(png.data(), png.size()), ImageFormat::kPng);
    const Decoded d = decode(png, 37, 23);
    ASSERT_TRUE(d.result.ok()) << d.result.reason;
    EXPECT_TRUE(equal(d.grey, grey)) << "level " << o.compression_level << " fast " << o.fast;
    EXPECT_TRUE(d.padding_intact);
  }
  // Higher levels compress this (noisy) image no worse; the same pixels give the same bytes.
  EXPECT_LE(encode_png(grey, {9, false}).size(), encode_png(grey, {0, false}).size());
  EXPECT_EQ(encode_png(grey, {3, false}), encode_png(grey.clone(), {3, false}));
}

TEST(PlatformImage, PngColourDecodesToTheCvtColorGrey) {
  const cv::Mat bgr = noise_image(41, 19, CV_8UC3, 2);
  const std::vector<uint8_t> png = encode_png(bgr);
  const Decoded d = decode(png, 41, 19);
  ASSERT_TRUE(d.result.ok()) << d.result.reason;
  EXPECT_TRUE(equal(d.grey, bgr_to_grey(bgr)));
  GreyDecoder decoder;
  const Decoded c = decode_rgb(decoder, png, 41, 19);
  ASSERT_TRUE(c.result.ok()) << c.result.reason;
  EXPECT_TRUE(equal(c.rgb, converted(bgr, cv::COLOR_BGR2RGB)));
  EXPECT_TRUE(c.padding_intact);
  EXPECT_TRUE(equal(grey_of_rgb(c.rgb), d.grey));
  // kRgb8 of the channel-swapped image is the same file.
  cv::Mat rgb;
  cv::cvtColor(bgr, rgb, cv::COLOR_BGR2RGB);
  ImageView view = view_of(rgb);
  view.layout = PixelLayout::kRgb8;
  std::vector<uint8_t> from_rgb;
  ASSERT_TRUE(encode_png(view, {}, from_rgb).ok());
  EXPECT_EQ(from_rgb, png);
}

TEST(PlatformImage, PngPaletteAlphaLowDepthAndInterlacedLayouts) {
  const int w = 29, h = 17;
  const cv::Mat bgr = noise_image(w, h, CV_8UC3, 3);
  const cv::Mat expected_colour = bgr_to_grey(bgr);
  const cv::Mat grey = noise_image(w, h, CV_8UC1, 4);
  GreyDecoder decoder;
  decoder.configure(w);
  // Grey and RGB decodes of one file; `expected_rgb` empty: the grey replicated.
  auto check = [&](const RawPng& p, const cv::Mat& expected, const char* what, const cv::Mat& expected_rgb = {}) {
    const std::vector<uint8_t> png = raw_png(p);
    const Decoded d = decode(decoder, png, w, h);
    ASSERT_TRUE(d.result.ok()) << what << ": " << d.result.reason;
    EXPECT_TRUE(equal(d.grey, expected)) << what << ": max difference " << max_difference(d.grey, expected);
    EXPECT_TRUE(d.padding_intact) << what;
    const Decoded c = decode_rgb(decoder, png, w, h);
    ASSERT_TRUE(c.result.ok()) << what << " as RGB: " << c.result.reason;
    const cv::Mat rgb = expected_rgb.empty() ? converted(expected, cv::COLOR_GRAY2RGB) : expected_rgb;
    EXPECT_TRUE(equal(c.rgb, rgb)) << what << " as RGB: max difference " << max_difference(c.rgb, rgb);
    EXPECT_TRUE(c.padding_intact) << what << " as RGB";
    EXPECT_TRUE(equal(grey_of_rgb(c.rgb), expected)) << what << ": grey of the RGB is the grey decode";
  };
  const cv::Mat bgr_as_rgb = converted(bgr, cv::COLOR_BGR2RGB);
  for (const bool interlaced : {false, true}) {
    SCOPED_TRACE(interlaced ? "Adam7 interlaced" : "not interlaced");
    RawPng p;
    p.width = w;
    p.height = h;
    p.interlaced = interlaced;
    p.colour_type = PNG_COLOR_TYPE_GRAY;
    p.rows = png_rows(grey);
    check(p, grey, "8-bit grey");

    p.colour_type = PNG_COLOR_TYPE_RGB;
    p.rows = png_rows(bgr);
    check(p, expected_colour, "RGB", bgr_as_rgb);

    cv::Mat bgra;
    cv::cvtColor(bgr, bgra, cv::COLOR_BGR2BGRA);
    for (int y = 0; y < h; ++y)
      for (int x = 0; x < w; ++x) bgra.at<cv::Vec4b>(y, x)[3] = static_cast<uint8_t>(x * 9 + y);  // ignored
    p.colour_type = PNG_COLOR_TYPE_RGB_ALPHA;
    p.rows = png_rows(bgra);
    check(p, expected_colour, "RGBA (alpha ignored)", bgr_as_rgb);

    p.colour_type = PNG_COLOR_TYPE_GRAY_ALPHA;
    p.rows.clear();
    for (int y = 0; y < h; ++y) {
      std::vector<uint8_t> row;
      for (int x = 0; x < w; ++x) row.insert(row.end(), {grey.at<uint8_t>(y, x), static_cast<uint8_t>(255 - x)});
      p.rows.push_back(row);
    }
    check(p, grey, "grey + alpha");

    // Palette of 16 colours, 4 bits per index, with a tRNS chunk (ignored).
    p.colour_type = PNG_COLOR_TYPE_PALETTE;
    p.bit_depth = 4;
    p.palette.clear();
    for (int i = 0; i < 16; ++i)
      p.palette.push_back({static_cast<png_byte>(i * 16), static_cast<png_byte>(255 - i * 11), static_cast<png_byte>(i * i)});
    p.trns = {0, 128, 255};
    p.rows.clear();
    cv::Mat expected_palette(h, w, CV_8UC1), expected_palette_rgb(h, w, CV_8UC3);
    for (int y = 0; y < h; ++y) {
      std::vector<uint8_t> row((w + 1) / 2, 0);
      for (int x = 0; x < w; ++x) {
        const int index = (x + 3 * y) % 16;
        row[x / 2] |= static_cast<uint8_t>(x % 2 ? index : index << 4);
        const png_color& c = p.palette[index];
        expected_palette.at<uint8_t>(y, x) = detail::grey_of(c.red, c.green, c.blue);
        expected_palette_rgb.at<cv::Vec3b>(y, x) = cv::Vec3b(c.red, c.green, c.blue);
      }
      p.rows.push_back(row);
    }
    check(p, expected_palette, "4-bit palette with tRNS", expected_palette_rgb);
    p.palette.clear();
    p.trns.clear();

    // 1-, 2- and 4-bit grey expand to the full 8-bit range.
    for (const int depth : {1, 2, 4}) {
      p.colour_type = PNG_COLOR_TYPE_GRAY;
      p.bit_depth = depth;
      p.rows.clear();
      const int levels = (1 << depth) - 1;
      cv::Mat expected(h, w, CV_8UC1);
      for (int y = 0; y < h; ++y) {
        std::vector<uint8_t> row((w * depth + 7) / 8, 0);
        for (int x = 0; x < w; ++x) {
          const int v = (x + y) % (levels + 1);
          const int bit = x * depth;
          row[bit / 8] |= static_cast<uint8_t>(v << (8 - depth - bit % 8));
          expected.at<uint8_t>(y, x) = static_cast<uint8_t>(v * 255 / levels);
        }
        p.rows.push_back(row);
      }
      check(p, expected, depth == 1 ? "1-bit grey" : depth == 2 ? "2-bit grey" : "4-bit grey");
    }
    p.bit_depth = 8;
  }
}

TEST(PlatformImage, PngSixteenBitAndOtherSizesAreRefusedBeforeWriting) {
  cv::Mat wide(12, 10, CV_16UC1);
  for (int i = 0; i < 120; ++i) wide.at<uint16_t>(i / 10, i % 10) = static_cast<uint16_t>(i * 500);
  const std::vector<uint8_t> png16 = encode_png(wide);
  EXPECT_EQ(decode(png16, 10, 12).result.status, CodecStatus::kUnsupported);
  const Decoded other = decode(encode_png(noise_image(10, 12, CV_8UC1, 5)), 11, 12);
  EXPECT_EQ(other.result.status, CodecStatus::kSizeMismatch);
  EXPECT_EQ(cv::countNonZero(other.padded != 0xa5), 0) << "nothing written";
  // The 16-bit encoder writes big-endian samples (PNG byte order): decoding the
  // same file as 8-bit after stripping is not offered, but its IHDR says 16.
  ASSERT_GT(png16.size(), 25u);
  EXPECT_EQ(png16[24], 16);
}

TEST(PlatformImage, JpegRoundTripsInGreyAndColour) {
  const int w = 64, h = 48;
  const cv::Mat bgr = smooth_bgr(w, h);
  const cv::Mat grey = bgr_to_grey(bgr);
  for (const int quality : {75, 95, 100}) {
    const std::vector<uint8_t> from_grey = encode_jpeg(grey, {quality});
    ASSERT_EQ(detect_format(from_grey.data(), from_grey.size()), ImageFormat::kJpeg);
    const Decoded g = decode(from_grey, w, h);
    ASSERT_TRUE(g.result.ok()) << g.result.reason;
    EXPECT_LE(max_difference(g.grey, grey), quality == 100 ? 1 : 4) << "grey, quality " << quality;
    EXPECT_TRUE(g.padding_intact);
    // Colour: the decoder hands out the luma plane, the BT.601 grey of the colours.
    const Decoded c = decode(encode_jpeg(bgr, {quality}), w, h);
    ASSERT_TRUE(c.result.ok()) << c.result.reason;
    EXPECT_LE(max_difference(c.grey, grey), quality == 100 ? 2 : 4) << "colour, quality " << quality;
    // As RGB: a grey file replicates the grey decode; a colour file is libjpeg's
    // RGB, near the encoded colours, and its grey within a level of the luma plane.
    GreyDecoder decoder;
    const Decoded gr = decode_rgb(decoder, from_grey, w, h);
    ASSERT_TRUE(gr.result.ok()) << gr.result.reason;
    EXPECT_TRUE(equal(gr.rgb, converted(g.grey, cv::COLOR_GRAY2RGB))) << "grey file as RGB, quality " << quality;
    const Decoded cr = decode_rgb(decoder, encode_jpeg(bgr, {quality}), w, h);
    ASSERT_TRUE(cr.result.ok()) << cr.result.reason;
    EXPECT_TRUE(cr.padding_intact);
    EXPECT_LE(max_difference(cr.rgb, converted(bgr, cv::COLOR_BGR2RGB)), quality == 100 ? 3 : 8)
        << "colour as RGB, quality " << quality;
    EXPECT_LE(max_difference(grey_of_rgb(cr.rgb), c.grey), 1) << "grey of the RGB, quality " << quality;
  }
  // Lower quality, smaller file; RGB input of the swapped image is the same file.
  EXPECT_LT(encode_jpeg(bgr, {50}).size(), encode_jpeg(bgr, {100}).size());
  cv::Mat rgb;
  cv::cvtColor(bgr, rgb, cv::COLOR_BGR2RGB);
  ImageView view = view_of(rgb);
  view.layout = PixelLayout::kRgb8;
  std::vector<uint8_t> from_rgb;
  ASSERT_TRUE(encode_jpeg(view, {}, from_rgb).ok());
  EXPECT_EQ(from_rgb, encode_jpeg(bgr));
  // One decoder, many images (the decompressor object is reused), also after an error.
  GreyDecoder decoder;
  const std::vector<uint8_t> jpeg = encode_jpeg(bgr);
  std::vector<uint8_t> broken = jpeg;
  broken.resize(200);
  const Decoded first = decode(decoder, jpeg, w, h);
  EXPECT_EQ(decode(decoder, to_bytes("\xff\xd8\xff garbage"), w, h).result.status, CodecStatus::kCorruptData);
  decode(decoder, broken, w, h);
  const Decoded again = decode(decoder, jpeg, w, h);
  ASSERT_TRUE(again.result.ok());
  EXPECT_TRUE(equal(first.grey, again.grey));
}

TEST(PlatformImage, CmykJpegDecodesToGreyAndRgbAlike) {
  const int w = 24, h = 16;
  std::vector<uint8_t> cmyk(static_cast<size_t>(4 * w * h));
  cv::Mat expected_rgb(h, w, CV_8UC3);
  for (int y = 0; y < h; ++y)
    for (int x = 0; x < w; ++x) {
      uint8_t* p = &cmyk[4 * (static_cast<size_t>(y) * w + x)];
      p[0] = static_cast<uint8_t>(250 - 4 * x);  // inverted: 255 is no ink
      p[1] = static_cast<uint8_t>(120 + 5 * y);
      p[2] = static_cast<uint8_t>(200 - 2 * x - y);
      p[3] = static_cast<uint8_t>(230 - y);
      for (int c = 0; c < 3; ++c)  // R = K - (255 - C) K / 256
        expected_rgb.at<cv::Vec3b>(y, x)[c] = static_cast<uint8_t>(p[3] - ((255 - p[c]) * p[3] >> 8));
    }
  const std::vector<uint8_t> jpeg = cmyk_jpeg(cmyk, w, h);
  GreyDecoder decoder;
  const Decoded grey = decode(decoder, jpeg, w, h);
  ASSERT_TRUE(grey.result.ok()) << grey.result.reason;
  const Decoded rgb = decode_rgb(decoder, jpeg, w, h);
  ASSERT_TRUE(rgb.result.ok()) << rgb.result.reason;
  EXPECT_TRUE(rgb.padding_intact);
  EXPECT_LE(max_difference(rgb.rgb, expected_rgb), 3) << "quality 100 keeps the inks within a few levels";
  // Both modes convert the same decoded CMYK rows: the grey of the RGB is the grey decode.
  EXPECT_TRUE(equal(grey_of_rgb(rgb.rgb), grey.grey));
}

TEST(PlatformImage, PnmAndBmpDecode) {
  const int w = 37, h = 13;  // odd width: BMP rows carry padding
  const cv::Mat grey = noise_image(w, h, CV_8UC1, 6);
  const cv::Mat bgr = noise_image(w, h, CV_8UC3, 7);
  const cv::Mat expected = bgr_to_grey(bgr);
  cv::Mat bgra;
  cv::cvtColor(bgr, bgra, cv::COLOR_BGR2BGRA);
  struct Case {
    const char* name;
    std::string bytes;
    cv::Mat expected;
    cv::Mat expected_rgb;  // empty: `expected` replicated
  };
  const cv::Mat bgr_as_rgb = converted(bgr, cv::COLOR_BGR2RGB);
  // An 8-bit BMP whose palette holds colours (blue, green, red entries after the headers).
  std::string bmp_colour_palette = test::encode_bmp(grey);
  cv::Mat expected_palette(h, w, CV_8UC1), expected_palette_rgb(h, w, CV_8UC3);
  const auto palette_colour = [](int i) {
    return cv::Vec3b(static_cast<uint8_t>(i), static_cast<uint8_t>(255 - i), static_cast<uint8_t>(i * 7));
  };
  for (int i = 0; i < 256; ++i) {
    const cv::Vec3b c = palette_colour(i);  // R, G, B
    bmp_colour_palette[54 + 4 * i] = static_cast<char>(c[2]);
    bmp_colour_palette[54 + 4 * i + 1] = static_cast<char>(c[1]);
    bmp_colour_palette[54 + 4 * i + 2] = static_cast<char>(c[0]);
  }
  for (int y = 0; y < h; ++y)
    for (int x = 0; x < w; ++x) {
      const cv::Vec3b c = palette_colour(grey.at<uint8_t>(y, x));
      expected_palette_rgb.at<cv::Vec3b>(y, x) = c;
      expected_palette.at<uint8_t>(y, x) = detail::grey_of(c[0], c[1], c[2]);
    }
  // 1- and 4-bit BMPs (bottom-up, rows padded to 4 bytes) with colour palettes.
  const auto indexed_bmp = [&](uint32_t bpp, cv::Mat& grey_out, cv::Mat& rgb_out) {
    const uint32_t colours = 1u << bpp, row_bytes = (static_cast<uint32_t>(w) * bpp + 31) / 32 * 4;
    const uint32_t offset = 14 + 40 + 4 * colours;
    std::string s = "BM";
    test::put_le(s, offset + row_bytes * h, 4);
    test::put_le(s, 0, 4);
    test::put_le(s, offset, 4);
    // BITMAPINFOHEADER: size, width, height, planes, bpp, BI_RGB; image bytes,
    // resolution x and y, colours used, colours important.
    for (const auto& [v, bytes] : std::vector<std::pair<uint32_t, int>>{
             {40, 4}, {w, 4}, {h, 4}, {1, 2}, {bpp, 2}, {0, 4},
             {row_bytes * h, 4}, {2835, 4}, {2835, 4}, {colours, 4}, {0, 4}})
      test::put_le(s, v, bytes);
    for (uint32_t i = 0; i < colours; ++i) {  // blue, green, red, reserved
      const cv::Vec3b c = palette_colour(static_cast<int>(i * 37 + 11));
      test::put_le(s, c[2] | (c[1] << 8) | (c[0] << 16), 4);
    }
    grey_out.create(h, w, CV_8UC1);
    rgb_out.create(h, w, CV_8UC3);
    for (int r = 0; r < h; ++r) {
      const int y = h - 1 - r;
      std::string row(row_bytes, '\0');
      for (int x = 0; x < w; ++x) {
        const uint32_t index = (grey.at<uint8_t>(y, x) + x) % colours;
        const uint32_t bit = static_cast<uint32_t>(x) * bpp;
        row[bit / 8] = static_cast<char>(row[bit / 8] | (index << (8 - bpp - bit % 8)));
        const cv::Vec3b c = palette_colour(static_cast<int>(index * 37 + 11));
        rgb_out.at<cv::Vec3b>(y, x) = c;
        grey_out.at<uint8_t>(y, x) = detail::grey_of(c[0], c[1], c[2]);
      }
      s += row;
    }
    return s;
  };
  cv::Mat grey_1, rgb_1, grey_4, rgb_4;
  const std::string bmp_1 = indexed_bmp(1, grey_1, rgb_1), bmp_4 = indexed_bmp(4, grey_4, rgb_4);
  std::string p6_maxval_15 = "P6\n37 13\n15\n";
  cv::Mat expected_rgb_15(h, w, CV_8UC3);
  for (int i = 0; i < 3 * w * h; ++i) {
    p6_maxval_15.push_back(static_cast<char>(bgr.data[i] % 16));
    expected_rgb_15.data[i] = static_cast<uint8_t>(std::min(255, (bgr.data[i] % 16 * 255 + 7) / 15));
  }
  std::string p5_maxval_15 = "P5\n# a comment\n37 13\n15\n";
  cv::Mat expected_15(h, w, CV_8UC1);
  for (int i = 0; i < w * h; ++i) {
    p5_maxval_15.push_back(static_cast<char>(grey.data[i] % 16));
    expected_15.data[i] = static_cast<uint8_t>(std::min(255, (grey.data[i] % 16 * 255 + 7) / 15));
  }
  std::string p4 = "P4 37 13\n";
  cv::Mat expected_bits(h, w, CV_8UC1);
  for (int y = 0; y < h; ++y) {
    std::string row((w + 7) / 8, '\0');
    for (int x = 0; x < w; ++x) {
      const bool black = grey.at<uint8_t>(y, x) & 1;
      if (black) row[x / 8] = static_cast<char>(row[x / 8] | (0x80 >> (x % 8)));
      expected_bits.at<uint8_t>(y, x) = black ? 0 : 255;
    }
    p4 += row;
  }
  const std::vector<Case> cases = {
      {"P5", test::encode_pnm(grey), grey, {}},
      {"P6", test::encode_pnm(bgr), expected, bgr_as_rgb},
      {"P5 maxval 15 (scaled)", p5_maxval_15, expected_15, {}},
      {"P6 maxval 15 (scaled)", p6_maxval_15, bgr_to_grey(converted(expected_rgb_15, cv::COLOR_RGB2BGR)),
       expected_rgb_15},
      {"P4 bitmap", p4, expected_bits, {}},
      {"BMP 8-bit palette", test::encode_bmp(grey), grey, {}},
      {"BMP 8-bit colour palette", bmp_colour_palette, expected_palette, expected_palette_rgb},
      {"BMP 1-bit colour palette", bmp_1, grey_1, rgb_1},
      {"BMP 4-bit colour palette", bmp_4, grey_4, rgb_4},
      {"BMP 24-bit", test::encode_bmp(bgr), expected, bgr_as_rgb},
      {"BMP 24-bit top-down", test::encode_bmp(bgr, true), expected, bgr_as_rgb},
      {"BMP 32-bit", test::encode_bmp(bgra), expected, bgr_as_rgb},
  };
  GreyDecoder decoder;
  for (const Case& c : cases) {
    const Decoded d = decode(decoder, to_bytes(c.bytes), w, h);
    ASSERT_TRUE(d.result.ok()) << c.name << ": " << d.result.reason;
    EXPECT_TRUE(equal(d.grey, c.expected)) << c.name << ": max difference " << max_difference(d.grey, c.expected);
    EXPECT_TRUE(d.padding_intact) << c.name;
    const Decoded r = decode_rgb(decoder, to_bytes(c.bytes), w, h);
    ASSERT_TRUE(r.result.ok()) << c.name << " as RGB: " << r.result.reason;
    const cv::Mat rgb = c.expected_rgb.empty() ? converted(c.expected, cv::COLOR_GRAY2RGB) : c.expected_rgb;
    EXPECT_TRUE(equal(r.rgb, rgb)) << c.name << " as RGB: max difference " << max_difference(r.rgb, rgb);
    EXPECT_TRUE(r.padding_intact) << c.name << " as RGB";
    EXPECT_TRUE(equal(grey_of_rgb(r.rgb), d.grey)) << c.name << ": grey of the RGB is the grey decode";
  }
  // Layouts not read: ASCII PNM, RLE and 16-bit BMP, 16-bit PNM.
  std::string rle = test::encode_bmp(grey);
  rle[30] = 1;  // BI_RLE8
  std::string bmp16 = test::encode_bmp(grey);
  bmp16[28] = 16;
  for (const auto& [name, bytes] : std::vector<std::pair<const char*, std::string>>{
           {"P2 ASCII", "P2\n2 1\n255\n0 255\n"},
           {"RLE BMP", rle},
           {"16-bit BMP", bmp16},
           {"16-bit PGM", "P5\n37 13\n65535\n" + std::string(w * h * 2, '\x01')}}) {
    EXPECT_EQ(decode(decoder, to_bytes(bytes), w, h).result.status, CodecStatus::kUnsupported) << name;
  }
}

TEST(PlatformImage, JpegWithCorruptScanDataIsCorruptNotAFrame) {
  // libjpeg decodes a scan cut short (an end-of-image marker in the middle of
  // the entropy-coded data) into grey blocks with a warning only.
  const int w = 64, h = 48;
  const std::vector<uint8_t> good = encode_jpeg(smooth_bgr(w, h));
  size_t sos = 0;
  for (size_t i = 0; i + 1 < good.size(); ++i)
    if (good[i] == 0xff && good[i + 1] == 0xda) sos = i;
  ASSERT_GT(sos, 0u);
  std::vector<uint8_t> cut(good.begin(), good.begin() + static_cast<std::ptrdiff_t>(sos + (good.size() - sos) / 3));
  cut.push_back(0xff);
  cut.push_back(0xd9);
  const Decoded d = decode(cut, w, h);
  EXPECT_EQ(d.result.status, CodecStatus::kCorruptData) << (d.result.reason ? d.result.reason : "");
  EXPECT_TRUE(decode(good, w, h).result.ok());
}

TEST(PlatformImage, CorruptAndCutDataGiveAStatusNeverACrash) {
  const int w = 40, h = 30;
  const cv::Mat bgr = smooth_bgr(w, h);
  const std::vector<std::pair<const char*, std::vector<uint8_t>>> files = {
      {"PNG grey", encode_png(bgr_to_grey(bgr))},
      {"PNG colour", encode_png(bgr)},
      {"JPEG", encode_jpeg(bgr)},
      {"BMP", to_bytes(test::encode_bmp(bgr))},
      {"PPM", to_bytes(test::encode_pnm(bgr))},
  };
  GreyDecoder decoder;
  decoder.configure(w);
  std::mt19937 rng(11);
  for (const auto& [name, good] : files) {
    ASSERT_TRUE(decode(decoder, good, w, h).result.ok()) << name;
    // Every cut: a cut PNG, BMP or PPM is corrupt; a cut JPEG fails in the
    // header or is refused for its cut scan (a libjpeg warning).
    for (size_t n = 1; n < good.size(); n += (n < 64 ? 1 : 7)) {
      const std::vector<uint8_t> cut(good.begin(), good.begin() + static_cast<std::ptrdiff_t>(n));
      const CodecResult r = decode(decoder, cut, w, h).result;
      const Decoded as_rgb = decode_rgb(decoder, cut, w, h);
      EXPECT_EQ(as_rgb.result.status, r.status) << name << " cut at " << n << " as RGB: " << as_rgb.result.reason;
      EXPECT_TRUE(as_rgb.padding_intact) << name << " cut at " << n << " as RGB";
      // (A cut inside the signature is no longer recognisable at all.)
      if (std::string(name) != "JPEG") {
        EXPECT_TRUE(r.status == CodecStatus::kCorruptData || (n < 8 && r.status == CodecStatus::kNotAnImage))
            << name << " cut at " << n << ": " << r.reason;
      }
      EXPECT_NE(r.reason, nullptr);
    }
    // Random bytes flipped: any status, with a reason, and the decoder still
    // decodes the good file afterwards.
    for (int trial = 0; trial < 200; ++trial) {
      std::vector<uint8_t> bad = good;
      for (int k = 0; k < 4; ++k) bad[rng() % bad.size()] = static_cast<uint8_t>(rng());
      const CodecResult r = decode(decoder, bad, w, h).result;
      EXPECT_TRUE(r.ok() || std::strlen(r.reason) > 0) << name;
    }
    EXPECT_TRUE(decode(decoder, good, w, h).result.ok()) << name << " after corrupt input";
  }
  EXPECT_EQ(decode(decoder, to_bytes("GIF89a...."), w, h).result.status, CodecStatus::kNotAnImage);
  EXPECT_EQ(decoder.decode(nullptr, 0, {nullptr, w, h, w}).status, CodecStatus::kBadArgument);
  std::vector<uint8_t> frame(static_cast<size_t>(w) * h);
  const std::vector<uint8_t> png = encode_png(bgr);
  EXPECT_EQ(decoder.decode(png.data(), png.size(), {frame.data(), w, h, w - 1}).status, CodecStatus::kBadArgument)
      << "stride below the width";
  std::vector<uint8_t> rgb(3 * frame.size());
  EXPECT_EQ(decoder.decode(png.data(), png.size(), {rgb.data(), w, h, 3 * w - 1, 3}).status, CodecStatus::kBadArgument)
      << "RGB stride below three times the width";
  EXPECT_EQ(decoder.decode(png.data(), png.size(), {rgb.data(), w, h, 3 * w, 2}).status, CodecStatus::kBadArgument)
      << "2 channels";
  EXPECT_TRUE(decoder.decode(png.data(), png.size(), {rgb.data(), w, h, 3 * w, 3}).ok());
  // A size mismatch writes nothing in RGB either.
  const Decoded other = decode(decoder, png, w + 1, h, 3);
  EXPECT_EQ(other.result.status, CodecStatus::kSizeMismatch);
  EXPECT_EQ(cv::countNonZero(other.padded != 0xa5), 0) << "nothing written";
}

TEST(PlatformImage, PngDecodingAllocatesNothingAfterConfigure) {
  const int w = 640, h = 480;
  const std::vector<uint8_t> grey = encode_png(noise_image(w, h, CV_8UC1, 8));
  const std::vector<uint8_t> colour = encode_png(smooth_bgr(w, h));
  GreyDecoder decoder;
  decoder.configure(w);
  std::vector<uint8_t> frame(static_cast<size_t>(w) * h), rgb_frame(3 * frame.size());
  const GreyTarget target{frame.data(), w, h, w};
  const GreyTarget rgb_target{rgb_frame.data(), w, h, 3 * w, 3};
  ASSERT_TRUE(decoder.decode(grey.data(), grey.size(), target).ok());
  EXPECT_EQ(decoder.last_png_heap_bytes(), 0u) << "libpng's state fits the arena";
  ASSERT_TRUE(decoder.decode(colour.data(), colour.size(), target).ok());
  EXPECT_EQ(decoder.last_png_heap_bytes(), 0u);
  for (const auto* png : {&grey, &colour}) {
    ASSERT_TRUE(decoder.decode(png->data(), png->size(), rgb_target).ok());
    EXPECT_EQ(decoder.last_png_heap_bytes(), 0u) << "RGB";
  }
  const bool counting = test::allocation_counting_works();
  test::begin_counting_allocations();
  bool ok = true;
  for (int i = 0; i < 5; ++i) {
    ok &= decoder.decode(grey.data(), grey.size(), target).ok();
    ok &= decoder.decode(colour.data(), colour.size(), target).ok();
    ok &= decoder.decode(grey.data(), grey.size(), rgb_target).ok();
    ok &= decoder.decode(colour.data(), colour.size(), rgb_target).ok();
  }
  const long long allocations = test::end_counting_allocations();
  EXPECT_TRUE(ok);
  if (counting) {
    EXPECT_EQ(allocations, 0);
  } else {
    std::printf("[   NOTE   ] allocation count not checked: no counter in effect (test_platform_alloc.hpp)\n");
  }
}

TEST(PlatformImage, FileHelpersThrowOneLineNamingTheFile) {
  test::TempDir tmp;
  const cv::Mat bgr = smooth_bgr(20, 10);
  write_png_file(tmp.file("a.png"), bgr);
  const cv::Mat grey = read_grey_image_file(tmp.file("a.png"));
  EXPECT_TRUE(equal(grey, bgr_to_grey(bgr)));
  test::write_file(tmp.file("b.jpg"), test::encode_image(bgr, ".jpg"));
  EXPECT_LE(max_difference(read_grey_image_file(tmp.file("b.jpg")), bgr_to_grey(bgr)), 4);
  try {
    write_png_file(tmp.file("no/such/dir/x.png"), bgr);
    ADD_FAILURE() << "no OutputError";
  } catch (const OutputError& e) {
    EXPECT_EQ(std::string(e.what()), tmp.file("no/such/dir/x.png") + ": cannot write the PNG: No such file or directory");
  }
  test::write_file(tmp.file("cut.png"), test::read_file(tmp.file("a.png")).substr(0, 60));
  try {
    read_grey_image_file(tmp.file("cut.png"));
    ADD_FAILURE() << "no InputError";
  } catch (const InputError& e) {
    EXPECT_EQ(std::string(e.what()), tmp.file("cut.png") + ": truncated PNG (chunks end before IEND)");
  }
  EXPECT_THROW(read_grey_image_file(tmp.file("missing.png")), InputError);
  EXPECT_THROW(view_of(cv::Mat(4, 4, CV_32F)), std::invalid_argument);
}

namespace {

std::string device_error(const std::function<void()>& f) {
  try {
    f();
  } catch (const DeviceError& e) {
    return e.what();
  }
  return "(no DeviceError)";
}

}  // namespace

TEST(PlatformVideoPlugin, LoadFailuresAreOneLineNamingTheFile) {
  namespace video = platform::video;
  const std::string missing = device_error([] { video::load_video_plugin("/nonexistent/libhandcap_video.so"); });
  EXPECT_EQ(missing.rfind("video support (/nonexistent/libhandcap_video.so) cannot be loaded: ", 0), 0u) << missing;
  EXPECT_EQ(missing.find('\n'), std::string::npos);
  // A real shared library that is not the plug-in.
  const std::string foreign = device_error([] { video::load_video_plugin("libz.so.1"); });
  EXPECT_EQ(foreign, "video support (libz.so.1) is not a handcap video plug-in (no handcap_video_plugin symbol)");
  // The build's plug-in loads and describes itself.
  const video::VideoPluginApi& api = video::video_plugin();
  EXPECT_EQ(api.abi_version, video::kVideoPluginAbiVersion);
  EXPECT_NE(std::string(api.description).find("videoio"), std::string::npos);
}

TEST(PlatformVideoPlugin, ProgramReportsAMissingPluginAndFindsItsOwn) {
  test::TempDir tmp;
  test::write_file(tmp.file("clip.mp4"), "not a video, but a file the plug-in has to be loaded for\n");
  std::string err;
  {
    test::ScopedEnv env("HANDCAP_VIDEO_PLUGIN", tmp.file("gone/libhandcap_video.so"));
    EXPECT_EQ(test::run_handcap("track --source 'file:" + tmp.file("clip.mp4") + "'", nullptr, &err), 4) << err;
  }
  EXPECT_NE(err.find("video support (" + tmp.file("gone/libhandcap_video.so") + ") cannot be loaded"), std::string::npos)
      << err;
  EXPECT_NE(err.find("(from HANDCAP_VIDEO_PLUGIN)"), std::string::npos) << err;
  // Without the variable the program loads the plug-in beside it: the file
  // is then refused by the demuxers, an input error.
  {
    test::ScopedEnv env("HANDCAP_VIDEO_PLUGIN", "");
    EXPECT_EQ(test::run_handcap("track --source 'file:" + tmp.file("clip.mp4") + "'", nullptr, &err), 3) << err;
  }
  EXPECT_NE(err.find("cannot open (no FFMPEG/GStreamer demuxer accepted it)"), std::string::npos) << err;
}
