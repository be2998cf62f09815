// A FrameSource over a CameraBackend (libcamera, or a fake in tests).
//
// The backend completes requests on its own thread; on_buffer_complete() puts
// the completed buffer into a fixed ring (one slot per buffer: a buffer is in
// flight at most once, so the ring never overflows) and wakes read(). read()
// waits up to SourceOptions::timeout_ms (kTimeout), copies the luma of plane 0
// into dst (colour mode: converts plane 0, and the chroma plane of NV12/NV21,
// to RGB with cv::cvtColor; MJPEG decodes as RGB), and re-queues the same request (Request::ReuseBuffers in the real
// backend): requests and buffers are created once in configure() and recycled.
// A camera that disappears gives kDeviceLost once the frames already completed
// are delivered, then kEndOfStream.
#pragma once

#include <condition_variable>
#include <memory>
#include <mutex>
#include <string>
#include <vector>

#include "platform/libcamera/camera_backend.hpp"
#include "platform/sources/frame_source.hpp"
#include "platform/sources/image_decoder.hpp"

namespace handcap::platform {

struct CameraStreamStats {
  long long frames = 0;
  long long bad_frames = 0;
  long long timeouts = 0;
  long long requeue_failures = 0;
};

class CameraStreamSource final : public FrameSource, private camera::CameraListener {
 public:
  // Owns the backend. `camera` selects the camera ("" first, "N" index, else id);
  // `spec` names the source in messages ("libcamera:ID").
  CameraStreamSource(std::unique_ptr<camera::CameraBackend> backend, std::string camera, SourceOptions options,
                     std::string spec);
  ~CameraStreamSource() override;
  CameraStreamSource(const CameraStreamSource&) = delete;
  CameraStreamSource& operator=(const CameraStreamSource&) = delete;

  SourceInfo configure() override;
  void start() override;
  FrameStatus read(uint8_t* dst, FrameMeta& meta) noexcept override;
  void stop() noexcept override;

  const camera::StreamSetup& setup() const noexcept { return setup_; }
  const CameraStreamStats& stats() const noexcept { return stats_; }

 private:
  void on_buffer_complete(const camera::CompletedBuffer& done) noexcept override;
  void on_camera_disconnected() noexcept override;
  FrameStatus lost(FrameMeta& meta) noexcept;
  FrameStatus convert(const camera::CompletedBuffer& done, uint8_t* dst, const char*& why) noexcept;

  std::unique_ptr<camera::CameraBackend> backend_;
  std::string camera_;
  SourceOptions options_;
  std::string spec_;
  camera::StreamSetup setup_;
  GreyFrameDecoder mjpeg_decoder_;
  CameraStreamStats stats_;

  // Shared with the backend's thread (guarded by mutex_).
  std::mutex mutex_;
  std::condition_variable ready_;
  std::vector<camera::CompletedBuffer> ring_;  // capacity = buffer_count, sized in configure()
  size_t head_ = 0, count_ = 0;
  bool disconnected_ = false;
  bool accepting_ = false;  // between start() and stop(): completions are kept

  // Consumer side only.
  bool configured_ = false;
  bool started_ = false;
  bool lost_ = false;           // camera gone or nothing left in flight
  bool lost_reported_ = false;
  int in_flight_ = 0;           // buffers queued to the camera
  long long next_index_ = 0;
};

}  // namespace handcap::platform
