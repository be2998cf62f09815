#include "platform/clock/monotonic_clock.hpp"

#include <chrono>
#include <cmath>
#include <thread>

namespace handcap::platform {

int64_t steady_now_ns() noexcept {
  return std::chrono::duration_cast<std::chrono::nanoseconds>(std::chrono::steady_clock::now().time_since_epoch())
      .count();
}

int64_t clock_monotonic_ns() noexcept {
  timespec t{};
  ::clock_gettime(CLOCK_MONOTONIC, &t);
  return timespec_to_ns(t);
}

int64_t plausible_timestamp_ns(int64_t device_ns, int64_t now_ns, int64_t max_age_ns) noexcept {
  if (device_ns <= 0 || device_ns > now_ns || now_ns - device_ns > max_age_ns) return now_ns;
  return device_ns;
}

void sleep_until_ns(int64_t deadline_ns) noexcept {
  const int64_t now = steady_now_ns();
  if (deadline_ns <= now) return;
  std::this_thread::sleep_for(std::chrono::nanoseconds(deadline_ns - now));
}

void FramePacer::set_rate(double fps) noexcept { period_ns_ = (fps > 0.0 && std::isfinite(fps)) ? 1e9 / fps : 0.0; }

int64_t FramePacer::wait(long long index) noexcept {
  if (!paced()) return steady_now_ns();
  const int64_t due = start_ns_ + static_cast<int64_t>(std::llround(period_ns_ * static_cast<double>(index)));
  sleep_until_ns(due);
  return due;
}

}  // namespace handcap::platform
