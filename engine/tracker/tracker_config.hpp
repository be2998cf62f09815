// The tracker's user-facing choices (sampler, sample count, seed, passes,
// refinement, threads, NAME=VALUE parameters) and how they become
// TrackOptions: one definition for the program's options (apps/handcap) and
// the library's TrackerSettings (include/handcap/handcap.hpp), so both track
// alike for the same choices.
#pragma once

#include <cstdint>
#include <string>
#include <vector>

#include "engine/filter/articulation_filter.hpp"
#include "engine/tracker/track_loop.hpp"

namespace handcap {

struct TrackerConfig {
  // Bounds apply() enforces, which the command line checks while parsing.
  static constexpr int kMaxThreads = 256;
  static constexpr int kMaxIterations = 8;
  static constexpr int kMaxParticles = 100000;

  std::string method = "manifold";  // manifold (the paper's, section 4), condensation, random
  int particles = 0;                // 0: the method's default (default_particles)
  int threads = 2;                  // weighting arena concurrency, >= 1
  uint64_t seed = 1;
  int iterations = 2;               // divide-and-conquer passes per frame (section 5)
  bool no_refine = false;           // the paper's method alone, no joint-space refinement
  std::vector<std::string> params;  // NAME=VALUE, engine/tracker/tracker_params.hpp

  // Default sample counts: the paper's baselines use 5000 (random) and 3000
  // (CONDENSATION); the manifold method FilterParams' default.
  static int default_particles(ArticulationMethod m) noexcept;

  // Sets o.params.filter (method, particles, seed), o.params.iterations,
  // o.params.refine.enabled, o.threads and every NAME=VALUE. Throws
  // InputError for an unknown method, a count outside its bounds above or a
  // bad parameter (apply_tracker_param's message).
  void apply(TrackOptions& o) const;
};

}  // namespace handcap
