// JPEG through libjpeg-turbo (libjpeg 6.2 API). Decoding to grey asks libjpeg
// for JCS_GRAYSCALE output: for YCbCr files it hands out the Y plane as decoded
// (no chroma upsampling, no colour conversion), which is what OpenCV's decoder
// returned for IMREAD_GRAYSCALE. Decoding to RGB asks for JCS_RGB (libjpeg
// upsamples the chroma and converts; grey files are replicated by libjpeg).
// CMYK/YCCK files (Adobe, inverted) are read as CMYK rows and converted here.
//
// setjmp discipline as in png_codec.cpp: JpegErrorManager::jump is set by the
// function driving libjpeg (run_jpeg_decode, run_jpeg_encode), which holds only
// trivially destructible locals; the decompressor object survives an error and
// is replaced by a fresh one for the next image (decode_jpeg).
#include <cstring>

#include "platform/image/codec_state.hpp"

namespace handcap::platform::image {

namespace {

constexpr CodecResult kJpegCorrupt{CodecStatus::kCorruptData, "JPEG: corrupt image data (libjpeg failed)"};
constexpr CodecResult kJpegCorruptScan{CodecStatus::kCorruptData, "JPEG: corrupt scan data (libjpeg warned)"};
constexpr CodecResult kJpegSize{CodecStatus::kSizeMismatch, "JPEG: image size differs from the destination"};
constexpr CodecResult kJpegPrecision{CodecStatus::kUnsupported, "JPEG: not 8-bit precision"};
constexpr CodecResult kJpegColourSpace{CodecStatus::kUnsupported, "JPEG: unsupported colour space"};

struct JpegDecodeJob {
  jpeg_decompress_struct* cinfo;
  detail::JpegErrorManager* err;
  const uint8_t* data;
  size_t size;
  GreyTarget dst;
  uint8_t* cmyk_row;  // 4 x width bytes
  CodecResult early;  // refusal found in the header
};

bool run_jpeg_decode(JpegDecodeJob* job) noexcept {
  if (setjmp(job->err->jump)) return false;
  j_decompress_ptr c = job->cinfo;
  jpeg_mem_src(c, job->data, static_cast<unsigned long>(job->size));
  jpeg_read_header(c, TRUE);
  if (c->image_width != static_cast<JDIMENSION>(job->dst.width) ||
      c->image_height != static_cast<JDIMENSION>(job->dst.height)) {
    job->early = kJpegSize;
    return true;
  }
  if (c->data_precision != 8) {
    job->early = kJpegPrecision;
    return true;
  }
  bool cmyk = false;
  switch (c->jpeg_color_space) {
    case JCS_GRAYSCALE:
    case JCS_YCbCr:
    case JCS_RGB:
      c->out_color_space = detail::rgb_target(job->dst) ? JCS_RGB : JCS_GRAYSCALE;
      break;
    case JCS_CMYK:
    case JCS_YCCK:
      c->out_color_space = JCS_CMYK;
      cmyk = true;
      break;
    default:
      job->early = kJpegColourSpace;
      return true;
  }
  jpeg_start_decompress(c);
  // Rows libjpeg hands out must be the target's rows exactly (checked, not assumed).
  if (!cmyk && c->output_components != job->dst.channels) {
    job->early = kJpegColourSpace;
    return true;
  }
  while (c->output_scanline < c->output_height) {
    const int y = static_cast<int>(c->output_scanline);
    JSAMPROW row = cmyk ? job->cmyk_row : detail::target_row(job->dst, y);
    // A memory source never suspends: 0 rows can only mean a broken stream.
    if (jpeg_read_scanlines(c, &row, 1) != 1) return false;
    if (cmyk) detail::row_to_target(job->cmyk_row, detail::RowLayout::kInvertedCmyk, job->dst, y);
  }
  jpeg_finish_decompress(c);
  return true;
}

}  // namespace

CodecResult GreyDecoder::decode_jpeg(const uint8_t* data, size_t size, const GreyTarget& dst) noexcept {
  if (data == nullptr || size == 0 || !detail::valid_target(dst)) return detail::kBadTarget;
  if (!ensure_scratch(dst.width)) return detail::kNoMemory;
  State& s = *state_;
  // A fresh decompressor per image: libjpeg keeps the quantisation and Huffman
  // tables an image defined in the object and uses them for a later stream
  // that does not define its own, so with one object reused across frames a
  // frame's pixels depended on the frames before it (and a JPEG without DQT,
  // refused by a fresh decoder, decoded with the last frame's tables).
  // Creating one costs a few small mallocs next to the image's working memory.
  if (!detail::renew_jpeg_decompressor(s)) return detail::kNoMemory;
  JpegDecodeJob job{&s.jpeg, &s.jpeg_error, data, size, dst, s.row.data(), {}};
  s.jpeg_error.pub.num_warnings = 0;
  const bool ran = run_jpeg_decode(&job);
  // Frees the image's working memory whatever happened (a no-op after
  // jpeg_finish_decompress).
  jpeg_abort_decompress(&s.jpeg);
  if (!ran) return kJpegCorrupt;
  // libjpeg fills corrupt entropy-coded data in (grey blocks) and only warns:
  // such a frame is not the camera's picture.
  if (job.early.ok() && s.jpeg_error.pub.num_warnings > 0) return kJpegCorruptScan;
  return job.early;
}

namespace {

constexpr CodecResult kJpegWriteFailed{CodecStatus::kCorruptData, "JPEG: libjpeg could not encode the image"};
constexpr CodecResult kJpegNoMemory{CodecStatus::kOutOfMemory, "JPEG: out of memory"};

// libjpeg destination that appends to a vector through a fixed chunk. An
// allocation failure becomes a libjpeg error outside the catch block.
struct VectorDestination {
  jpeg_destination_mgr pub;  // first member: libjpeg sees a jpeg_destination_mgr*
  std::vector<uint8_t>* out;
  bool out_of_memory;
  JOCTET chunk[16384];
};

void append_chunk(j_compress_ptr c, size_t bytes) {
  auto* d = reinterpret_cast<VectorDestination*>(c->dest);
  bool failed = false;
  try {
    d->out->insert(d->out->end(), d->chunk, d->chunk + bytes);
  } catch (...) {
    failed = true;
  }
  if (failed) {
    d->out_of_memory = true;
    c->err->error_exit(reinterpret_cast<j_common_ptr>(c));
  }
  d->pub.next_output_byte = d->chunk;
  d->pub.free_in_buffer = sizeof d->chunk;
}

void init_vector_destination(j_compress_ptr c) {
  auto* d = reinterpret_cast<VectorDestination*>(c->dest);
  d->pub.next_output_byte = d->chunk;
  d->pub.free_in_buffer = sizeof d->chunk;
}
boolean empty_vector_destination(j_compress_ptr c) {
  append_chunk(c, sizeof reinterpret_cast<VectorDestination*>(c->dest)->chunk);
  return TRUE;
}
void term_vector_destination(j_compress_ptr c) {
  auto* d = reinterpret_cast<VectorDestination*>(c->dest);
  append_chunk(c, sizeof d->chunk - d->pub.free_in_buffer);
}

struct JpegEncodeJob {
  jpeg_compress_struct cinfo;
  detail::JpegErrorManager err;
  VectorDestination dest;
  ImageView image;
  int quality;
  bool created;
};

bool run_jpeg_encode(JpegEncodeJob* job) noexcept {
  if (setjmp(job->err.jump)) return false;
  jpeg_compress_struct* c = &job->cinfo;
  jpeg_create_compress(c);
  job->created = true;
  job->dest.pub.init_destination = init_vector_destination;
  job->dest.pub.empty_output_buffer = empty_vector_destination;
  job->dest.pub.term_destination = term_vector_destination;
  c->dest = &job->dest.pub;
  const ImageView& img = job->image;
  c->image_width = static_cast<JDIMENSION>(img.width);
  c->image_height = static_cast<JDIMENSION>(img.height);
  c->input_components = img.layout == PixelLayout::kGrey8 ? 1 : 3;
  c->in_color_space = img.layout == PixelLayout::kGrey8  ? JCS_GRAYSCALE
                      : img.layout == PixelLayout::kBgr8 ? JCS_EXT_BGR
                                                         : JCS_RGB;
  jpeg_set_defaults(c);
  jpeg_set_quality(c, job->quality, TRUE);
  jpeg_start_compress(c, TRUE);
  const auto* base = static_cast<const uint8_t*>(img.data);
  while (c->next_scanline < c->image_height) {
    JSAMPROW row = const_cast<JSAMPROW>(base + static_cast<std::ptrdiff_t>(c->next_scanline) * img.stride);
    jpeg_write_scanlines(c, &row, 1);
  }
  jpeg_finish_compress(c);
  return true;
}

}  // namespace

CodecResult encode_jpeg(const ImageView& image, const JpegWriteOptions& options, std::vector<uint8_t>& out) noexcept {
  out.clear();
  const size_t channels = image.layout == PixelLayout::kGrey8 ? 1 : 3;
  if (image.layout == PixelLayout::kGrey16) return {CodecStatus::kUnsupported, "JPEG: 16-bit samples cannot be written"};
  if (image.data == nullptr || image.width <= 0 || image.height <= 0 || image.width > 65500 || image.height > 65500 ||
      image.stride < static_cast<std::ptrdiff_t>(channels * static_cast<size_t>(image.width)))
    return {CodecStatus::kBadArgument, "JPEG: image is empty, too large or its stride too small"};
  if (options.quality < 1 || options.quality > 100) return {CodecStatus::kBadArgument, "JPEG: quality outside 1..100"};
  // ~17 KiB with the chunk: on the heap, not on a tool thread's stack.
  std::unique_ptr<JpegEncodeJob> job;
  try {
    job = std::make_unique<JpegEncodeJob>();
  } catch (...) {
    return kJpegNoMemory;
  }
  detail::install_jpeg_error_handlers(job->err);
  job->cinfo.err = &job->err.pub;
  job->dest.out = &out;
  job->image = image;
  job->quality = options.quality;
  const bool ok = run_jpeg_encode(job.get());
  if (job->created) jpeg_destroy_compress(&job->cinfo);
  if (ok) return {};
  out.clear();
  return job->dest.out_of_memory ? kJpegNoMemory : kJpegWriteFailed;
}

}  // namespace handcap::platform::image
