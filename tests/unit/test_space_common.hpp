// Shared by the test_space_*.cpp files: synthetic hand-like joint samples
// (no dependency on the real glove recordings, which users and CI lack).
#pragma once

#include <algorithm>
#include <array>
#include <cstdint>
#include <random>
#include <vector>

#include "engine/model/hand_model.hpp"

namespace handcap::test {

// Per finger (flex1, abd, flex2, flex3), roughly a natural open hand and fist.
inline constexpr std::array<std::array<double, 4>, kFingers> kSynthExtended = {{
    {2, 8, 2, 2}, {0, 6, 2, 1}, {0, 0, 2, 1}, {0, -4, 2, 1}, {0, -8, 2, 1}}};
inline constexpr std::array<std::array<double, 4>, kFingers> kSynthCurled = {{
    {55, 15, 45, 40}, {85, -4, 95, 57}, {88, 0, 98, 59}, {85, 3, 96, 58}, {80, 6, 90, 54}}};

// Samples: whole-hand grasps of a random closure, and (a fraction
// `independent`) postures with an independent per-finger pattern; DIP = 0.6
// PIP; Gaussian noise; clamped to the default model's limits.
inline std::vector<JointAngles> synthetic_hand_samples(size_t n, uint64_t seed, double noise_deg = 2.0,
                                                       double independent_fraction = 0.3) {
  std::mt19937_64 rng(seed);
  std::uniform_real_distribution<double> u01(0.0, 1.0);
  std::normal_distribution<double> curl_noise(0.0, 0.12), angle_noise(0.0, noise_deg);
  const HandModel& model = default_hand_model();
  std::vector<JointAngles> out;
  out.reserve(n);
  for (size_t k = 0; k < n; ++k) {
    std::array<double, kFingers> curl{};
    const bool independent = u01(rng) < independent_fraction;
    const double closure = u01(rng);
    const auto mask = static_cast<unsigned>(rng() & 31u);
    for (int f = 0; f < kFingers; ++f)
      curl[static_cast<size_t>(f)] = std::clamp((independent ? ((mask >> f) & 1u ? 1.0 : 0.0) : closure) + curl_noise(rng), 0.0, 1.0);
    JointAngles j{};
    for (int f = 0; f < kFingers; ++f)
      for (int s = 0; s < kJointsPerFinger; ++s) {
        const double e = kSynthExtended[static_cast<size_t>(f)][static_cast<size_t>(s)];
        const double c = kSynthCurled[static_cast<size_t>(f)][static_cast<size_t>(s)];
        j[joint_index(f, s)] = e + curl[static_cast<size_t>(f)] * (c - e) + angle_noise(rng);
      }
    for (int f = kIndex; f <= kLittle; ++f) j[joint_index(f, kFlex3)] = 0.6 * j[joint_index(f, kFlex2)];
    j[joint_index(kMiddle, kAbd)] = 0.0;
    out.push_back(clamp_to_limits(model, j));
  }
  return out;
}

}  // namespace handcap::test
