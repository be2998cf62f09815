#include "platform/sources/video_file_source.hpp"

#include <cmath>

#include <sys/stat.h>

#include <fmt/format.h>
#include <opencv2/imgproc.hpp>

#include "platform/errors.hpp"
#include "platform/sources/bad_frame_reasons.hpp"

namespace handcap::platform {

VideoFileSource::VideoFileSource(std::string path, SourceOptions options)
    : path_(std::move(path)), options_(std::move(options)) {}

SourceInfo VideoFileSource::configure() {
  const std::string spec = "file:" + path_;
  struct stat st {};
  if (path_.empty()) throw InputError("file:: empty path");
  if (::stat(path_.c_str(), &st) != 0) throw InputError(spec + ": no such file");
  if (!S_ISREG(st.st_mode)) throw InputError(spec + ": not a regular file");
  if (st.st_size == 0) throw InputError(spec + ": empty file (0 bytes)");
  stop();
  for (const int api : {cv::CAP_FFMPEG, cv::CAP_GSTREAMER}) {
    try {
      if (capture_.open(path_, api)) break;
    } catch (const cv::Exception&) {
      // try the next backend
    }
  }
  if (!capture_.isOpened()) throw InputError(spec + ": cannot open (no FFMPEG/GStreamer demuxer accepted it)");
  backend_ = capture_.getBackendName();
  bool got_first = false;
  try {
    got_first = capture_.read(decoded_) && !decoded_.empty();
  } catch (const cv::Exception&) {
    got_first = false;
  }
  if (!got_first) throw InputError(spec + ": no decodable video frame");
  if (decoded_.depth() != CV_8U || (decoded_.channels() != 1 && decoded_.channels() != 3 && decoded_.channels() != 4))
    throw InputError(spec + ": frames are not 8-bit grey or colour");
  width_ = decoded_.cols;
  height_ = decoded_.rows;
  if (width_ > kMaxImageSide || height_ > kMaxImageSide || static_cast<long long>(width_) * height_ > kMaxImagePixels)
    throw InputError(fmt::format("{}: frame size {}x{} is too large", spec, width_, height_));
  if (options_.width > 0 && options_.height > 0 && (options_.width != width_ || options_.height != height_))
    throw InputError(fmt::format("{}: frames are {}x{}, not the required {}x{}", spec, width_, height_, options_.width,
                                 options_.height));
  const double container_fps = capture_.get(cv::CAP_PROP_FPS);
  fps_ = options_.fps > 0 ? options_.fps : (std::isfinite(container_fps) && container_fps > 0 ? container_fps : 30.0);
  const double count = capture_.get(cv::CAP_PROP_FRAME_COUNT);
  first_pending_ = true;
  ended_ = false;
  next_ = 0;
  consecutive_errors_ = 0;
  pacer_.set_rate(options_.paced ? fps_ : 0.0);

  SourceInfo info;
  info.width = width_;
  info.height = height_;
  info.fps = fps_;
  // The container's count (FFMPEG: nb_frames, or duration x rate when absent) is
  // an estimate; the stream ends at the true end whatever it says.
  info.frame_count = (std::isfinite(count) && count >= 1) ? static_cast<long long>(std::llround(count)) : -1;
  info.live = false;
  info.description = fmt::format("{} ({} {}x{} @ {:.3g} fps)", spec, backend_, width_, height_, fps_);
  return info;
}

void VideoFileSource::start() {
  if (!capture_.isOpened()) throw InputError("file:" + path_ + ": start() before configure()");
  pacer_.restart(steady_now_ns());
}

FrameStatus VideoFileSource::read(uint8_t* dst, FrameMeta& meta) noexcept {
  meta.reason = "";
  if (ended_ || !capture_.isOpened()) {
    meta.status = FrameStatus::kEndOfStream;
    return meta.status;
  }
  meta.index = next_;
  meta.capture_ns = pacer_.paced() ? pacer_.wait(next_) : steady_now_ns();
  ++next_;
  try {
    if (first_pending_) {
      first_pending_ = false;
    } else if (!capture_.read(decoded_) || decoded_.empty()) {
      ended_ = true;
      --next_;
      meta.status = FrameStatus::kEndOfStream;
      return meta.status;
    }
    if (decoded_.cols != width_ || decoded_.rows != height_) {
      meta.status = FrameStatus::kBadFrame;
      meta.reason = reason::kVideoOtherSize;
      return meta.status;
    }
    // A Mat header over dst of the right size and type: cvtColor/copyTo write
    // into it in place (Mat::create is a no-op), no allocation.
    cv::Mat grey(height_, width_, CV_8UC1, dst);
    if (decoded_.depth() != CV_8U) {
      meta.status = FrameStatus::kBadFrame;
      meta.reason = reason::kVideoFormat;
      return meta.status;
    }
    switch (decoded_.channels()) {
      case 1: decoded_.copyTo(grey); break;
      case 3: cv::cvtColor(decoded_, grey, cv::COLOR_BGR2GRAY); break;
      case 4: cv::cvtColor(decoded_, grey, cv::COLOR_BGRA2GRAY); break;
      default:
        meta.status = FrameStatus::kBadFrame;
        meta.reason = reason::kVideoFormat;
        return meta.status;
    }
    if (grey.data != dst) {
      meta.status = FrameStatus::kBadFrame;
      meta.reason = reason::kVideoFormat;
      return meta.status;
    }
  } catch (...) {
    // A broken file must not make the stream go on forever.
    if (++consecutive_errors_ >= kMaxDecodeErrors) ended_ = true;
    meta.status = FrameStatus::kBadFrame;
    meta.reason = reason::kVideoDecode;
    return meta.status;
  }
  consecutive_errors_ = 0;
  meta.status = FrameStatus::kOk;
  return meta.status;
}

void VideoFileSource::stop() noexcept {
  try {
    if (capture_.isOpened()) capture_.release();
  } catch (...) {
  }
}

}  // namespace handcap::platform
