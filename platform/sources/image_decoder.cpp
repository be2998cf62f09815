#include "platform/sources/image_decoder.hpp"

#include <cerrno>
#include <cstdint>

#include <fcntl.h>
#include <sys/stat.h>
#include <unistd.h>

#include <opencv2/core.hpp>
#include <opencv2/imgcodecs.hpp>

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

void GreyFrameDecoder::configure(int width, int height, bool reserve_file_buffer) {
  width_ = width;
  height_ = height;
  max_file_bytes_ = size_t{16} * static_cast<size_t>(width) * static_cast<size_t>(height) + (size_t{1} << 20);
  bytes_.clear();
  if (reserve_file_buffer) bytes_.reserve(max_file_bytes_);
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
  try {
    // Headers over borrowed memory: neither Mat allocates. imdecode writes into
    // `frame` in place because its size and type already match (Mat::create is
    // then a no-op); anything else means the codec disagreed with the header.
    const cv::Mat encoded(1, static_cast<int>(size), CV_8UC1, const_cast<uint8_t*>(data));
    cv::Mat frame(height_, width_, CV_8UC1, dst);
    cv::imdecode(encoded, cv::IMREAD_GRAYSCALE | cv::IMREAD_IGNORE_ORIENTATION, &frame);
    if (frame.empty()) {
      why = reason::kCorruptData;
      return FrameStatus::kBadFrame;
    }
    if (frame.data != dst || frame.cols != width_ || frame.rows != height_ || frame.type() != CV_8UC1) {
      why = reason::kDecoderSize;
      return FrameStatus::kBadFrame;
    }
  } catch (...) {
    why = reason::kCorruptData;
    return FrameStatus::kBadFrame;
  }
  why = "";
  return FrameStatus::kOk;
}

}  // namespace handcap::platform
