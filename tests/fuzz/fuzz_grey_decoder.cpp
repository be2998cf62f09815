// libFuzzer target: the frame decoding path, any bytes as one encoded frame.
//
//   1. The frame sources' path (platform/sources/image_decoder.hpp): header
//      probe and container checks, then GreyFrameDecoder::decode_memory into a
//      frame of the size the header announces, as an image sequence does once
//      it has learnt its size from the first frame.
//   2. platform/image's GreyDecoder alone (PNG, JPEG, PNM, BMP to grey), with
//      none of those checks in front: truncated and corrupt containers reach
//      libpng, libjpeg and the PNM/BMP readers. One decoder is reused across
//      inputs as on the per-frame path, the destination has a padded stride
//      and is allocated to its last byte (ASan sees any write past it).
//   3. GreyDecoder into a fixed 32x24 frame: an image of any other size must be
//      refused before a pixel is written.
//   4. Steps 2 and 3 into RGB targets (the colour sources' mode): a frame the
//      grey path decodes must decode as RGB too, and for PNG, PNM and BMP the
//      grey of the RGB (rgb_to_grey) must be the grey frame.
//
// Findings: crashes and sanitizer reports, leaks, hangs, a status/reason pair
// that breaks the documented contract, or the two paths disagreeing (a frame
// the sources accept must decode to the same pixels with the reused decoder).
#include <cstddef>
#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <vector>

#include "platform/image/image_codecs.hpp"
#include "platform/sources/image_decoder.hpp"
#include "platform/sources/image_header.hpp"

namespace {

namespace img = handcap::platform::image;
using handcap::platform::FrameStatus;
using handcap::platform::GreyFrameDecoder;
using handcap::platform::ImageHeader;

// Larger frames are legal but slow to decode under ASan; the header checks
// (which refuse absurd sizes) still run for them.
constexpr long long kMaxFuzzPixels = 1LL << 20;
constexpr int kFixedW = 32, kFixedH = 24;
constexpr std::ptrdiff_t kStridePad = 3;

[[noreturn]] void finding(const char* what, const char* detail = "") {
  std::fprintf(stderr, "FINDING: %s %s\n", what, detail);
  std::abort();
}

// A destination of w x h pixels of `channels` bytes (1 grey, 3 RGB) with a
// padded stride, sized to exactly the last pixel of the last row.
struct Frame {
  int w, h, channels;
  std::ptrdiff_t stride;
  std::vector<uint8_t> bytes;
  Frame(int width, int height, int pixel_bytes = 1)
      : w(width), h(height), channels(pixel_bytes), stride(pixel_bytes * width + kStridePad),
        bytes(static_cast<size_t>(stride) * static_cast<size_t>(height - 1) +
                  static_cast<size_t>(pixel_bytes) * static_cast<size_t>(width),
              0x5a) {}
  img::GreyTarget target() { return {bytes.data(), w, h, stride, channels}; }
  const uint8_t* row(int y) const { return bytes.data() + static_cast<std::ptrdiff_t>(y) * stride; }
};

void check_result(const img::CodecResult& r) {
  if (r.reason == nullptr) finding("null reason");
  if (r.ok() != (r.status == img::CodecStatus::kOk)) finding("ok() disagrees with the status");
  if (!r.ok() && r.reason[0] == '\0') finding("a failure without a reason", img::to_string(r.status));
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  static img::GreyDecoder* reused = [] {
    auto* d = new img::GreyDecoder();  // lives for the process, as a source's decoder does
    d->configure(kFixedW);
    return d;
  }();

  // 1. Header and the frame sources' path.
  ImageHeader header;
  const char* why = handcap::platform::probe_image_header(data, size, header);
  bool have_size = false;
  if (why == nullptr) {
    if (header.width <= 0 || header.height <= 0 || header.width > handcap::platform::kMaxImageSide ||
        header.height > handcap::platform::kMaxImageSide ||
        static_cast<long long>(header.width) * header.height > handcap::platform::kMaxImagePixels)
      finding("the header probe accepted absurd dimensions");
    (void)handcap::platform::check_image_complete(header, data, size);
    have_size = static_cast<long long>(header.width) * header.height <= kMaxFuzzPixels;
  } else if (why[0] == '\0') {
    finding("the header probe refused without a reason");
  }

  bool source_ok = false;
  std::vector<uint8_t> source_frame;
  if (have_size) {
    GreyFrameDecoder decoder;
    decoder.configure(header.width, header.height, /*reserve_file_buffer=*/false);
    source_frame.assign(static_cast<size_t>(header.width) * static_cast<size_t>(header.height), 0);
    const char* reason = nullptr;
    const FrameStatus st = decoder.decode_memory(data, size, source_frame.data(), reason);
    if (reason == nullptr) finding("decode_memory left the reason null");
    if (st == FrameStatus::kOk && reason[0] != '\0') finding("kOk with a reason", reason);
    if (st != FrameStatus::kOk && (st != FrameStatus::kBadFrame || reason[0] == '\0'))
      finding("a refusal that is not kBadFrame with a reason");
    source_ok = st == FrameStatus::kOk;
  }

  // 2. The codec alone, reused decoder, at the header's size.
  if (have_size) {
    Frame frame(header.width, header.height);
    const img::CodecResult r = reused->decode(data, size, frame.target());
    check_result(r);
    if (source_ok) {
      if (!r.ok()) finding("the reused decoder refuses a frame the source path decoded", r.reason);
      for (int y = 0; y < frame.h; ++y)
        if (std::memcmp(frame.row(y), source_frame.data() + static_cast<size_t>(y) * frame.w,
                        static_cast<size_t>(frame.w)) != 0)
          finding("the reused decoder decodes other pixels than a fresh one");
    }
    if (r.status == img::CodecStatus::kSizeMismatch)
      finding("the decoder sees another size than the header probe", r.reason);
  }

  // 3. The codec into a fixed-size frame (a 32x24 stream meeting this file),
  // grey and RGB.
  for (const int channels : {1, 3}) {
    Frame frame(kFixedW, kFixedH, channels);
    const std::vector<uint8_t> before = frame.bytes;
    const img::CodecResult r = reused->decode(data, size, frame.target());
    check_result(r);
    const bool other_size = why == nullptr && (header.width != kFixedW || header.height != kFixedH);
    if (r.ok() && other_size) finding("an image of another size decoded into a 32x24 frame");
    if (r.status == img::CodecStatus::kSizeMismatch && frame.bytes != before)
      finding("pixels written before the size was refused");
  }

  // 4. RGB at the header's size, against the grey frame of step 1.
  if (have_size) {
    Frame rgb(header.width, header.height, 3);
    const img::CodecResult r = reused->decode(data, size, rgb.target());
    check_result(r);
    if (source_ok && !r.ok()) finding("the RGB decode refuses a frame the grey path decoded", r.reason);
    if (source_ok && r.ok() && img::detect_format(data, size) != img::ImageFormat::kJpeg) {
      std::vector<uint8_t> grey(static_cast<size_t>(rgb.w));
      for (int y = 0; y < rgb.h; ++y) {
        img::rgb_to_grey(rgb.row(y), rgb.w, 1, grey.data());
        if (std::memcmp(grey.data(), source_frame.data() + static_cast<size_t>(y) * rgb.w, grey.size()) != 0)
          finding("the grey of the RGB decode differs from the grey decode");
      }
    }
  }
  return 0;
}
