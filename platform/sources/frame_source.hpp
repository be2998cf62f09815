// The one interface behind which every frame input sits: image sequences,
// video files, V4L2 and libcamera cameras, frames preloaded in memory.
//
// Lifecycle: configure() (open, learn the size, size every buffer; throws) ->
// start() (throws) -> read() per frame (never throws, never allocates on the
// live paths; returns a status) -> stop() (idempotent; the destructor calls it).
// Ownership: open_source() returns the source by unique_ptr; read() borrows the
// caller's frame buffer of SourceInfo::frame_bytes() bytes (width*height in
// grey, width*height*3 in RGB) for the duration of the call.
// docs/sources.md describes the specs, the bad-frame reasons and the limits.
#pragma once

#include <cstddef>
#include <cstdint>
#include <memory>
#include <string>

namespace handcap::platform {

enum class FrameStatus : uint8_t {
  kOk,           // dst holds the frame
  kEndOfStream,  // no more frames (also returned by every read() after kDeviceLost)
  kBadFrame,     // this frame is unusable (meta.reason says why); the stream goes on
  kDeviceLost,   // the camera went away; returned once, then kEndOfStream
  kTimeout,      // a live source produced no frame within SourceOptions::timeout_ms
};

const char* to_string(FrameStatus status) noexcept;

// What read() writes into dst, row after row with no padding:
//   kGrey8: 1 byte a pixel, stride = width;
//   kRgb8:  3 bytes a pixel, R first, stride = 3 * width.
enum class FrameLayout : uint8_t { kGrey8, kRgb8 };

const char* to_string(FrameLayout layout) noexcept;

constexpr int bytes_per_pixel(FrameLayout layout) noexcept { return layout == FrameLayout::kRgb8 ? 3 : 1; }

struct SourceInfo {
  int width = 0, height = 0;
  double fps = 30;
  long long frame_count = -1;  // -1: live/unknown
  bool live = false;
  // Frames come at their rate (fps) rather than as fast as they are read: a
  // camera, or a replay paced like one (MemorySource::set_paced).
  bool paced = false;
  std::string description;     // e.g. "v4l2:/dev/video0 uvcvideo 'USB Camera' YUYV 640x480"
  // The layout read() delivers (SourceOptions::layout, which every source honours).
  FrameLayout layout = FrameLayout::kGrey8;

  // Bytes of one frame: the size of read()'s dst.
  size_t frame_bytes() const noexcept {
    return static_cast<size_t>(width) * static_cast<size_t>(height) * static_cast<size_t>(bytes_per_pixel(layout));
  }
};

struct FrameMeta {
  long long index = 0;                 // 0-based position in the stream (bad frames count)
  int64_t capture_ns = 0;              // steady clock (platform/clock/monotonic_clock.hpp)
  FrameStatus status = FrameStatus::kOk;
  const char* reason = "";             // static string, for bad frames
};

// Largest image a header may announce before it is refused as absurd
// (checked before any allocation or decoding).
inline constexpr int kMaxImageSide = 16384;
inline constexpr long long kMaxImagePixels = 1LL << 26;  // 67 Mpx, e.g. 8192x8192
// Default memory budget of a run's frames: the largest frame (in pixels) a
// source configures. Every frame slot, edge map and raster of the tracker is
// sized from it (about 200 bytes per pixel in all), so 3840x2160 stays below
// 2 GB. SourceOptions::max_frame_pixels (`--max-frame-pixels`) changes it.
inline constexpr long long kDefaultMaxFramePixels = 3840LL * 2160LL;
inline constexpr long long kDefaultMaxMissingFrames = 100;

struct SourceOptions {
  // Cameras: requested capture size (0: the device's current size). Files: the
  // size every frame must have (0: learnt from the first readable frame).
  int width = 0, height = 0;
  // Cameras: requested frame rate (0: the device's current rate). dir: the
  // rate reported (and used for pacing); file: 0 takes the container's rate.
  double fps = 0;
  // dir:/file:/memory: deliver frames at `fps` like a camera (replays for
  // latency tests) instead of as fast as they decode.
  bool paced = false;
  // Live sources: read() returns kTimeout after this long without a frame.
  int timeout_ms = 2000;
  // Live sources: capture buffers queued to the driver.
  int buffer_count = 4;
  // v4l2: force a pixel format ("GREY", "YUYV", "MJPG"); empty: prefer GREY,
  // then YUYV, then MJPEG. libcamera: a libcamera format name ("NV12").
  std::string pixel_format;
  // The frames read() delivers: 8-bit grey (default) or 8-bit RGB.
  FrameLayout layout = FrameLayout::kGrey8;
  // Frames larger than this many pixels are refused by configure() (InputError,
  // exit 3) before any buffer of that size is allocated.
  long long max_frame_pixels = kDefaultMaxFramePixels;
  // Numbered frame files (a sequence's pattern): this many missing in a row
  // end the stream (early_end() says where) instead of a bad frame each up
  // to the declared count. 0: never.
  long long max_missing_frames = kDefaultMaxMissingFrames;
};

// Throws InputError naming `what` when a width x height frame exceeds
// options.max_frame_pixels.
void check_frame_budget(const std::string& what, int width, int height, const SourceOptions& options);

class FrameSource {
 public:
  virtual ~FrameSource() = default;
  virtual SourceInfo configure() = 0;     // opens, learns the size; may allocate; throws InputError / DeviceError with one clear line
  virtual void start() = 0;               // throws DeviceError
  // Decodes the next frame into dst in the configured layout (configure()'s frame_bytes(): grey
  // width*height bytes, stride = width; RGB width*height*3 bytes, stride = 3*width).
  // Never throws; a bad frame (missing, truncated, zero bytes, not an image, other size, absurd
  // header dimensions) returns kBadFrame with meta.reason and the stream goes on; kEndOfStream at the end.
  virtual FrameStatus read(uint8_t* dst, FrameMeta& meta) noexcept = 0;
  virtual void stop() noexcept = 0;
  // True when `path` is a file this source reads (a frame, the video), which
  // no output may overwrite. Start-up only.
  virtual bool reads_file(const std::string& path) const {
    (void)path;
    return false;
  }
  // After kEndOfStream: why the stream ended before its declared end (empty:
  // it did not). Not for the hot path.
  virtual std::string early_end() const { return {}; }
};

// "dir:PATTERN" (printf pattern like frames/%06d.png over 0..N-1 until the first missing index, or
//  a glob like frames/*.png sorted), "file:PATH" (video through the plug-in libhandcap_video.so:
//  OpenCV videoio, FFMPEG/GStreamer backends), "v4l2:/dev/videoN", "libcamera" or "libcamera:ID". Throws InputError (bad spec) /
//  DeviceError (missing device: "v4l2:/dev/video99: no such device" style).
std::unique_ptr<FrameSource> open_source(const std::string& spec, const SourceOptions& options = {});

}  // namespace handcap::platform
