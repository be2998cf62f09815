// libhandcap_video.so: video files through OpenCV videoio, FFMPEG backend
// first, GStreamer as the fallback. Built as a MODULE library (CMake target
// handcap_video) and loaded by platform/video/video_io.cpp on first use; it
// links nothing of handcap but the interface header (and the header-only
// platform/thread/signal_mask.hpp). Compiled with hidden
// visibility: the one exported symbol is handcap_video_plugin().
#include <cmath>
#include <exception>

#include <opencv2/core.hpp>
#include <opencv2/core/version.hpp>
#include <opencv2/imgproc.hpp>
#include <opencv2/videoio.hpp>

#include "platform/thread/signal_mask.hpp"
#include "platform/video/video_plugin_api.hpp"

namespace handcap::platform::video {

namespace {

constexpr int kBackends[] = {cv::CAP_FFMPEG, cv::CAP_GSTREAMER};

class OpenCvVideoReader final : public VideoReader {
 public:
  ~OpenCvVideoReader() override { close(); }

  bool open(const std::string& path, VideoInfo& info, std::string& error) override {
    close();
    // The first GStreamer use runs gst-plugin-scanner over a pipe: a scanner
    // that dies must not kill the engine with SIGPIPE (signal_mask.hpp).
    const ScopedSigpipeBlock no_sigpipe;
    for (const int api : kBackends) {
      try {
        if (capture_.open(path, api)) break;
      } catch (const cv::Exception&) {
        // try the next backend
      }
    }
    if (!capture_.isOpened()) {
      error = "cannot open (no FFMPEG/GStreamer demuxer accepted it)";
      return false;
    }
    try {
      info.backend = capture_.getBackendName();
      // Frame 0 gives the true size (containers may announce another one);
      // it is kept for the first read_grey() / read_rgb().
      if (!capture_.read(decoded_) || decoded_.empty()) {
        error = "no decodable video frame";
        close();
        return false;
      }
      if (decoded_.depth() != CV_8U || (decoded_.channels() != 1 && decoded_.channels() != 3 && decoded_.channels() != 4)) {
        error = "frames are not 8-bit grey or colour";
        close();
        return false;
      }
      width_ = decoded_.cols;
      height_ = decoded_.rows;
      const double fps = capture_.get(cv::CAP_PROP_FPS);
      const double count = capture_.get(cv::CAP_PROP_FRAME_COUNT);
      info.width = width_;
      info.height = height_;
      info.fps = std::isfinite(fps) && fps > 0 ? fps : 0.0;
      // FFMPEG: nb_frames, or duration x rate when absent - an estimate.
      info.frame_count = std::isfinite(count) && count >= 1 ? static_cast<long long>(std::llround(count)) : -1;
    } catch (const std::exception&) {
      error = "no decodable video frame";
      close();
      return false;
    }
    first_pending_ = true;
    return true;
  }

  VideoReadStatus read_grey(uint8_t* dst, std::ptrdiff_t stride) noexcept override {
    static constexpr Conversion kToGrey{CV_8UC1, -1, cv::COLOR_BGR2GRAY, cv::COLOR_BGRA2GRAY};
    return read_converted(dst, stride, kToGrey);
  }

  VideoReadStatus read_rgb(uint8_t* dst, std::ptrdiff_t stride) noexcept override {
    static constexpr Conversion kToRgb{CV_8UC3, cv::COLOR_GRAY2RGB, cv::COLOR_BGR2RGB, cv::COLOR_BGRA2RGB};
    return read_converted(dst, stride, kToRgb);
  }

  void close() noexcept override {
    try {
      if (capture_.isOpened()) capture_.release();
    } catch (...) {
    }
    first_pending_ = false;
  }

 private:
  // The output type and the cvtColor code from a 1-, 3- (BGR) and 4-channel
  // (BGRA) decoded frame; -1: a plain copy.
  struct Conversion {
    int type;
    int from_grey, from_bgr, from_bgra;
  };

