// Counter-based random numbers: every draw is a pure function of
// (key, counter), so a particle's stream depends only on (seed, frame,
// particle) and results are identical whatever the thread count or the order
// in which blocks run. The mixing function is SplitMix64's finaliser (Steele,
// Lea & Flood 2014), applied twice; it passes BigCrush as a counter generator.
#pragma once

#include <cmath>
#include <cstdint>

namespace handcap::kernels {

constexpr uint64_t splitmix64(uint64_t z) noexcept {
  z += 0x9e3779b97f4a7c15ull;
  z = (z ^ (z >> 30)) * 0xbf58476d1ce4e5b9ull;
  z = (z ^ (z >> 27)) * 0x94d049bb133111ebull;
  return z ^ (z >> 31);
}

// Key of one stream, e.g. stream_key(seed, frame, particle).
constexpr uint64_t stream_key(uint64_t seed, uint64_t a, uint64_t b = 0, uint64_t c = 0) noexcept {
  return splitmix64(splitmix64(splitmix64(splitmix64(seed) ^ a) ^ b) ^ c);
}

class CounterRng {
 public:
  constexpr explicit CounterRng(uint64_t key) noexcept : key_(key) {}

  constexpr uint64_t next_u64() noexcept { return splitmix64(key_ ^ splitmix64(counter_++)); }

  // Uniform in [0, 1), 53 bits.
  double uniform() noexcept { return static_cast<double>(next_u64() >> 11) * 0x1.0p-53; }

  // Uniform integer in [0, n), n > 0 (Lemire's multiply-shift; bias < 2^-32 for n < 2^32).
  uint32_t below(uint32_t n) noexcept {
    return static_cast<uint32_t>((static_cast<uint64_t>(next_u64() >> 32) * n) >> 32);
  }

  // Standard normal by Box-Muller; uses two uniforms per call (no cached state,
  // so the k-th draw of a stream never depends on earlier calls' parity).
  double normal() noexcept {
    const double u1 = 1.0 - uniform();  // (0, 1]
    const double u2 = uniform();
    return std::sqrt(-2.0 * std::log(u1)) * std::cos(6.283185307179586476925 * u2);
  }

 private:
  uint64_t key_;
  uint64_t counter_ = 0;
};

}  // namespace handcap::kernels
