#include "engine/tracker/tracker_config.hpp"

#include <fmt/format.h>

#include "engine/tracker/tracker_params.hpp"
#include "platform/errors.hpp"

namespace handcap {

int TrackerConfig::default_particles(ArticulationMethod m) noexcept {
  switch (m) {
    case ArticulationMethod::kManifold: return FilterParams{}.particles;
    case ArticulationMethod::kCondensation: return 3000;
    case ArticulationMethod::kRandomSearch: return 5000;
  }
  return FilterParams{}.particles;
}

void TrackerConfig::apply(TrackOptions& o) const {
  if (!parse_method(method, o.params.filter.method))
    throw InputError("method: " + method + ": not one of manifold, condensation, random");
  const auto check = [](const char* name, int value, int lo, int hi) {
    if (value < lo || value > hi)
      throw InputError(fmt::format("{}: {}: out of range [{}, {}]", name, value, lo, hi));
  };
  check("threads", threads, 1, kMaxThreads);
  check("iterations", iterations, 1, kMaxIterations);
  check("particles", particles, 0, kMaxParticles);
  o.params.filter.particles = particles > 0 ? particles : default_particles(o.params.filter.method);
  o.params.filter.seed = seed;
  o.params.iterations = iterations;
  o.params.refine.enabled = !no_refine;
  o.threads = threads;
  for (const auto& p : params) apply_tracker_param(o.params, p);
}

}  // namespace handcap
