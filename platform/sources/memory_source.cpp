#include "platform/sources/memory_source.hpp"

#include <algorithm>
#include <cstring>

#include <fmt/format.h>

#include "platform/errors.hpp"
#include "platform/sources/bad_frame_reasons.hpp"

namespace handcap::platform {

MemorySource::MemorySource(int width, int height, double fps, FrameLayout layout)
    : width_(width), height_(height), layout_(layout), frame_bytes_(0), fps_(fps > 0 ? fps : 30.0) {
  if (width <= 0 || height <= 0 || width > kMaxImageSide || height > kMaxImageSide)
    throw InputError(fmt::format("memory source: invalid frame size {}x{}", width, height));
  frame_bytes_ =
      static_cast<size_t>(width) * static_cast<size_t>(height) * static_cast<size_t>(bytes_per_pixel(layout));
}

void MemorySource::add_frame(const uint8_t* pixels) {
  const size_t at = pixels_.size();
  pixels_.resize(at + frame_bytes_);
  std::memcpy(pixels_.data() + at, pixels, frame_bytes_);
  statuses_.push_back(nullptr);
}

void MemorySource::add_bad_frame(const char* why) {
  pixels_.resize(pixels_.size() + frame_bytes_, 0);
  statuses_.push_back(why && *why ? why : reason::kPreloadedBad);
}

std::unique_ptr<MemorySource> MemorySource::preload(FrameSource& source, long long max_frames) {
  const SourceInfo info = source.configure();
  auto memory = std::make_unique<MemorySource>(info.width, info.height, info.fps, info.layout);
  if (info.frame_count > 0) {
    const long long n = max_frames >= 0 ? std::min(max_frames, info.frame_count) : info.frame_count;
    memory->pixels_.reserve(static_cast<size_t>(n) * memory->frame_bytes_);
    memory->statuses_.reserve(static_cast<size_t>(n));
  }
  std::vector<uint8_t> frame(memory->frame_bytes_);
  source.start();
  FrameMeta meta;
  while (max_frames < 0 || static_cast<long long>(memory->size()) < max_frames) {
    const FrameStatus status = source.read(frame.data(), meta);
    if (status == FrameStatus::kOk) {
      memory->add_frame(frame.data());
    } else if (status == FrameStatus::kBadFrame) {
      memory->add_bad_frame(meta.reason);
    } else if (status == FrameStatus::kTimeout) {
      continue;  // a live source being preloaded: wait for the next frame
    } else {
      break;  // end of stream or device lost
    }
  }
  source.stop();
  return memory;
}

SourceInfo MemorySource::configure() {
  if (statuses_.empty()) throw InputError("memory source: no frames");
  pacer_.set_rate(paced_ ? fps_ : 0.0);
  next_ = 0;
  SourceInfo info;
  info.width = width_;
  info.height = height_;
  info.fps = fps_;
  info.frame_count = static_cast<long long>(statuses_.size()) * repeat_;
  info.live = false;
  info.paced = paced_;
  info.layout = layout_;
  info.description = fmt::format("memory ({} frames x {}, {}x{}{}{})", statuses_.size(), repeat_, width_, height_,
                                 layout_ == FrameLayout::kRgb8 ? " RGB" : "",
                                 paced_ ? fmt::format(", paced at {:.3g} fps", fps_) : std::string());
  return info;
}

void MemorySource::start() {
  next_ = 0;
  pacer_.restart(steady_now_ns());
}

FrameStatus MemorySource::read(uint8_t* dst, FrameMeta& meta) noexcept {
  const auto n = static_cast<long long>(statuses_.size());
  if (n == 0 || next_ >= n * repeat_) {
    meta.status = FrameStatus::kEndOfStream;
    meta.reason = "";
    return meta.status;
  }
  meta.capture_ns = pacer_.paced() ? pacer_.wait(next_) : steady_now_ns();
  meta.index = next_;
  size_t slot = static_cast<size_t>(next_ % n);
  if (ping_pong_ && n > 1) {
    const long long period = 2 * n - 2;
    const long long p = next_ % period;
    slot = static_cast<size_t>(p < n ? p : period - p);
  }
  ++next_;
  if (const char* why = statuses_[slot]) {
    meta.status = FrameStatus::kBadFrame;
    meta.reason = why;
    return meta.status;
  }
  std::memcpy(dst, pixels_.data() + slot * frame_bytes_, frame_bytes_);
  meta.status = FrameStatus::kOk;
  meta.reason = "";
  return meta.status;
}

}  // namespace handcap::platform
