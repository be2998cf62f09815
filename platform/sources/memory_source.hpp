// Frames preloaded in memory, for benchmarks and tests of the engine: read()
// is one memcpy (no decoding, no allocation), optionally paced at a fixed rate
// like a camera, optionally repeated. Bad frames can be recorded too, so a
// replay reproduces a stream's failures. Frames are kept and delivered in one
// layout (grey by default, or RGB: preload() keeps the source's layout).
#pragma once

#include <cstdint>
#include <memory>
#include <string>
#include <vector>

#include "platform/clock/monotonic_clock.hpp"
#include "platform/sources/frame_source.hpp"

namespace handcap::platform {

class MemorySource final : public FrameSource {
 public:
  MemorySource(int width, int height, double fps = 30.0, FrameLayout layout = FrameLayout::kGrey8);

  // Setup (allocates): copies one frame of the layout (width*height bytes in
  // grey, width*height*3 in RGB).
  void add_frame(const uint8_t* pixels);
  // Setup: a frame replayed as kBadFrame with this static reason.
  void add_bad_frame(const char* why);
  // Deliver frames at fps (frame i due at start + i/fps) instead of at once.
  void set_paced(bool paced) noexcept { paced_ = paced; }
  // The rate reported and paced at (> 0; else unchanged).
  void set_fps(double fps) noexcept {
    if (fps > 0) fps_ = fps;
  }
  // Play the frames this many times (>= 1); indices keep counting.
  void set_repeat(long long times) noexcept { repeat_ = times < 1 ? 1 : times; }
  // Repeats play back and forth (0..n-1, n-2..1, 0..) instead of restarting,
  // so a long replay of a motion stays continuous (soak tests of a tracker).
  void set_ping_pong(bool on) noexcept { ping_pong_ = on; }

  size_t size() const noexcept { return statuses_.size(); }
  int width() const noexcept { return width_; }
  int height() const noexcept { return height_; }
  FrameLayout layout() const noexcept { return layout_; }

  // Reads every frame of `source` (configure, start, read until the end, stop),
  // keeping bad frames as such, up to `max_frames` (< 0: all). Throws what the
  // source's configure()/start() throw.
  static std::unique_ptr<MemorySource> preload(FrameSource& source, long long max_frames = -1);

  SourceInfo configure() override;
  void start() override;
  FrameStatus read(uint8_t* dst, FrameMeta& meta) noexcept override;
  void stop() noexcept override {}

 private:
  int width_, height_;
  FrameLayout layout_;
  size_t frame_bytes_;
  double fps_;
  bool paced_ = false;
  long long repeat_ = 1;
  bool ping_pong_ = false;
  std::vector<uint8_t> pixels_;      // frame i at i * frame_bytes_ (bad frames hold zeros)
  std::vector<const char*> statuses_;  // nullptr: good frame, else the bad-frame reason
  long long next_ = 0;
  FramePacer pacer_;
};

}  // namespace handcap::platform
