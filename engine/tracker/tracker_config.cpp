#include "engine/tracker/tracker_config.hpp"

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
  if (threads < 1 || threads > 256) throw InputError("threads: " + std::to_string(threads) + ": out of range [1, 256]");
  if (iterations < 1 || iterations > 8)
    throw InputError("iterations: " + std::to_string(iterations) + ": out of range [1, 8]");
  if (particles < 0 || particles > 100000)
    throw InputError("particles: " + std::to_string(particles) + ": out of range [0, 100000]");
  o.params.filter.particles = particles > 0 ? particles : default_particles(o.params.filter.method);
  o.params.filter.seed = seed;
  o.params.iterations = iterations;
  o.params.refine.enabled = !no_refine;
  o.threads = threads;
  for (const auto& p : params) apply_tracker_param(o.params, p);
}

}  // namespace handcap
