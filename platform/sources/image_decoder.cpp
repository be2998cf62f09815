#include "platform/sources/image_decoder.hpp"

#include <cerrno>
#include <cstdint>

#include <fcntl.h>
#include <sys/stat.h>
#include <unistd.h>

#include "platform/sources/bad_frame_reasons.hpp"

namespace handcap::platform {

namespace {

// Files opened for reading are closed on every path out of read_image_file.
struct FdCloser {
  int fd;
  ~FdCloser() {
    if (fd >= 0) ::close(fd);
  }
};

// The catalogue reason for a codec failure after the header checks passed.
const char* reason_for(image::CodecStatus status) noexcept {
  switch (status) {
    case image::CodecStatus::kSizeMismatch: return reason::kDecoderSize;
    case image::CodecStatus::kUnsupported: return reason::kUnsupportedLayout;
    case image::CodecStatus::kNotAnImage: return reason::kNotAnImage;
    case image::CodecStatus::kOk:
    case image::CodecStatus::kCorruptData:
    case image::CodecStatus::kBadArgument:
    case image::CodecStatus::kOutOfMemory: break;
  }
  return reason::kCorruptData;
}

// Upper bound for probing a file whose frame size is not yet known.
constexpr size_t kMaxProbeBytes = size_t{256} << 20;

}  // namespace

const char* read_image_file(const char* path, size_t max_bytes, std::vector<uint8_t>& out) noexcept {
  out.clear();
  // O_NONBLOCK: opening a FIFO with no writer must not hang the stream.
  const int fd = ::open(path, O_RDONLY | O_CLOEXEC | O_NONBLOCK | O_NOCTTY);
  if (fd < 0) return (errno == ENOENT || errno == ENOTDIR) ? reason::kMissingFile : reason::kUnreadable;
  FdCloser closer{fd};
  struct stat st {};
  if (::fstat(fd, &st) != 0) return reason::kUnreadable;
  if (!S_ISREG(st.st_mode)) return reason::kNotRegularFile;
  if (st.st_size == 0) return reason::kEmptyFile;
  if (static_cast<unsigned long long>(st.st_size) > max_bytes) return reason::kFileTooLarge;
  const auto size = static_cast<size_t>(st.st_size);
  try {
    out.resize(size);  // within the reserved capacity on the per-frame path
  } catch (...) {
    return reason::kFileTooLarge;
  }
  size_t done = 0;
  while (done < size) {
    const ssize_t n = ::read(fd, out.data() + done, size - done);
    if (n < 0 && errno == EINTR) continue;
    if (n <= 0) break;  // the file shrank while being read: decode what is there
    done += static_cast<size_t>(n);
  }
  out.resize(done);
  return done == 0 ? reason::kEmptyFile : nullptr;
}

const char* probe_image_file(const char* path, ImageHeader& header) noexcept {
  std::vector<uint8_t> bytes;
  if (const char* r = read_image_file(path, kMaxProbeBytes, bytes)) return r;
  if (const char* r = probe_image_header(bytes.data(), bytes.size(), header)) return r;
  return check_image_complete(header, bytes.data(), bytes.size());
}

void GreyFrameDecoder::configure(int width, int height, bool reserve_file_buffer, FrameLayout layout) {
  width_ = width;
  height_ = height;
  layout_ = layout;
  max_file_bytes_ = size_t{16} * static_cast<size_t>(width) * static_cast<size_t>(height) + (size_t{1} << 20);
  bytes_.clear();
  if (reserve_file_buffer) bytes_.reserve(max_file_bytes_);
  codec_.configure(width);
}

FrameStatus GreyFrameDecoder::decode_file(const char* path, uint8_t* dst, const char*& why) noexcept {
  if (const char* r = read_image_file(path, max_file_bytes_, bytes_)) {
    why = r;
    return FrameStatus::kBadFrame;
  }
  return decode_memory(bytes_.data(), bytes_.size(), dst, why);
}

FrameStatus GreyFrameDecoder::decode_memory(const uint8_t* data, size_t size, uint8_t* dst, const char*& why) noexcept {
  ImageHeader header;
  const char* r = size > static_cast<size_t>(INT32_MAX) ? reason::kFileTooLarge : probe_image_header(data, size, header);
  if (r == nullptr && (header.width != width_ || header.height != height_)) r = reason::kOtherSize;
  if (r == nullptr) r = check_image_complete(header, data, size);
  if (r != nullptr) {
    why = r;
    return FrameStatus::kBadFrame;
  }
  const int channels = bytes_per_pixel(layout_);
  const image::CodecResult decoded =
      codec_.decode(data, size, {dst, width_, height_, static_cast<std::ptrdiff_t>(channels) * width_, channels});
  if (!decoded.ok()) {
    why = reason_for(decoded.status);
    return FrameStatus::kBadFrame;
  }
  why = "";
  return FrameStatus::kOk;
}

}  // namespace handcap::platform