  // The next frame (frame 0 from open() first) converted into dst.
  VideoReadStatus read_converted(uint8_t* dst, std::ptrdiff_t stride, const Conversion& to) noexcept {
    try {
      if (!capture_.isOpened()) return VideoReadStatus::kEndOfStream;
      if (first_pending_) {
        first_pending_ = false;
      } else if (!capture_.read(decoded_) || decoded_.empty()) {
        return VideoReadStatus::kEndOfStream;
      }
      if (decoded_.cols != width_ || decoded_.rows != height_) return VideoReadStatus::kOtherSize;
      if (decoded_.depth() != CV_8U) return VideoReadStatus::kBadFormat;
      // A header over dst of the right size and type: cvtColor/copyTo write
      // into it in place (Mat::create is then a no-op), no allocation.
      cv::Mat out(height_, width_, to.type, dst, static_cast<size_t>(stride));
      const int code = decoded_.channels() == 1   ? to.from_grey
                       : decoded_.channels() == 3 ? to.from_bgr
                       : decoded_.channels() == 4 ? to.from_bgra
                                                  : -2;
      if (code == -2) return VideoReadStatus::kBadFormat;
      if (code == -1)
        decoded_.copyTo(out);
      else
        cv::cvtColor(decoded_, out, code);
      if (out.data != dst) return VideoReadStatus::kBadFormat;
      return VideoReadStatus::kOk;
    } catch (...) {
      return VideoReadStatus::kDecodeError;
    }
  }

  cv::VideoCapture capture_;
  cv::Mat decoded_;  // the backend's frame, reused (same size every frame)
  int width_ = 0, height_ = 0;
  bool first_pending_ = false;  // frame 0, decoded by open(), not yet delivered
};

class OpenCvVideoWriter final : public VideoWriter {
 public:
  ~OpenCvVideoWriter() override { close(); }

  bool open(const std::string& path, double fps, int width, int height, std::string& error) override {
    close();
    if (width <= 0 || height <= 0 || !(fps > 0)) {
      error = "invalid frame size or rate";
      return false;
    }
    const int fourcc = cv::VideoWriter::fourcc('m', 'p', '4', 'v');
    const ScopedSigpipeBlock no_sigpipe;  // as in OpenCvVideoReader::open
    for (const int api : kBackends) {
      try {
        if (writer_.open(path, api, fourcc, fps, cv::Size(width, height), true)) break;
      } catch (const cv::Exception&) {
        // try the next backend
      }
    }
    if (!writer_.isOpened()) {
      error = "no FFMPEG/GStreamer encoder accepted it (mp4v)";
      return false;
    }
    width_ = width;
    height_ = height;
    return true;
  }

  bool write_bgr(const uint8_t* bgr, std::ptrdiff_t stride) noexcept override {
    try {
      if (!writer_.isOpened()) return false;
      const cv::Mat frame(height_, width_, CV_8UC3, const_cast<uint8_t*>(bgr), static_cast<size_t>(stride));
      writer_.write(frame);
      return true;
    } catch (...) {
      return false;
    }
  }

  bool close() noexcept override {
    try {
      if (writer_.isOpened()) writer_.release();
      return true;
    } catch (...) {
      return false;
    }
  }

 private:
  cv::VideoWriter writer_;
  int width_ = 0, height_ = 0;
};

VideoReader* create_reader() {
  try {
    return new OpenCvVideoReader();
  } catch (...) {
    return nullptr;
  }
}

VideoWriter* create_writer() {
  try {
    return new OpenCvVideoWriter();
  } catch (...) {
    return nullptr;
  }
}

constexpr VideoPluginApi kApi{kVideoPluginAbiVersion, "OpenCV " CV_VERSION " videoio (FFMPEG, GStreamer)", create_reader,
                              create_writer};

}  // namespace

}  // namespace handcap::platform::video

extern "C" __attribute__((visibility("default"))) const handcap::platform::video::VideoPluginApi* handcap_video_plugin() {
  return &handcap::platform::video::kApi;
}
