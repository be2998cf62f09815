// Frames of a video file through cv::VideoCapture (FFMPEG backend, GStreamer as
// the fallback), converted to grey into the caller's buffer.
#pragma once

#include <string>

#include <opencv2/core.hpp>
#include <opencv2/videoio.hpp>

#include "platform/clock/monotonic_clock.hpp"
#include "platform/sources/frame_source.hpp"

namespace handcap::platform {

class VideoFileSource final : public FrameSource {
 public:
  explicit VideoFileSource(std::string path, SourceOptions options = {});
  ~VideoFileSource() override { stop(); }

  // Opens the file and decodes frame 0 to learn the true size (kept for the
  // first read()). Throws InputError: "file:clip.mp4: no such file",
  // "file:clip.mp4: cannot open (no FFMPEG/GStreamer demuxer accepted it)".
  SourceInfo configure() override;
  void start() override;
  FrameStatus read(uint8_t* dst, FrameMeta& meta) noexcept override;
  void stop() noexcept override;

  // The backend that opened the file ("FFMPEG", "GSTREAMER").
  const std::string& backend() const noexcept { return backend_; }

 private:
  std::string path_;
  SourceOptions options_;
  cv::VideoCapture capture_;
  cv::Mat decoded_;  // the backend's frame, reused (same size every frame)
  std::string backend_;
  int width_ = 0, height_ = 0;
  double fps_ = 30.0;
  bool first_pending_ = false;  // frame 0 decoded in configure() not yet delivered
  bool ended_ = false;
  long long next_ = 0;
  int consecutive_errors_ = 0;  // decoder exceptions in a row; the stream ends after kMaxDecodeErrors
  static constexpr int kMaxDecodeErrors = 30;
  FramePacer pacer_;
};

}  // namespace handcap::platform
