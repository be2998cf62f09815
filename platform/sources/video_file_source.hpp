// Frames of a video file through the video plug-in (platform/video: OpenCV
// videoio in libhandcap_video.so, FFMPEG backend, GStreamer as the fallback),
// converted to grey (or, with SourceOptions::layout kRgb8, to RGB) into the
// caller's buffer.
#pragma once

#include <memory>
#include <string>

#include "platform/clock/monotonic_clock.hpp"
#include "platform/sources/frame_source.hpp"
#include "platform/video/video_plugin_api.hpp"

namespace handcap::platform {

class VideoFileSource final : public FrameSource {
 public:
  explicit VideoFileSource(std::string path, SourceOptions options = {});
  ~VideoFileSource() override { stop(); }

  // Loads the video plug-in (first use in the process), opens the file and
  // decodes frame 0 to learn the true size (kept for the first read()).
  // Throws InputError: "file:clip.mp4: no such file", "file:clip.mp4: cannot
  // open (no FFMPEG/GStreamer demuxer accepted it)"; DeviceError when the
  // plug-in is missing ("video support (libhandcap_video.so) not found ...").
  SourceInfo configure() override;
  void start() override;
  FrameStatus read(uint8_t* dst, FrameMeta& meta) noexcept override;
  void stop() noexcept override;
  bool reads_file(const std::string& path) const override;

  // The backend that opened the file ("FFMPEG", "GSTREAMER").
  const std::string& backend() const noexcept { return backend_; }

 private:
  std::string path_;
  SourceOptions options_;
  std::unique_ptr<video::VideoReader> reader_;  // created by the plug-in, owned here
  bool opened_ = false;
  std::string backend_;
  int width_ = 0, height_ = 0;
  double fps_ = 30.0;
  bool ended_ = false;
  long long next_ = 0;
  int consecutive_errors_ = 0;  // decoder failures in a row; the stream ends after kMaxDecodeErrors
  static constexpr int kMaxDecodeErrors = 30;
  FramePacer pacer_;
};

}  // namespace handcap::platform
