// The libcamera calls behind a small interface, so the consumer logic
// (CameraStreamSource: request recycling, status mapping, timeouts, a camera
// that disappears) runs in tests against a fake backend. The real backend
// (libcamera_backend.cpp) is the only file that includes libcamera headers.
// No libcamera types appear here, so this header builds without libcamera.
#pragma once

#include <cstddef>
#include <cstdint>
#include <string>
#include <vector>

#include "platform/sources/frame_source.hpp"
#include "platform/sources/pixel_formats.hpp"

namespace handcap::platform::camera {

// How the grey image is read from plane 0 of a buffer.
enum class PlaneFormat : uint8_t {
  kGrey,   // Y plane of NV12/NV21/YUV420/YVU420/NV16/NV61/YUV422, or R8
  kYuyv,   // packed YUYV/YVYU
  kUyvy,   // packed UYVY/VYUY
  kMjpeg,  // MJPEG (decoded)
};

struct StreamSetup {
  int width = 0, height = 0;
  size_t stride = 0;           // bytes per line of plane 0
  PlaneFormat format = PlaneFormat::kGrey;
  // Colour mode: how the buffer becomes RGB (kNone in grey mode and for MJPEG);
  // NV12/NV21 read their chroma from plane 1, `chroma_stride` bytes a line.
  RgbSource rgb = RgbSource::kNone;
  size_t chroma_stride = 0;
  std::string format_name;     // "NV12"
  double fps = 30.0;           // what the camera was asked for (0 unknown)
  int buffer_count = 0;        // buffers allocated, one request each
  std::string description;     // camera id and model
};

enum class BufferStatus : uint8_t { kOk, kError, kCancelled };

struct CompletedBuffer {
  int buffer = -1;             // index in [0, buffer_count)
  BufferStatus status = BufferStatus::kOk;
  int64_t timestamp_ns = 0;    // CLOCK_MONOTONIC (0 unknown)
  uint32_t sequence = 0;
  size_t bytes_used = 0;       // of plane 0
};

// Receives completions. Called on the backend's thread (libcamera's camera
// manager thread); implementations must be quick and must not call back into
// the backend.
class CameraListener {
 public:
  virtual ~CameraListener() = default;
  virtual void on_buffer_complete(const CompletedBuffer& done) noexcept = 0;
  virtual void on_camera_disconnected() noexcept = 0;
};

class CameraBackend {
 public:
  virtual ~CameraBackend() = default;
  // Selects the camera ("" the first, "N" by index, else by id), configures one
  // stream near width x height (0: the camera's default) in a format this layer
  // reads in `layout` (`format` forces one by libcamera name), allocates
  // `buffers` frame buffers, maps their plane 0 (and, for an RGB stream from
  // NV12/NV21, plane 1) once and creates one request per buffer.
  // Throws DeviceError ("libcamera: no cameras found").
  virtual StreamSetup configure(const std::string& camera, int width, int height, double fps, int buffers,
                                const std::string& format, FrameLayout layout) = 0;
  // Plane 0 of buffer i, mapped in configure() and valid until stop().
  virtual const uint8_t* plane(int buffer, size_t* length) const noexcept = 0;
  // Plane 1 (the chroma of NV12/NV21 in colour mode) of buffer i, or nullptr
  // when it is not mapped; valid until stop().
  virtual const uint8_t* chroma(int buffer, size_t* length) const noexcept = 0;
  // Starts capture and queues every request; completions go to `listener`
  // (borrowed until stop()). Throws DeviceError.
  virtual void start(CameraListener* listener) = 0;
  // Re-queues the request of a completed buffer (the same request and buffer,
  // reused). Returns false when the camera is gone or stopped.
  virtual bool requeue(int buffer) noexcept = 0;
  // Stops capture (pending requests complete as cancelled), unmaps, frees the
  // buffers and releases the camera. Idempotent.
  virtual void stop() noexcept = 0;
};

}  // namespace handcap::platform::camera
