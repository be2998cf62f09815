// Finger articulation by sequential Monte Carlo (paper section 4.1).
//
// The state is a point X of the configuration space (engine/space, PCA of real
// glove data). Three samplers share the weighting machinery:
// - kManifold, the paper's method: the previous estimate X_t is projected onto
//   its nearest manifold L_ij (parameter s_t); samples are drawn along it,
//   s ~ N(s_t, sigma) (eq. 4), X~ = s b_i + (1 - s) b_j (eq. 5), then a random
//   walk X ~ N(X~, Sigma) (eq. 6); when X_t sits at a basis state b_k a
//   manifold is chosen uniformly among those that start there. A fraction of
//   the samples (defensive mixture, beyond the paper) comes from the previous
//   posterior instead, so that configurations off every manifold stay
//   reachable. Weights are compensated, pi = f / g * p(Z | X) (eq. 7), with f
//   the tracking prior p(X_t+1 | Z_t) and g the importance density.
// - kCondensation (section 6.2 baseline): sampling importance resampling with
//   a Gaussian random walk on the resampled previous set, no manifold prior.
// - kRandomSearch (section 6.2 baseline): samples drawn around the previous
//   estimate, the best one kept.
// Particles are stored as structure of arrays and weighted in blocks with
// tbb::parallel_for inside the filter's task arena. Every random number comes
// from a counter-based stream keyed by (seed, frame, iteration, particle), so
// the output is the same for any thread count.
#pragma once

#include <cstdint>
#include <vector>

#include <Eigen/Core>
#include <tbb/task_arena.h>

#include "engine/filter/hand_likelihood.hpp"
#include "engine/space/configuration_space.hpp"


namespace handcap {

enum class ArticulationMethod : uint8_t { kManifold, kCondensation, kRandomSearch };

const char* method_name(ArticulationMethod m) noexcept;
bool parse_method(const std::string& text, ArticulationMethod& out) noexcept;

struct FilterParams {
  ArticulationMethod method = ArticulationMethod::kManifold;
  int particles = 40;  // measured best for accuracy within the latency budget (docs/tuning.md)
  double sigma_s = 0.12;            // eq. 4: spread along the manifold (fraction of b_i b_j)
  double walk_scale = 0.35;         // eq. 6: Sigma = walk_scale^2 diag(PCA variances)
  double basis_radius = 0.06;       // |s_t| or |1 - s_t| below this: "at a basis state"
  double prior_fraction = 0.3;      // share of samples drawn from the previous posterior
  double dynamics_scale = 0.35;     // tracking prior f: N(mu_t, C_t + (this^2) diag(variances))
  double resample_ess = 0.5;        // resample when ESS < this * N (CONDENSATION: always)
  double random_search_scale = 0.6; // random search spread, in PCA standard deviations
  uint64_t seed = 1;
};

// Status of one step (hot path: no exceptions).
enum class FilterStatus : uint8_t { kOk, kCollapsed /* every weight zero or non-finite */ };

struct FilterEstimate {
  space::ConfigVector x;       // configuration-space estimate
  JointAngles joints{};        // model joint angles (degrees), clamped to the model's limits
  double log_likelihood = 0;   // of the best particle
  double ess = 0;              // effective sample size after weighting
  int manifold = -1;           // nearest manifold used by the proposal
  double s = 0;                // its line parameter
};

class ArticulationFilter {
 public:
  // Allocates every buffer. `likelihood` and `arena` are borrowed and must
  // outlive the filter; the likelihood must have at least arena concurrency slots.
  void configure(const space::ConfigurationSpace& space, const HandModel& model, const FilterParams& params,
                 HandLikelihood* likelihood, tbb::task_arena* arena);

  // Starts from a known configuration (init.csv's joint angles): every particle at it.
  void reset(const JointAngles& joints) noexcept;

  // One SMC step: propose, weight against the prepared frame for the given
  // global pose, estimate, resample. No allocation. The two halves are also
  // callable on their own (the pipeline's weighting and resampling stages).
  FilterStatus step(const Pose& pose, uint64_t frame, int iteration) noexcept;
  void propose_and_weigh(const Pose& pose, uint64_t frame, int iteration) noexcept;
  FilterStatus estimate_and_resample(uint64_t frame, int iteration) noexcept;

  // Re-weights the current particle set for an updated pose (divide and
  // conquer: the pose moved after the first articulation pass).
  FilterStatus reweight(const Pose& pose) noexcept;

  // Replaces the estimate by refined joint angles (e.g. the local refinement):
  // their configuration-space projection becomes the proposal centre and the
  // remainder is kept as a residual added to every hypothesis.
  void set_refined(const JointAngles& joints) noexcept;

  const FilterEstimate& estimate() const noexcept { return estimate_; }
  const FilterParams& params() const noexcept { return params_; }
  int particles() const noexcept { return n_; }

  // Model joint angles of a configuration-space point (with the residual).
  JointAngles joints_of(const space::ConfigVector& x) const noexcept;
  // Importance weights of eq. 7 for the current set (normalised), for tests.
  const std::vector<double>& weights() const noexcept { return weight_; }
  const std::vector<double>& log_f() const noexcept { return log_f_; }
  const std::vector<double>& log_g() const noexcept { return log_g_; }
  const std::vector<double>& log_likelihoods() const noexcept { return log_like_; }
  space::ConfigVector particle(int n) const noexcept;
  double particle_s(int n) const noexcept { return s_[static_cast<size_t>(n)]; }

 private:
  void propose(uint64_t frame, int iteration) noexcept;
  void weigh(const Pose& pose) noexcept;
  FilterStatus normalise_and_estimate() noexcept;
  void resample(uint64_t frame, int iteration) noexcept;
  void update_prior() noexcept;
  double log_prior_f(const double* x) const noexcept;

  const space::ConfigurationSpace* space_ = nullptr;
  const HandModel* model_ = nullptr;
  HandLikelihood* likelihood_ = nullptr;
  tbb::task_arena* arena_ = nullptr;
  FilterParams params_;
  bool left_hand_ = false;
  int n_ = 0, dim_ = 0;

  // Structure of arrays: x_[d * n_ + i] is coordinate d of particle i.
  std::vector<double> x_, prev_x_;
  std::vector<double> s_;            // drawn line parameter (manifold samples)
  std::vector<int32_t> manifold_;    // manifold of the sample, -1 for prior-component samples
  std::vector<double> log_like_, log_f_, log_g_, log_w_, weight_;
  std::vector<double> prev_weight_;
  std::vector<int32_t> ancestors_;
  JointAngles residual_{};           // joint-space remainder outside the configuration space

  // Tracking prior f: Gaussian N(mu, C + Q) (moment-matched posterior + dynamics).
  using ConfigMatrix = Eigen::Matrix<double, Eigen::Dynamic, Eigen::Dynamic, 0, space::kMaxDim, space::kMaxDim>;
  space::ConfigVector prior_mean_;
  ConfigMatrix prior_chol_;          // lower Cholesky factor of C + Q
  double prior_log_norm_ = 0;
  space::ConfigVector std_;          // sqrt of the PCA variances
  std::vector<double> cumulative_;   // scratch: cumulative weights of the previous set
  FilterEstimate estimate_;
};

}  // namespace handcap
