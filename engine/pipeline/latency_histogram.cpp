#include "engine/pipeline/latency_histogram.hpp"

#include <algorithm>
#include <cmath>
#include <stdexcept>

namespace handcap::pipeline {

void LatencyHistogram::configure(int64_t max_ns) {
  if (max_ns <= 0) throw std::invalid_argument("LatencyHistogram: max_ns must be positive");
  bin_count_ = bin_of(static_cast<uint64_t>(max_ns)) + 1;
  bins_ = std::make_unique<std::atomic<uint64_t>[]>(bin_count_);
  reset();
}

void LatencyHistogram::reset() noexcept {
  for (std::size_t i = 0; i < bin_count_; ++i) bins_[i].store(0, std::memory_order_relaxed);
  count_.store(0, std::memory_order_relaxed);
  sum_.store(0, std::memory_order_relaxed);
  min_.store(UINT64_MAX, std::memory_order_relaxed);
  max_.store(0, std::memory_order_relaxed);
}

int64_t LatencyHistogram::percentile(double q) const noexcept {
  const uint64_t n = count();
  if (n == 0 || bin_count_ == 0) return 0;
  q = std::clamp(q, 0.0, 1.0);
  // Rank of the value (1-based): the smallest value with at least q*n values <= it.
  const auto rank = std::max<uint64_t>(1, static_cast<uint64_t>(std::ceil(q * static_cast<double>(n))));
  const uint64_t lo = min_.load(std::memory_order_relaxed);
  const uint64_t hi = max_.load(std::memory_order_relaxed);
  if (rank >= n) return static_cast<int64_t>(hi);  // the largest value is tracked exactly
  uint64_t seen = 0;
  for (std::size_t b = 0; b + 1 < bin_count_; ++b) {  // the last bin also holds the overflow
    seen += bins_[b].load(std::memory_order_relaxed);
    if (seen >= rank) {
      const uint64_t mid = bin_lower(b) + (bin_width(b) - 1) / 2;
      return static_cast<int64_t>(std::clamp(mid, std::min(lo, hi), hi));
    }
  }
  return static_cast<int64_t>(hi);  // in the last bin (or a concurrent writer bumped count first)
}

LatencySummary LatencyHistogram::summary() const noexcept {
  LatencySummary s;
  s.count = count();
  if (s.count == 0) return s;
  s.mean_ns = static_cast<double>(sum_.load(std::memory_order_relaxed)) / static_cast<double>(s.count);
  s.min_ns = static_cast<int64_t>(min_.load(std::memory_order_relaxed));
  s.max_ns = static_cast<int64_t>(max_.load(std::memory_order_relaxed));
  s.p50_ns = percentile(0.50);
  s.p90_ns = percentile(0.90);
  s.p99_ns = percentile(0.99);
  return s;
}

}  // namespace handcap::pipeline
