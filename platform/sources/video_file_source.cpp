#include "platform/sources/video_file_source.hpp"

#include <sys/stat.h>

#include <fmt/format.h>

#include "platform/errors.hpp"
#include "platform/files/output_file.hpp"
#include "platform/sources/bad_frame_reasons.hpp"
#include "platform/video/video_io.hpp"

namespace handcap::platform {

VideoFileSource::VideoFileSource(std::string path, SourceOptions options)
    : path_(std::move(path)), options_(std::move(options)) {}

bool VideoFileSource::reads_file(const std::string& path) const { return same_file(path_, path); }

SourceInfo VideoFileSource::configure() {
  const std::string spec = "file:" + path_;
  struct stat st {};
  if (path_.empty()) throw InputError("file:: empty path");
  if (::stat(path_.c_str(), &st) != 0) throw InputError(spec + ": no such file");
  if (!S_ISREG(st.st_mode)) throw InputError(spec + ": not a regular file");
  if (st.st_size == 0) throw InputError(spec + ": empty file (0 bytes)");
  stop();
  if (!reader_) reader_ = video::make_video_reader();
  video::VideoInfo video;
  std::string error;
  if (!reader_->open(path_, video, error)) throw InputError(spec + ": " + error);
  opened_ = true;
  backend_ = video.backend;
  width_ = video.width;
  height_ = video.height;
  if (width_ > kMaxImageSide || height_ > kMaxImageSide || static_cast<long long>(width_) * height_ > kMaxImagePixels)
    throw InputError(fmt::format("{}: frame size {}x{} is too large", spec, width_, height_));
  check_frame_budget(spec, width_, height_, options_);
  if (options_.width > 0 && options_.height > 0 && (options_.width != width_ || options_.height != height_))
    throw InputError(fmt::format("{}: frames are {}x{}, not the required {}x{}", spec, width_, height_, options_.width,
                                 options_.height));
  fps_ = options_.fps > 0 ? options_.fps : (video.fps > 0 ? video.fps : 30.0);
  ended_ = false;
  next_ = 0;
  consecutive_errors_ = 0;
  pacer_.set_rate(options_.paced ? fps_ : 0.0);

  SourceInfo info;
  info.width = width_;
  info.height = height_;
  info.fps = fps_;
  // The container's count is an estimate; the stream ends at the true end
  // whatever it says.
  info.frame_count = video.frame_count;
  info.live = false;
  info.layout = options_.layout;
  info.description = fmt::format("{} ({} {}x{} @ {:.3g} fps)", spec, backend_, width_, height_, fps_);
  return info;
}

void VideoFileSource::start() {
  if (!opened_) throw InputError("file:" + path_ + ": start() before configure()");
  pacer_.restart(steady_now_ns());
}

FrameStatus VideoFileSource::read(uint8_t* dst, FrameMeta& meta) noexcept {
  meta.reason = "";
  if (ended_ || !opened_) {
    meta.status = FrameStatus::kEndOfStream;
    return meta.status;
  }
  meta.index = next_;
  meta.capture_ns = pacer_.paced() ? pacer_.wait(next_) : steady_now_ns();
  ++next_;
  meta.status = FrameStatus::kBadFrame;
  const video::VideoReadStatus status = options_.layout == FrameLayout::kRgb8 ? reader_->read_rgb(dst, 3 * width_)
                                                                              : reader_->read_grey(dst, width_);
  switch (status) {
    case video::VideoReadStatus::kOk:
      consecutive_errors_ = 0;
      meta.status = FrameStatus::kOk;
      break;
    case video::VideoReadStatus::kEndOfStream:
      ended_ = true;
      --next_;
      meta.status = FrameStatus::kEndOfStream;
      break;
    case video::VideoReadStatus::kOtherSize:
      meta.reason = reason::kVideoOtherSize;
      break;
    case video::VideoReadStatus::kBadFormat:
      meta.reason = reason::kVideoFormat;
      break;
    case video::VideoReadStatus::kDecodeError:
      // A broken file must not make the stream go on forever.
      if (++consecutive_errors_ >= kMaxDecodeErrors) ended_ = true;
      meta.reason = reason::kVideoDecode;
      break;
  }
  return meta.status;
}

void VideoFileSource::stop() noexcept {
  if (reader_) reader_->close();
  opened_ = false;
}

}  // namespace handcap::platform
