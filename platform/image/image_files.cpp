#include "platform/image/image_files.hpp"

#include <cerrno>
#include <cstdio>
#include <cstring>
#include <stdexcept>

#include "platform/errors.hpp"
#include "platform/sources/image_decoder.hpp"
#include "platform/sources/image_header.hpp"

namespace handcap::platform::image {

ImageView view_of(const cv::Mat& image) {
  ImageView v;
  v.data = image.data;
  v.width = image.cols;
  v.height = image.rows;
  v.stride = static_cast<std::ptrdiff_t>(image.step[0]);
  switch (image.type()) {
    case CV_8UC1: v.layout = PixelLayout::kGrey8; break;
    case CV_16UC1: v.layout = PixelLayout::kGrey16; break;
    case CV_8UC3: v.layout = PixelLayout::kBgr8; break;
    default: throw std::invalid_argument("image codecs take 8-bit grey, 16-bit grey or 8-bit BGR images");
  }
  if (image.empty() || image.dims != 2) throw std::invalid_argument("image codecs take a non-empty 2-D image");
  return v;
}

cv::Mat read_grey_image_file(const std::string& path) {
  std::vector<uint8_t> bytes;
  // Tools read whatever size the file has (the frame sources bound it by the frame size).
  constexpr size_t kMaxToolFileBytes = size_t{1} << 30;
  if (const char* why = platform::read_image_file(path.c_str(), kMaxToolFileBytes, bytes)) throw InputError(path + ": " + why);
  ImageHeader header;
  const char* why = probe_image_header(bytes.data(), bytes.size(), header);
  if (why == nullptr) why = check_image_complete(header, bytes.data(), bytes.size());
  if (why != nullptr) throw InputError(path + ": " + why);
  cv::Mat grey(header.height, header.width, CV_8UC1);
  GreyDecoder decoder;
  const CodecResult r = decoder.decode(bytes.data(), bytes.size(),
                                       {grey.data, grey.cols, grey.rows, static_cast<std::ptrdiff_t>(grey.step[0])});
  if (!r.ok()) throw InputError(path + ": " + r.reason);
  return grey;
}

std::vector<uint8_t> encode_png(const cv::Mat& image, const PngWriteOptions& options) {
  std::vector<uint8_t> out;
  const CodecResult r = encode_png(view_of(image), options, out);
  if (!r.ok()) throw std::runtime_error(r.reason);
  return out;
}

std::vector<uint8_t> encode_jpeg(const cv::Mat& image, const JpegWriteOptions& options) {
  std::vector<uint8_t> out;
  const CodecResult r = encode_jpeg(view_of(image), options, out);
  if (!r.ok()) throw std::runtime_error(r.reason);
  return out;
}

void write_png_file(const std::string& path, const cv::Mat& image, const PngWriteOptions& options) {
  std::vector<uint8_t> bytes;
  const CodecResult r = encode_png(view_of(image), options, bytes);
  if (!r.ok()) throw OutputError(path + ": cannot encode the PNG: " + r.reason);
  std::FILE* f = std::fopen(path.c_str(), "wb");
  if (f == nullptr) throw OutputError(path + ": cannot write the PNG: " + std::strerror(errno));
  const bool written = std::fwrite(bytes.data(), 1, bytes.size(), f) == bytes.size();
  const int write_errno = errno;
  const bool closed = std::fclose(f) == 0;
  if (!written || !closed) throw OutputError(path + ": cannot write the PNG: " + std::strerror(written ? errno : write_errno));
}

}  // namespace handcap::platform::image
