// Monotonic clock for capture timestamps (FrameMeta::capture_ns) and frame pacing.
// Every timestamp in the platform layer is nanoseconds of std::chrono::steady_clock,
// which on Linux (libstdc++, libc++) reads CLOCK_MONOTONIC: the same clock V4L2
// stamps buffers with (V4L2_BUF_FLAG_TIMESTAMP_MONOTONIC) and libcamera reports
// in FrameMetadata::timestamp, so device timestamps and steady_now_ns() compare
// directly. tests/unit/test_platform_clock.cpp checks that identity.
#pragma once

#include <cstdint>
#include <ctime>

namespace handcap::platform {

// Nanoseconds of steady_clock (CLOCK_MONOTONIC) now.
int64_t steady_now_ns() noexcept;

// CLOCK_MONOTONIC read directly (for the clock-identity test and device code).
int64_t clock_monotonic_ns() noexcept;

inline constexpr int64_t timespec_to_ns(const timespec& t) noexcept {
  return static_cast<int64_t>(t.tv_sec) * 1'000'000'000 + static_cast<int64_t>(t.tv_nsec);
}
inline constexpr int64_t timeval_to_ns(long long sec, long long usec) noexcept {
  return static_cast<int64_t>(sec) * 1'000'000'000 + static_cast<int64_t>(usec) * 1'000;
}

// A device timestamp when it is plausible (non-zero, not in the future, not older
// than `max_age_ns`), otherwise `now_ns`. Drivers that stamp with another clock
// or not at all would otherwise give latencies of hours.
int64_t plausible_timestamp_ns(int64_t device_ns, int64_t now_ns, int64_t max_age_ns = 5'000'000'000) noexcept;

// Sleeps until steady time `deadline_ns` (returns at once when it has passed).
void sleep_until_ns(int64_t deadline_ns) noexcept;

// Paces a stream at a fixed rate: frame i is due at start + i / fps. Used by
// MemorySource and replays that must reproduce a camera's timing.
class FramePacer {
 public:
  // fps <= 0 disables pacing (wait() returns at once).
  explicit FramePacer(double fps = 0.0) noexcept { set_rate(fps); }
  void set_rate(double fps) noexcept;
  // Starts the schedule at `start_ns` (frame 0 due then).
  void restart(int64_t start_ns) noexcept { start_ns_ = start_ns; }
  // Sleeps until frame `index` is due; returns its due time (or now when unpaced).
  int64_t wait(long long index) noexcept;
  bool paced() const noexcept { return period_ns_ > 0.0; }

 private:
  double period_ns_ = 0.0;
  int64_t start_ns_ = 0;
};

}  // namespace handcap::platform
