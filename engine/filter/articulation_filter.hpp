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
//   FilterParams::factorised (beyond the paper, the default) runs the same
//   eqs. 4-7 per finger instead of per hand (see FilterParams).
// - kCondensation (section 6.2 baseline): sampling importance resampling with
//   a Gaussian random walk on the resampled previous set, no manifold prior.
// - kRandomSearch (section 6.2 baseline): samples drawn around the previous
//   estimate, the best one kept.
// Particles are stored as structure of arrays and weighted in blocks with
// tbb::parallel_for inside the filter's task arena. Every random number comes
// from a counter-based stream keyed by (seed, frame, iteration, particle), so
// the output is the same for any thread count.
#pragma once

#include <array>
#include <cstdint>
#include <utility>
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
  // Samples per step: per finger and sweep for the factorised sampler (5 x 60
  // = a tenth of CONDENSATION's 3000, docs/sampler.md), per hand otherwise.
  int particles = 60;
  double sigma_s = 0.12;            // eq. 4: spread along the manifold (fraction of b_i b_j)
  double walk_scale = 0.35;         // eq. 6: Sigma = walk_scale^2 diag(PCA variances)
  double basis_radius = 0.06;       // |s_t| or |1 - s_t| below this: "at a basis state"
  double prior_fraction = 0.3;      // share of samples drawn from the previous posterior
  double dynamics_scale = 0.35;     // tracking prior f: N(mu_t, C_t + (this^2) diag(variances))
  double resample_ess = 0.5;        // resample when ESS < this * N (CONDENSATION: always)
  double random_search_scale = 0.6; // random search spread, in PCA standard deviations
  uint64_t seed = 1;

  // Factorised manifold sampling (kManifold only; beyond the paper). Every
  // L_ij restricted to one finger is either a point or the segment between
  // that finger's extended and curled basis postures, so the union of the
  // L_ij (eq. 1) lies in the product of per-finger segments. Each finger is
  // sampled on its own states and segments (finger_states(): extended,
  // curled, and with hook_state hooked): its current joints y_t are
  // projected onto the nearest segment (s_t); within basis_radius of a
  // state every segment from it is chosen with the same probability (the
  // paper's rule at a basis state, section 4.1); then s ~ N(s_t,
  // finger_sigma_s) (eq. 4), y~ = a + s (b - a) (eq. 5), y ~ N(y~, W)
  // (eq. 6, W diagonal in degrees), `particles` samples per finger, each
  // weighed by that finger's likelihood terms with the rest of the hand at
  // the current estimate (HandLikelihood::evaluate_finger),
  // pi = f / g * p(Z | y) (eq. 7). f is the tracking prior N(y_t, Q) times
  // the anatomical constraints of section 2 (DIP = dip_pip_ratio * PIP as a
  // hard constraint, so a finger has three free joints and the thumb four;
  // a curled finger cannot spread: abduction ~ N(0, (a_min + a_range
  // cos^2 flex1)^2); MCP hyperextension ~ half-normal) and a term that
  // keeps postures near the segments (finger_tube_deg); g is the mixture
  // actually sampled, finger_prior_fraction of it N(y_t, Q), s integrated
  // out. The fingers of one sweep are sampled against the same hand
  // (Jacobi, in parallel: no dependence on the thread count); each further
  // sweep starts from the previous one's estimate with the spreads scaled
  // by sweep_shrink. A finger's estimate is its samples' weighted mean.
  // HandTracker sets the anatomical fields below from JointRefineParams
  // (one set of constraints for the sampler and the refinement).
  bool factorised = true;
  int sweeps = 1;
  double sweep_shrink = 0.5;
  double finger_prior_fraction = 0.5;  // share of each finger's samples drawn from N(y_t, Q)
  double finger_sigma_s = 0.15;
  double finger_walk_deg = 4.0;      // W: flexion joints
  double finger_walk_abd_deg = 2.0;  // W: abduction
  double finger_dynamics_deg = 6.0;      // Q: flexion joints
  double finger_dynamics_abd_deg = 4.0;  // Q: abduction
  // f's configuration term (0: off): -r^2 / (2 tube^2), r the distance of
  // the finger's flexion joints from its nearest segment (deg): natural
  // postures lie near the manifolds (section 4.1), also where the image
  // does not show it.
  double finger_tube_deg = 6.0;
  // The segments' curled ends: 0 the space's curled basis postures (glove
  // grasps); 1 the fingers' at the model's flexion limits with no spread
  // (the thumb's from the space); 2 the thumb's at its limits too.
  int curled_at_limits = 1;
  // A third state per finger (not the thumb): hooked, the MCP as extended and
  // PIP, DIP as curled, joined by segments to both (beyond the paper's two).
  bool hook_state = true;
  double dip_pip_ratio = 2.0 / 3.0;
  double abduction_sigma_min_deg = 2.5;
  double abduction_sigma_range_deg = 30.0;
  double hyperextension_sigma_deg = 4.0;
};

