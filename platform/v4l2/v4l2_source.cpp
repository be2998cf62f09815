#include "platform/v4l2/v4l2_source.hpp"

#include <algorithm>
#include <cerrno>
#include <cstring>

#include <fcntl.h>
#include <linux/videodev2.h>
#include <sys/mman.h>

#include <fmt/format.h>
#include <spdlog/spdlog.h>

#include "platform/clock/monotonic_clock.hpp"
#include "platform/errors.hpp"
#include "platform/sources/bad_frame_reasons.hpp"

namespace handcap::platform {

namespace {

// Preference order of the formats this source reads (the brief: GREY first as
// it needs no conversion, then packed YUV, then MJPEG which needs decoding).
constexpr uint32_t kPreferred[] = {V4L2_PIX_FMT_GREY, V4L2_PIX_FMT_YUYV, V4L2_PIX_FMT_YVYU, V4L2_PIX_FMT_UYVY,
                                   V4L2_PIX_FMT_VYUY, V4L2_PIX_FMT_MJPEG, V4L2_PIX_FMT_JPEG};

bool is_supported(uint32_t f) { return std::find(std::begin(kPreferred), std::end(kPreferred), f) != std::end(kPreferred); }

std::string fourcc_name(uint32_t f) {
  char c[5];
  fourcc_to_chars(f, c);
  return c;
}

uint32_t fourcc_from(const std::string& s) {
  std::string padded = s;
  padded.resize(4, ' ');
  return v4l2_fourcc(padded[0], padded[1], padded[2], padded[3]);
}

// The RGB conversion of a packed format (colour mode); kNone: none (VYUY has
// no cvtColor code, MJPEG is decoded instead).
RgbSource rgb_source_of(uint32_t f) {
  switch (f) {
    case V4L2_PIX_FMT_GREY: return RgbSource::kGrey;
    case V4L2_PIX_FMT_YUYV: return RgbSource::kYuyv;
    case V4L2_PIX_FMT_YVYU: return RgbSource::kYvyu;
    case V4L2_PIX_FMT_UYVY: return RgbSource::kUyvy;
    default: return RgbSource::kNone;
  }
}

bool is_mjpeg(uint32_t f) { return f == V4L2_PIX_FMT_MJPEG || f == V4L2_PIX_FMT_JPEG; }

// Formats the source can deliver in `layout`.
bool readable_in(uint32_t f, FrameLayout layout) {
  return is_supported(f) && (layout == FrameLayout::kGrey8 || is_mjpeg(f) || rgb_source_of(f) != RgbSource::kNone);
}

// Errors that mean the device node is gone or unusable for good.
bool is_gone(int err) { return err == ENODEV || err == ENXIO || err == EBADF || err == ENOENT || err == EPIPE; }

}  // namespace

V4l2Source::V4l2Source(std::string device, SourceOptions options, V4l2Io& io)
    : device_(std::move(device)), options_(std::move(options)), io_(io) {}

V4l2Source::~V4l2Source() { stop(); }

void V4l2Source::fail(const std::string& what) {
  const std::string message = "v4l2:" + device_ + ": " + what;
  release();
  throw DeviceError(message);
}

SourceInfo V4l2Source::configure() {
  stop();
  fd_ = io_.open(device_.c_str(), O_RDWR | O_NONBLOCK | O_CLOEXEC);
  if (fd_ < 0) {
    const int err = errno;
    if (err == ENOENT || err == ENODEV || err == ENXIO) fail("no such device");
    if (err == EACCES || err == EPERM) fail("permission denied (is the user in the 'video' group?)");
    if (err == EBUSY) fail("device busy (another program is capturing)");
    fail(std::string("cannot open: ") + std::strerror(err));
  }

  v4l2_capability cap{};
  if (io_.ioctl(fd_, VIDIOC_QUERYCAP, &cap) != 0) fail("not a V4L2 device (VIDIOC_QUERYCAP failed)");
  const uint32_t caps = (cap.capabilities & V4L2_CAP_DEVICE_CAPS) ? cap.device_caps : cap.capabilities;
  if (!(caps & V4L2_CAP_VIDEO_CAPTURE)) {
    if (caps & V4L2_CAP_VIDEO_CAPTURE_MPLANE) fail("multi-planar capture devices are not supported (use libcamera)");
    fail("not a video capture device");
  }
  if (!(caps & V4L2_CAP_STREAMING)) fail("no streaming I/O (mmap) support");
  const std::string card(reinterpret_cast<const char*>(cap.card),
                         strnlen(reinterpret_cast<const char*>(cap.card), sizeof cap.card));
  const std::string driver(reinterpret_cast<const char*>(cap.driver),
                           strnlen(reinterpret_cast<const char*>(cap.driver), sizeof cap.driver));

  // Formats the device offers.
  std::vector<uint32_t> offered;
  for (uint32_t i = 0; i < 64; ++i) {
    v4l2_fmtdesc desc{};
    desc.index = i;
    desc.type = V4L2_BUF_TYPE_VIDEO_CAPTURE;
    if (io_.ioctl(fd_, VIDIOC_ENUM_FMT, &desc) != 0) break;
    offered.push_back(desc.pixelformat);
  }
  auto offers = [&](uint32_t f) { return std::find(offered.begin(), offered.end(), f) != offered.end(); };
  std::string offered_names;
  for (uint32_t f : offered) offered_names += (offered_names.empty() ? "" : ", ") + fourcc_name(f);
  if (offered_names.empty()) offered_names = "none";

  uint32_t chosen = 0;
  if (!options_.pixel_format.empty()) {
    chosen = fourcc_from(options_.pixel_format);
    if (!is_supported(chosen))
      fail("pixel format " + options_.pixel_format + " is not supported (GREY, YUYV, YVYU, UYVY, VYUY, MJPG, JPEG)");
    if (!readable_in(chosen, options_.layout))
      fail("pixel format " + options_.pixel_format +
           " cannot be converted to RGB (GREY, YUYV, YVYU, UYVY, MJPG, JPEG can)");
    if (!offers(chosen)) fail("pixel format " + options_.pixel_format + " is not offered (offers " + offered_names + ")");
  } else {
    for (uint32_t f : kPreferred) {
      if (offers(f) && readable_in(f, options_.layout)) {
        chosen = f;
        break;
      }
    }
    if (chosen == 0) fail("no supported pixel format (offers " + offered_names + "; wants GREY, YUYV, UYVY or MJPG)");
  }

  v4l2_format fmt{};
  fmt.type = V4L2_BUF_TYPE_VIDEO_CAPTURE;
  if (io_.ioctl(fd_, VIDIOC_G_FMT, &fmt) != 0) fail("VIDIOC_G_FMT failed");
  if (options_.width > 0 && options_.height > 0) {
    fmt.fmt.pix.width = static_cast<uint32_t>(options_.width);
    fmt.fmt.pix.height = static_cast<uint32_t>(options_.height);
  }
  fmt.fmt.pix.pixelformat = chosen;
  fmt.fmt.pix.field = V4L2_FIELD_NONE;
  fmt.fmt.pix.bytesperline = 0;  // let the driver choose
  if (io_.ioctl(fd_, VIDIOC_S_FMT, &fmt) != 0) fail(std::string("VIDIOC_S_FMT failed: ") + std::strerror(errno));
  if (fmt.fmt.pix.pixelformat != chosen)
    fail("driver replaced pixel format " + fourcc_name(chosen) + " by " + fourcc_name(fmt.fmt.pix.pixelformat));
  width_ = static_cast<int>(fmt.fmt.pix.width);
  height_ = static_cast<int>(fmt.fmt.pix.height);
  if (width_ <= 0 || height_ <= 0 || width_ > kMaxImageSide || height_ > kMaxImageSide)
    fail(fmt::format("driver reports an unusable size {}x{}", width_, height_));
  // The memory budget is checked before any buffer is mapped or sized.
  try {
    check_frame_budget("v4l2:" + device_, width_, height_, options_);
  } catch (const InputError&) {
    release();
    throw;
  }
  if (options_.width > 0 && options_.height > 0 && (width_ != options_.width || height_ != options_.height))
    spdlog::warn("v4l2:{}: asked for {}x{}, the driver gives {}x{}", device_, options_.width, options_.height, width_,
                 height_);
  pixel_format_ = chosen;
  mjpeg_ = is_mjpeg(chosen);
  rgb_source_ = options_.layout == FrameLayout::kRgb8 ? rgb_source_of(chosen) : RgbSource::kNone;
  warm_up_rgb_from_camera(rgb_source_, width_, height_);
  layout_ = (chosen == V4L2_PIX_FMT_GREY)                                     ? PackedLayout::kGrey
            : (chosen == V4L2_PIX_FMT_YUYV || chosen == V4L2_PIX_FMT_YVYU) ? PackedLayout::kYuyv
                                                                             : PackedLayout::kUyvy;
  if (mjpeg_) {
    stride_ = 0;
    frame_bytes_ = 0;
    mjpeg_decoder_.configure(width_, height_, /*reserve_file_buffer=*/false, options_.layout);
  } else {
    const size_t row = packed_row_bytes(layout_, width_);
    stride_ = fmt.fmt.pix.bytesperline == 0 ? row : fmt.fmt.pix.bytesperline;
    if (stride_ < row) fail(fmt::format("driver reports {} bytes per line, a row needs {}", stride_, row));
    frame_bytes_ = packed_frame_bytes(layout_, width_, height_, stride_);
  }

  // Frame rate: request it when asked, then read what the driver runs at.
  v4l2_streamparm parm{};
  parm.type = V4L2_BUF_TYPE_VIDEO_CAPTURE;
  if (options_.fps > 0 && io_.ioctl(fd_, VIDIOC_G_PARM, &parm) == 0 &&
      (parm.parm.capture.capability & V4L2_CAP_TIMEPERFRAME)) {
    parm.parm.capture.timeperframe.numerator = 1000;
    parm.parm.capture.timeperframe.denominator = static_cast<uint32_t>(options_.fps * 1000.0 + 0.5);
    if (io_.ioctl(fd_, VIDIOC_S_PARM, &parm) != 0)
      spdlog::warn("v4l2:{}: the driver refused {:.3g} fps", device_, options_.fps);
  }
  parm = v4l2_streamparm{};
  parm.type = V4L2_BUF_TYPE_VIDEO_CAPTURE;
  fps_ = 30.0;
  if (io_.ioctl(fd_, VIDIOC_G_PARM, &parm) == 0 && parm.parm.capture.timeperframe.numerator > 0 &&
      parm.parm.capture.timeperframe.denominator > 0)
    fps_ = static_cast<double>(parm.parm.capture.timeperframe.denominator) / parm.parm.capture.timeperframe.numerator;

  // Buffers: requested once, mapped once, recycled for the whole run.
  v4l2_requestbuffers req{};
  req.count = static_cast<uint32_t>(std::clamp(options_.buffer_count, 2, 32));
  req.type = V4L2_BUF_TYPE_VIDEO_CAPTURE;
  req.memory = V4L2_MEMORY_MMAP;
  if (io_.ioctl(fd_, VIDIOC_REQBUFS, &req) != 0) fail("no mmap streaming buffers (VIDIOC_REQBUFS failed)");
  if (req.count < 2) fail(fmt::format("the driver granted only {} buffer(s)", req.count));
  buffers_.assign(req.count, MappedBuffer{});
  for (uint32_t i = 0; i < req.count; ++i) {
    v4l2_buffer buf{};
    buf.index = i;
    buf.type = V4L2_BUF_TYPE_VIDEO_CAPTURE;
    buf.memory = V4L2_MEMORY_MMAP;
    if (io_.ioctl(fd_, VIDIOC_QUERYBUF, &buf) != 0) fail(fmt::format("VIDIOC_QUERYBUF {} failed", i));
    if (!mjpeg_ && buf.length < frame_bytes_)
      fail(fmt::format("buffer {} holds {} bytes, a frame needs {}", i, buf.length, frame_bytes_));
    void* p = io_.mmap(buf.length, PROT_READ | PROT_WRITE, MAP_SHARED, fd_, static_cast<off_t>(buf.m.offset));
    if (p == MAP_FAILED) fail(fmt::format("mmap of buffer {} failed: {}", i, std::strerror(errno)));
    buffers_[i] = {static_cast<uint8_t*>(p), buf.length};
  }

  SourceInfo info;
  info.width = width_;
  info.height = height_;
  info.fps = fps_;
  info.frame_count = -1;
  info.live = true;
  info.paced = true;
  info.layout = options_.layout;
  info.description = fmt::format("v4l2:{} {} '{}' {} {}x{} @ {:.3g} fps, {} buffers{}", device_, driver, card,
                                 fourcc_name(pixel_format_), width_, height_, fps_, buffers_.size(),
                                 options_.layout == FrameLayout::kRgb8 ? ", RGB" : "");
  return info;
}

void V4l2Source::start() {
  if (fd_ < 0 || buffers_.empty()) throw DeviceError("v4l2:" + device_ + ": start() before configure()");
  if (streaming_) return;
  for (uint32_t i = 0; i < buffers_.size(); ++i) {
    v4l2_buffer buf{};
    buf.index = i;
    buf.type = V4L2_BUF_TYPE_VIDEO_CAPTURE;
    buf.memory = V4L2_MEMORY_MMAP;
    if (io_.ioctl(fd_, VIDIOC_QBUF, &buf) != 0) fail(fmt::format("VIDIOC_QBUF {} failed: {}", i, std::strerror(errno)));
  }
  queued_ = static_cast<int>(buffers_.size());
  int type = V4L2_BUF_TYPE_VIDEO_CAPTURE;
  if (io_.ioctl(fd_, VIDIOC_STREAMON, &type) != 0) fail(std::string("VIDIOC_STREAMON failed: ") + std::strerror(errno));
  streaming_ = true;
  device_lost_ = lost_reported_ = have_sequence_ = false;
  next_index_ = 0;
  stats_ = V4l2Stats{};
}

FrameStatus V4l2Source::lost(FrameMeta& meta) noexcept {
  device_lost_ = true;
  meta.index = next_index_;
  meta.capture_ns = steady_now_ns();
  meta.reason = "";
  meta.status = lost_reported_ ? FrameStatus::kEndOfStream : FrameStatus::kDeviceLost;
  lost_reported_ = true;
  return meta.status;
}

FrameStatus V4l2Source::convert(const MappedBuffer& buffer, size_t bytes_used, uint8_t* dst, const char*& why) noexcept {
  if (bytes_used > buffer.length) bytes_used = buffer.length;
  if (mjpeg_) {
    if (bytes_used == 0) {
      why = reason::kEmptyBuffer;
      return FrameStatus::kBadFrame;
    }
    return mjpeg_decoder_.decode_memory(buffer.data, bytes_used, dst, why);
  }
  if (bytes_used < frame_bytes_) {
    why = bytes_used == 0 ? reason::kEmptyBuffer : reason::kShortBuffer;
    return FrameStatus::kBadFrame;
  }
  if (options_.layout == FrameLayout::kRgb8) {
    if (!rgb_from_camera(rgb_source_, buffer.data, stride_, nullptr, 0, dst, width_, height_)) {
      why = reason::kCorruptData;
      return FrameStatus::kBadFrame;
    }
  } else {
    grey_from_packed(layout_, buffer.data, stride_, dst, width_, height_);
  }
  why = "";
  return FrameStatus::kOk;
}

FrameStatus V4l2Source::read(uint8_t* dst, FrameMeta& meta) noexcept {
  if (!streaming_) {  // not started, or stopped (also after a loss)
    meta.status = FrameStatus::kEndOfStream;
    meta.reason = "";
    return meta.status;
  }
  if (device_lost_) return lost(meta);
  if (queued_ == 0) return lost(meta);  // every buffer failed to re-queue: nothing can arrive

  pollfd p{};
  p.fd = fd_;
  p.events = POLLIN;
  const int rc = io_.poll(&p, 1, std::max(0, options_.timeout_ms));
  if (rc < 0 && errno != EINTR) return lost(meta);
  if (rc <= 0) {  // timeout, or a signal (the caller decides whether to go on)
    ++stats_.timeouts;
    meta.index = next_index_;
    meta.capture_ns = steady_now_ns();
    meta.reason = "";
    meta.status = FrameStatus::kTimeout;
    return meta.status;
  }
  if (p.revents & POLLNVAL) return lost(meta);

  v4l2_buffer buf{};
  buf.type = V4L2_BUF_TYPE_VIDEO_CAPTURE;
  buf.memory = V4L2_MEMORY_MMAP;
  if (io_.ioctl(fd_, VIDIOC_DQBUF, &buf) != 0) {
    const int err = errno;
    if (err == EAGAIN && !(p.revents & (POLLERR | POLLHUP))) {  // spurious wake-up
      ++stats_.timeouts;
      meta.index = next_index_;
      meta.capture_ns = steady_now_ns();
      meta.reason = "";
      meta.status = FrameStatus::kTimeout;
      return meta.status;
    }
    if (err == EIO) {  // "temporary problems like signal loss" (V4L2 spec, VIDIOC_DQBUF)
      ++stats_.bad_frames;
      meta.index = next_index_++;
      meta.capture_ns = steady_now_ns();
      meta.reason = reason::kDriverError;
      meta.status = FrameStatus::kBadFrame;
      return meta.status;
    }
    return lost(meta);  // ENODEV and friends, or an error state with nothing to dequeue
  }
  --queued_;
  const int64_t now = steady_now_ns();
  meta.index = next_index_++;
  meta.capture_ns = now;
  if ((buf.flags & V4L2_BUF_FLAG_TIMESTAMP_MASK) == V4L2_BUF_FLAG_TIMESTAMP_MONOTONIC)
    meta.capture_ns = plausible_timestamp_ns(timeval_to_ns(buf.timestamp.tv_sec, buf.timestamp.tv_usec), now);
  if (buf.index >= buffers_.size()) {
    ++stats_.bad_frames;
    meta.reason = reason::kUnknownBuffer;
    meta.status = FrameStatus::kBadFrame;
    return meta.status;
  }
  if (have_sequence_ && buf.sequence > last_sequence_ + 1) stats_.dropped += buf.sequence - last_sequence_ - 1;
  have_sequence_ = true;
  last_sequence_ = buf.sequence;

  const char* why = "";
  if (buf.flags & V4L2_BUF_FLAG_ERROR) {
    why = reason::kDriverError;
    meta.status = FrameStatus::kBadFrame;
  } else {
    meta.status = convert(buffers_[buf.index], buf.bytesused, dst, why);
  }
  meta.reason = why;
  if (meta.status == FrameStatus::kOk)
    ++stats_.frames;
  else
    ++stats_.bad_frames;

  // Hand the same buffer back to the driver. If the device vanished in between,
  // this frame is still delivered and the next read() reports the loss.
  v4l2_buffer back{};
  back.index = buf.index;
  back.type = V4L2_BUF_TYPE_VIDEO_CAPTURE;
  back.memory = V4L2_MEMORY_MMAP;
  if (io_.ioctl(fd_, VIDIOC_QBUF, &back) == 0)
    ++queued_;
  else if (is_gone(errno))
    device_lost_ = true;
  return meta.status;
}

void V4l2Source::release() noexcept {
  for (auto& b : buffers_) {
    if (b.data) io_.munmap(b.data, b.length);
    b = MappedBuffer{};
  }
  if (fd_ >= 0 && !buffers_.empty()) {
    v4l2_requestbuffers req{};  // count 0 frees the driver's buffers
    req.type = V4L2_BUF_TYPE_VIDEO_CAPTURE;
    req.memory = V4L2_MEMORY_MMAP;
    io_.ioctl(fd_, VIDIOC_REQBUFS, &req);
  }
  buffers_.clear();
  if (fd_ >= 0) io_.close(fd_);
  fd_ = -1;
  queued_ = 0;
}

void V4l2Source::stop() noexcept {
  const bool was_streaming = streaming_;
  if (streaming_ && fd_ >= 0) {
    int type = V4L2_BUF_TYPE_VIDEO_CAPTURE;
    io_.ioctl(fd_, VIDIOC_STREAMOFF, &type);  // fails harmlessly on a lost device
  }
  streaming_ = false;
  if (was_streaming && (stats_.dropped > 0 || stats_.bad_frames > 0)) {
    try {
      spdlog::debug("v4l2:{}: {} frames, {} bad, {} dropped by the driver, {} timeouts", device_, stats_.frames,
                    stats_.bad_frames, stats_.dropped, stats_.timeouts);
    } catch (...) {
    }
  }
  release();
}

}  // namespace handcap::platform
