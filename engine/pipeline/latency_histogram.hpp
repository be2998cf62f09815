// Latency histogram with fixed, log-linear bins (the HDR-histogram layout):
// exact below 64 ns, then 32 bins per power of two, so any recorded value is
// reported within 1/64 (1.6 %) of itself. Bins are allocated in configure()
// (about 1000 counters for a 10 s range); record() touches one counter.
//
// Threading: ONE writer thread calls record(); any thread may call summary()
// at any time and gets a consistent-enough snapshot (all fields are relaxed
// atomics written with plain load+store, no read-modify-write, so recording
// costs the same as with plain integers). reset()/configure() only while the
// writer is idle.
#pragma once

#include <atomic>
#include <cstddef>
#include <cstdint>
#include <memory>

namespace handcap::pipeline {

struct LatencySummary {
  uint64_t count = 0;
  double mean_ns = 0.0;
  int64_t min_ns = 0;
  int64_t p50_ns = 0;
  int64_t p90_ns = 0;
  int64_t p99_ns = 0;
  int64_t max_ns = 0;
};

class LatencyHistogram {
 public:
  static constexpr int kSubBucketBits = 5;  // 32 bins per octave
  static constexpr int64_t kDefaultMaxNs = 10'000'000'000;  // 10 s

  LatencyHistogram() = default;
  LatencyHistogram(const LatencyHistogram&) = delete;
  LatencyHistogram& operator=(const LatencyHistogram&) = delete;

  // Allocates bins covering [0, max_ns]; larger values land in the last bin
  // (max_ns is still tracked exactly). Allocates, may throw.
  void configure(int64_t max_ns = kDefaultMaxNs);
  // Zeroes every counter. Never allocates; only while the writer is idle.
  void reset() noexcept;

  // Writer thread only. Negative durations count as 0. Never blocks or allocates.
  void record(int64_t ns) noexcept {
    const uint64_t v = ns < 0 ? 0u : static_cast<uint64_t>(ns);
    std::size_t bin = bin_of(v);
    if (bin >= bin_count_) bin = bin_count_ - 1;
    bump(bins_[bin], 1);
    bump(count_, 1);
    bump(sum_, v);
    if (v > max_.load(std::memory_order_relaxed)) max_.store(v, std::memory_order_relaxed);
    if (v < min_.load(std::memory_order_relaxed)) min_.store(v, std::memory_order_relaxed);
  }

  // Any thread. Percentiles are bin midpoints clamped to [min, max].
  LatencySummary summary() const noexcept;
  // Any thread. q in [0, 1]; 0 when empty.
  int64_t percentile(double q) const noexcept;
  uint64_t count() const noexcept { return count_.load(std::memory_order_relaxed); }

  std::size_t bin_count() const noexcept { return bin_count_; }
  // Bin of a value and the value range [lower, lower + width) of a bin.
  static constexpr std::size_t bin_of(uint64_t v) noexcept {
    const int msb = v == 0 ? 0 : 63 - __builtin_clzll(v);
    const int shift = msb > kSubBucketBits ? msb - kSubBucketBits : 0;
    return (static_cast<std::size_t>(shift) << kSubBucketBits) + static_cast<std::size_t>(v >> shift);
  }
  static constexpr uint64_t bin_lower(std::size_t bin) noexcept {
    constexpr std::size_t kSub = std::size_t{1} << kSubBucketBits;
    if (bin < 2 * kSub) return bin;
    const std::size_t shift = bin / kSub - 1;
    return static_cast<uint64_t>(bin - shift * kSub) << shift;
  }
  static constexpr uint64_t bin_width(std::size_t bin) noexcept {
    constexpr std::size_t kSub = std::size_t{1} << kSubBucketBits;
    return bin < 2 * kSub ? 1u : uint64_t{1} << (bin / kSub - 1);
  }

 private:
  static void bump(std::atomic<uint64_t>& a, uint64_t by) noexcept {
    a.store(a.load(std::memory_order_relaxed) + by, std::memory_order_relaxed);
  }

  std::unique_ptr<std::atomic<uint64_t>[]> bins_;
  std::size_t bin_count_ = 0;
  std::atomic<uint64_t> count_{0};
  std::atomic<uint64_t> sum_{0};
  std::atomic<uint64_t> min_{UINT64_MAX};
  std::atomic<uint64_t> max_{0};
};

}  // namespace handcap::pipeline