// Status of one step (hot path: no exceptions).
enum class FilterStatus : uint8_t { kOk, kCollapsed /* every weight zero or non-finite */ };

struct FilterEstimate {
  space::ConfigVector x;       // configuration-space estimate
  JointAngles joints{};        // model joint angles (degrees), clamped to the model's limits
  double log_likelihood = 0;   // of the best particle (factorised: of the estimate)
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
  // Likelihood evaluations of one step (factorised: fingers x particles x
  // sweeps; otherwise particles).
  int samples_per_step() const noexcept;

  // Model joint angles of a configuration-space point (with the residual).
  JointAngles joints_of(const space::ConfigVector& x) const noexcept;
  // Importance weights of eq. 7 for the current set (normalised), for tests.
  const std::vector<double>& weights() const noexcept { return weight_; }
  const std::vector<double>& log_f() const noexcept { return log_f_; }
  const std::vector<double>& log_g() const noexcept { return log_g_; }
  const std::vector<double>& log_likelihoods() const noexcept { return log_like_; }
  space::ConfigVector particle(int n) const noexcept;
  double particle_s(int n) const noexcept { return s_[static_cast<size_t>(n)]; }
  // Factorised sampling: the last sweep's samples of one finger (its four
  // joints, model degrees), their normalised weights and eq. 7's terms, and
  // the segment each finger samples along (extended e, curled c).
  struct FingerSamples {
    std::vector<std::array<double, kJointsPerFinger>> joints;
    std::vector<double> s, log_like, log_f, log_g, weight;
  };
  const FingerSamples& finger_samples(int finger) const noexcept { return finger_[static_cast<size_t>(finger)]; }
  const std::array<double, kJointsPerFinger>& finger_extended(int finger) const noexcept {
    return seg_ext_[static_cast<size_t>(finger)];
  }
  const std::array<double, kJointsPerFinger>& finger_curled(int finger) const noexcept {
    return seg_curl_[static_cast<size_t>(finger)];
  }
  // The factorised sampler's per-finger states (0 extended, 1 curled, 2
  // hooked with hook_state) and segments between them (state indices).
  static constexpr int kMaxFingerSegments = 3;
  const std::vector<std::array<double, kJointsPerFinger>>& finger_states(int finger) const noexcept {
    return finger_states_[static_cast<size_t>(finger)];
  }
  const std::vector<std::pair<int, int>>& finger_segments(int finger) const noexcept {
    return finger_segments_[static_cast<size_t>(finger)];
  }
  // The nearest of a finger's segments to y (free joints, Euclidean in
  // degrees; flexion_only leaves the abduction out): segment index, s in
  // [0, 1] from its first state, squared distance.
  struct SegmentPoint {
    int segment = 0;
    double s = 0.0, distance2 = 0.0;
  };
  SegmentPoint nearest_finger_segment(int finger, const std::array<double, kJointsPerFinger>& y,
                                      bool flexion_only) const noexcept;
  // The factorised tracking prior's log density of a finger's joints
  // (eq. 7's f, up to a constant): N(y_t, Q) times the anatomical terms.
  double finger_log_f(int finger, const std::array<double, kJointsPerFinger>& y,
                      const std::array<double, kJointsPerFinger>& centre, double scale) const noexcept;

 private:
  void propose(uint64_t frame, int iteration) noexcept;
  void weigh(const Pose& pose) noexcept;
  FilterStatus normalise_and_estimate() noexcept;
  void resample(uint64_t frame, int iteration) noexcept;
  void update_prior() noexcept;
  double log_prior_f(const double* x) const noexcept;
  void factorised_step(const Pose& pose, uint64_t frame, int iteration) noexcept;
  void sample_finger(const Pose& pose, const JointAngles& hand, int finger, int sweep, uint64_t frame,
                     int iteration, int slot) noexcept;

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

  // Factorised sampling state.
  std::array<std::array<double, kJointsPerFinger>, kFingers> seg_ext_{}, seg_curl_{};
  std::array<std::vector<std::array<double, kJointsPerFinger>>, kFingers> finger_states_;
  std::array<std::vector<std::pair<int, int>>, kFingers> finger_segments_;
  std::array<FingerSamples, kFingers> finger_;
  std::array<std::array<double, kJointsPerFinger>, kFingers> finger_mean_{};
  std::array<double, kFingers> finger_ess_{};
  bool factorised_collapsed_ = false;
  uint64_t last_frame_ = 0;
};

}  // namespace handcap
