#include "platform/libcamera/camera_stream_source.hpp"

#include <algorithm>
#include <chrono>

#include <fmt/format.h>

#include "platform/clock/monotonic_clock.hpp"
#include "platform/errors.hpp"
#include "platform/sources/bad_frame_reasons.hpp"

namespace handcap::platform {

CameraStreamSource::CameraStreamSource(std::unique_ptr<camera::CameraBackend> backend, std::string camera,
                                       SourceOptions options, std::string spec)
    : backend_(std::move(backend)), camera_(std::move(camera)), options_(std::move(options)), spec_(std::move(spec)) {}

CameraStreamSource::~CameraStreamSource() { stop(); }

SourceInfo CameraStreamSource::configure() {
  stop();
  setup_ = backend_->configure(camera_, options_.width, options_.height, options_.fps,
                               std::clamp(options_.buffer_count, 2, 32), options_.pixel_format, options_.layout);
  if (setup_.width <= 0 || setup_.height <= 0 || setup_.width > kMaxImageSide || setup_.height > kMaxImageSide ||
      setup_.buffer_count <= 0) {
    backend_->stop();
    throw DeviceError(fmt::format("{}: unusable stream {}x{} with {} buffers", spec_, setup_.width, setup_.height,
                                  setup_.buffer_count));
  }
  // The memory budget is checked before the ring or a decoder is sized.
  try {
    check_frame_budget(spec_, setup_.width, setup_.height, options_);
  } catch (const InputError&) {
    backend_->stop();
    throw;
  }
  const bool rgb = options_.layout == FrameLayout::kRgb8;
  if (rgb && setup_.format != camera::PlaneFormat::kMjpeg && setup_.rgb == RgbSource::kNone) {
    backend_->stop();
    throw DeviceError(fmt::format("{}: pixel format {} cannot be converted to RGB", spec_, setup_.format_name));
  }
  if (setup_.format == camera::PlaneFormat::kMjpeg)
    mjpeg_decoder_.configure(setup_.width, setup_.height, /*reserve_file_buffer=*/false, options_.layout);
  if (rgb) warm_up_rgb_from_camera(setup_.rgb, setup_.width, setup_.height);
  {
    std::lock_guard lock(mutex_);
    ring_.assign(static_cast<size_t>(setup_.buffer_count), camera::CompletedBuffer{});
    head_ = count_ = 0;
    disconnected_ = false;
  }
  configured_ = true;
  SourceInfo info;
  info.width = setup_.width;
  info.height = setup_.height;
  info.fps = setup_.fps > 0 ? setup_.fps : 30.0;
  info.frame_count = -1;
  info.live = true;
  info.paced = true;
  info.layout = options_.layout;
  info.description = fmt::format("{} {} {}x{}, {} buffers{}", spec_, setup_.format_name, setup_.width, setup_.height,
                                 setup_.buffer_count, rgb ? ", RGB" : "");
  if (!setup_.description.empty()) info.description += " (" + setup_.description + ")";
  return info;
}

void CameraStreamSource::start() {
  if (!configured_) throw DeviceError(spec_ + ": start() before configure()");
  if (started_) return;
  {
    std::lock_guard lock(mutex_);
    accepting_ = true;
  }
  try {
    backend_->start(this);  // queues every request
  } catch (...) {
    std::lock_guard lock(mutex_);
    accepting_ = false;
    throw;
  }
  started_ = true;
  lost_ = lost_reported_ = false;
  in_flight_ = setup_.buffer_count;
  next_index_ = 0;
  stats_ = CameraStreamStats{};
}

void CameraStreamSource::on_buffer_complete(const camera::CompletedBuffer& done) noexcept {
  {
    std::lock_guard lock(mutex_);
    if (!accepting_ || count_ >= ring_.size()) return;  // stopping: cancelled requests are dropped
    ring_[(head_ + count_) % ring_.size()] = done;
    ++count_;
  }
  ready_.notify_one();
}

void CameraStreamSource::on_camera_disconnected() noexcept {
  {
    std::lock_guard lock(mutex_);
    disconnected_ = true;
  }
  ready_.notify_one();
}

FrameStatus CameraStreamSource::lost(FrameMeta& meta) noexcept {
  lost_ = true;
  meta.index = next_index_;
  meta.capture_ns = steady_now_ns();
  meta.reason = "";
  meta.status = lost_reported_ ? FrameStatus::kEndOfStream : FrameStatus::kDeviceLost;
  lost_reported_ = true;
  return meta.status;
}

FrameStatus CameraStreamSource::convert(const camera::CompletedBuffer& done, uint8_t* dst, const char*& why) noexcept {
  size_t length = 0;
  const uint8_t* plane = backend_->plane(done.buffer, &length);
  if (plane == nullptr) {
    why = reason::kUnknownBuffer;
    return FrameStatus::kBadFrame;
  }
  const size_t used = done.bytes_used < length ? done.bytes_used : length;
  if (used == 0) {
    why = reason::kEmptyBuffer;
    return FrameStatus::kBadFrame;
  }
  if (setup_.format == camera::PlaneFormat::kMjpeg) return mjpeg_decoder_.decode_memory(plane, used, dst, why);
  const PackedLayout layout = setup_.format == camera::PlaneFormat::kYuyv   ? PackedLayout::kYuyv
                              : setup_.format == camera::PlaneFormat::kUyvy ? PackedLayout::kUyvy
                                                                            : PackedLayout::kGrey;
  if (used < packed_frame_bytes(layout, setup_.width, setup_.height, setup_.stride)) {
    why = reason::kShortBuffer;
    return FrameStatus::kBadFrame;
  }
  if (options_.layout == FrameLayout::kRgb8) {
    size_t chroma_length = 0;
    const uint8_t* chroma = backend_->chroma(done.buffer, &chroma_length);
    const size_t chroma_needed = chroma_frame_bytes(setup_.rgb, setup_.width, setup_.height, setup_.chroma_stride);
    if (chroma_needed > 0 && (chroma == nullptr || chroma_length < chroma_needed)) {
      why = reason::kShortBuffer;
      return FrameStatus::kBadFrame;
    }
    if (!rgb_from_camera(setup_.rgb, plane, setup_.stride, chroma, setup_.chroma_stride, dst, setup_.width,
                         setup_.height)) {
      why = reason::kCorruptData;
      return FrameStatus::kBadFrame;
    }
  } else {
    grey_from_packed(layout, plane, setup_.stride, dst, setup_.width, setup_.height);
  }
  why = "";
  return FrameStatus::kOk;
}

FrameStatus CameraStreamSource::read(uint8_t* dst, FrameMeta& meta) noexcept {
  meta.reason = "";
  if (!started_) {
    meta.status = FrameStatus::kEndOfStream;
    return meta.status;
  }
  if (lost_reported_) return lost(meta);
  camera::CompletedBuffer done;
  {
    std::unique_lock lock(mutex_);
    ready_.wait_for(lock, std::chrono::milliseconds(options_.timeout_ms > 0 ? options_.timeout_ms : 0),
                                      [&] { return count_ > 0 || disconnected_ || lost_; });
    if (count_ == 0) {
      lock.unlock();
      // The frames completed before a disconnect are delivered first; then the loss.
      if (disconnected_ || lost_ || in_flight_ == 0) return lost(meta);
      ++stats_.timeouts;
      meta.index = next_index_;
      meta.capture_ns = steady_now_ns();
      meta.status = FrameStatus::kTimeout;
      return meta.status;
    }
    done = ring_[head_];
    head_ = (head_ + 1) % ring_.size();
    --count_;
  }
  --in_flight_;
  const int64_t now = steady_now_ns();
  meta.index = next_index_++;
  meta.capture_ns = plausible_timestamp_ns(done.timestamp_ns, now);

  const char* why = "";
  bool requeue = true;
  if (done.buffer < 0 || done.buffer >= setup_.buffer_count) {
    why = reason::kUnknownBuffer;
    meta.status = FrameStatus::kBadFrame;
    requeue = false;
  } else if (done.status == camera::BufferStatus::kError) {
    why = reason::kCameraFrameError;
    meta.status = FrameStatus::kBadFrame;
  } else if (done.status == camera::BufferStatus::kCancelled) {
    // Requests are cancelled when the camera stops underneath us (unplugged,
    // or the pipeline failed): the stream cannot go on.
    return lost(meta);
  } else {
    meta.status = convert(done, dst, why);
  }
  meta.reason = why;
  if (meta.status == FrameStatus::kOk)
    ++stats_.frames;
  else
    ++stats_.bad_frames;
  if (requeue) {
    if (backend_->requeue(done.buffer)) {
      ++in_flight_;
    } else {
      ++stats_.requeue_failures;
      if (in_flight_ == 0) lost_ = true;  // reported by the next read()
    }
  }
  return meta.status;
}

void CameraStreamSource::stop() noexcept {
  {
    std::lock_guard lock(mutex_);
    accepting_ = false;
    head_ = count_ = 0;
  }
  if (started_ || configured_) backend_->stop();
  started_ = false;
  configured_ = false;
  in_flight_ = 0;
}

}  // namespace handcap::platform
