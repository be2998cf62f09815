// Shared definitions of the pipeline's lock-free rings (spsc_ring.hpp,
// evicting_spsc_ring.hpp).
#pragma once

#include <cstddef>
#include <cstdint>

namespace handcap::pipeline {

// Destructive interference size used to keep the producer's and the consumer's
// indices on separate cache lines. A constant rather than
// std::hardware_destructive_interference_size: GCC warns (-Winterference-size)
// that the latter may change between compiler versions and flags; 64 bytes is
// the line size of the x86-64 and Cortex-A targets.
inline constexpr std::size_t kCacheLine = 64;

// Result of a blocking ring call.
enum class WaitStatus : uint8_t {
  kOk,       // the element was pushed / popped
  kStopped,  // request_stop() was called and the call could not complete
};

// Smallest power of two >= n (n >= 1).
constexpr std::size_t round_up_pow2(std::size_t n) noexcept {
  std::size_t p = 1;
  while (p < n) p <<= 1;
  return p;
}

}  // namespace handcap::pipeline
