// Direct V4L2 capture (single-planar VIDEO_CAPTURE, mmap streaming I/O).
//
// configure(): open, VIDIOC_QUERYCAP, format negotiation (GREY, then YUYV, then
// UYVY, then MJPEG unless SourceOptions::pixel_format forces one), VIDIOC_S_PARM
// for the rate, VIDIOC_REQBUFS + QUERYBUF + mmap of every buffer (once).
// start(): every buffer queued, STREAMON. read(): poll with the timeout ->
// DQBUF -> luma copied (GREY/YUYV/UYVY) or decoded (MJPEG) into dst -> QBUF the
// same buffer back. No allocation per frame on the GREY/YUYV/UYVY paths.
// Colour mode (SourceOptions::layout kRgb8): GREY replicated, YUYV/YVYU/UYVY
// through cv::cvtColor (COLOR_YUV2RGB_*), MJPEG decoded as RGB; VYUY is not
// offered (no cvtColor code) and refused when forced.
// A device that disappears (ENODEV, POLLERR/POLLHUP) gives kDeviceLost once and
// kEndOfStream after it; stop() then releases everything without failing.
#pragma once

#include <cstdint>
#include <string>
#include <vector>

#include "platform/sources/frame_source.hpp"
#include "platform/sources/image_decoder.hpp"
#include "platform/sources/pixel_formats.hpp"
#include "platform/v4l2/v4l2_io.hpp"

namespace handcap::platform {

struct V4l2Stats {
  long long frames = 0;      // kOk frames delivered
  long long bad_frames = 0;  // kBadFrame
  long long timeouts = 0;    // kTimeout
  long long dropped = 0;     // gaps in the driver's buffer sequence numbers
};

class V4l2Source final : public FrameSource {
 public:
  // `device` is the node path ("/dev/video0"). `io` is borrowed and must outlive
  // the source (tests pass a fake device).
  explicit V4l2Source(std::string device, SourceOptions options = {}, V4l2Io& io = system_v4l2_io());
  ~V4l2Source() override;
  V4l2Source(const V4l2Source&) = delete;
  V4l2Source& operator=(const V4l2Source&) = delete;

  // Throws DeviceError: "v4l2:/dev/video99: no such device", "...: not a V4L2
  // device", "...: no supported pixel format (offers NV12; wants GREY, YUYV, UYVY or MJPG)".
  SourceInfo configure() override;
  void start() override;
  FrameStatus read(uint8_t* dst, FrameMeta& meta) noexcept override;
  void stop() noexcept override;

  uint32_t pixel_format() const noexcept { return pixel_format_; }  // V4L2 fourcc in use
  size_t stride() const noexcept { return stride_; }
  int buffer_count() const noexcept { return static_cast<int>(buffers_.size()); }
  const V4l2Stats& stats() const noexcept { return stats_; }

 private:
  struct MappedBuffer {
    uint8_t* data = nullptr;
    size_t length = 0;
  };

  [[noreturn]] void fail(const std::string& what);
  void release() noexcept;  // unmap, free the driver's buffers, close
  FrameStatus lost(FrameMeta& meta) noexcept;
  FrameStatus convert(const MappedBuffer& buffer, size_t bytes_used, uint8_t* dst, const char*& why) noexcept;

  std::string device_;
  SourceOptions options_;
  V4l2Io& io_;
  int fd_ = -1;
  uint32_t pixel_format_ = 0;
  PackedLayout layout_ = PackedLayout::kGrey;
  RgbSource rgb_source_ = RgbSource::kNone;  // colour mode, packed formats
  bool mjpeg_ = false;
  int width_ = 0, height_ = 0;
  size_t stride_ = 0;
  size_t frame_bytes_ = 0;  // bytes a complete packed frame occupies
  double fps_ = 30.0;
  std::vector<MappedBuffer> buffers_;
  int queued_ = 0;  // buffers currently owned by the driver
  bool streaming_ = false;
  bool device_lost_ = false;
  bool lost_reported_ = false;
  bool have_sequence_ = false;
  uint32_t last_sequence_ = 0;
  long long next_index_ = 0;
  GreyFrameDecoder mjpeg_decoder_;
  V4l2Stats stats_;
};

}  // namespace handcap::platform
