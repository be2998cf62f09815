#include "engine/filter/articulation_filter.hpp"

#include <algorithm>
#include <cmath>
#include <limits>
#include <stdexcept>
#include <string>

#include <Eigen/Cholesky>
#include <tbb/blocked_range.h>
#include <tbb/parallel_for.h>

#include "kernels/random/counter_rng.hpp"

namespace handcap {

namespace {

constexpr double kLog2Pi = 1.8378770664093454836;
constexpr uint64_t kResampleStream = 0xffffffffull;
// Fewer samples than this are drawn without the arena (propose()).
constexpr int kParallelProposalMin = 256;

double log_sum_exp(double a, double b) {
  const double m = std::max(a, b);
  if (!std::isfinite(m)) return m;
  return m + std::log(std::exp(a - m) + std::exp(b - m));
}

}  // namespace

namespace {

// Free joints of a finger under the DIP = r PIP constraint (the thumb has no
// such coupling: all four).
constexpr std::array<int, 4> kThumbFree = {kFlex1, kAbd, kFlex2, kFlex3};
constexpr std::array<int, 3> kFingerFree = {kFlex1, kAbd, kFlex2};

// The free slots as a fixed array, -1 past the last.
constexpr std::array<int, 4> free_slots_of(int finger) {
  return finger == kThumb ? kThumbFree : std::array<int, 4>{kFlex1, kAbd, kFlex2, -1};
}

template <class Fn>
void for_free_slots(int finger, Fn&& fn) {
  if (finger == kThumb)
    for (const int k : kThumbFree) fn(k);
  else
    for (const int k : kFingerFree) fn(k);
}

}  // namespace

const char* method_name(ArticulationMethod m) noexcept {
  switch (m) {
    case ArticulationMethod::kManifold: return "manifold";
    case ArticulationMethod::kCondensation: return "condensation";
    case ArticulationMethod::kRandomSearch: return "random";
  }
  return "?";
}

bool parse_method(const std::string& text, ArticulationMethod& out) noexcept {
  if (text == "manifold") out = ArticulationMethod::kManifold;
  else if (text == "condensation") out = ArticulationMethod::kCondensation;
  else if (text == "random") out = ArticulationMethod::kRandomSearch;
  else return false;
  return true;
}

void ArticulationFilter::configure(const space::ConfigurationSpace& space, const HandModel& model,
                                   const FilterParams& params, HandLikelihood* likelihood, tbb::task_arena* arena) {
  space_ = &space;
  model_ = &model;
  likelihood_ = likelihood;
  arena_ = arena;
  params_ = params;
  left_hand_ = is_left_hand(model);
  n_ = std::clamp(params.particles, 1, 1'000'000);
  dim_ = space.dim();
  const size_t n = static_cast<size_t>(n_), nd = n * static_cast<size_t>(dim_);
  x_.assign(nd, 0.0);
  prev_x_.assign(nd, 0.0);
  s_.assign(n, 0.0);
  manifold_.assign(n, -1);
  for (auto* v : {&log_like_, &log_f_, &log_g_, &log_w_, &weight_, &prev_weight_, &cumulative_}) v->assign(n, 0.0);
  ancestors_.assign(n, 0);
  std_.resize(dim_);
  for (int d = 0; d < dim_; ++d) std_[d] = std::sqrt(std::max(1e-12, space.variances()[d]));
  prior_mean_ = space::ConfigVector::Zero(dim_);
  prior_chol_ = ConfigMatrix::Identity(dim_, dim_);
  estimate_.x = space::ConfigVector::Zero(dim_);
  for (auto& fs : finger_)
    for (auto* v : {&fs.s, &fs.log_like, &fs.log_f, &fs.log_g, &fs.weight}) v->assign(n, 0.0);
  for (auto& fs : finger_) fs.joints.assign(n, {});
  // Each finger's segment: its joints in the open-hand basis state and in a
  // state that curls it (the one curling it alone when the space has it).
  // The space's basis postures carry the glove data's DIP/PIP ratio; the
  // sampler holds DIP = dip_pip_ratio * PIP (section 2's constraint), so the
  // ends' DIPs follow that too.
  const auto& basis = space.basis();
  for (int f = 0; f < kFingers; ++f) {
    const uint8_t bit = static_cast<uint8_t>(1u << f);
    const space::BasisState* ext = nullptr;
    const space::BasisState* curl = nullptr;
    for (const auto& b : basis) {
      if (b.curled_mask == 0) ext = &b;
      if (b.curled_mask == bit || (!curl && (b.curled_mask & bit))) curl = &b;
    }
    if (!ext || !curl) throw std::invalid_argument("configuration space: no open-hand or curled basis state for finger " +
                                                   std::to_string(f));
    JointAngles e = ext->joints, c = curl->joints;
    if (left_hand_) {
      e = mirrored_joints(e);
      c = mirrored_joints(c);
    }
    e = clamp_to_limits(model, e);
    c = clamp_to_limits(model, c);
    for (int k = 0; k < kJointsPerFinger; ++k) {
      seg_ext_[static_cast<size_t>(f)][static_cast<size_t>(k)] = e[joint_index(f, k)];
      seg_curl_[static_cast<size_t>(f)][static_cast<size_t>(k)] = c[joint_index(f, k)];
    }
    if (params.curled_at_limits > (f == kThumb ? 1 : 0)) {
      // "Fully curled" (section 2) as the model's flexion limits, no spread.
      const auto& lim = model.fingers[static_cast<size_t>(f)].limits;
      auto& cf = seg_curl_[static_cast<size_t>(f)];
      cf[kFlex1] = lim[kFlex1].hi;
      cf[kAbd] = std::clamp(0.0, lim[kAbd].lo, lim[kAbd].hi);
      cf[kFlex2] = lim[kFlex2].hi;
      cf[kFlex3] = lim[kFlex3].hi;
    }
    if (f != kThumb) {
      seg_ext_[static_cast<size_t>(f)][kFlex3] = params.dip_pip_ratio * seg_ext_[static_cast<size_t>(f)][kFlex2];
      seg_curl_[static_cast<size_t>(f)][kFlex3] =
          std::clamp(params.dip_pip_ratio * seg_curl_[static_cast<size_t>(f)][kFlex2],
                     model.fingers[static_cast<size_t>(f)].limits[kFlex3].lo,
                     model.fingers[static_cast<size_t>(f)].limits[kFlex3].hi);
    }
    // The finger's states and segments: extended - curled (the restriction
    // of the L_ij), and with hook_state the hooked finger (MCP as extended,
    // PIP and DIP as curled) joined to both.
    auto& st = finger_states_[static_cast<size_t>(f)];
    auto& sg = finger_segments_[static_cast<size_t>(f)];
    st.clear();
    sg.clear();
    st.push_back(seg_ext_[static_cast<size_t>(f)]);
    st.push_back(seg_curl_[static_cast<size_t>(f)]);
    sg.push_back({0, 1});
    if (params.hook_state && f != kThumb) {
      std::array<double, kJointsPerFinger> hook = seg_ext_[static_cast<size_t>(f)];
      hook[kFlex2] = seg_curl_[static_cast<size_t>(f)][kFlex2];
      hook[kFlex3] = seg_curl_[static_cast<size_t>(f)][kFlex3];
      st.push_back(hook);
      sg.push_back({0, 2});
      sg.push_back({2, 1});
    }
  }
}

ArticulationFilter::SegmentPoint ArticulationFilter::nearest_finger_segment(
    int finger, const std::array<double, kJointsPerFinger>& y, bool flexion_only) const noexcept {
  const size_t fi = static_cast<size_t>(finger);
  SegmentPoint best;
  best.distance2 = std::numeric_limits<double>::infinity();
  for (size_t m = 0; m < finger_segments_[fi].size(); ++m) {
    const auto& a = finger_states_[fi][static_cast<size_t>(finger_segments_[fi][m].first)];
    const auto& b = finger_states_[fi][static_cast<size_t>(finger_segments_[fi][m].second)];
    double dd = 0.0, pd = 0.0;
    for (const int k : free_slots_of(finger)) {
      if (k < 0 || (flexion_only && k == kAbd)) continue;
      const size_t u = static_cast<size_t>(k);
      dd += (b[u] - a[u]) * (b[u] - a[u]);
      pd += (y[u] - a[u]) * (b[u] - a[u]);
    }
    const double sm = dd > 0 ? std::clamp(pd / dd, 0.0, 1.0) : 0.0;
    double r2 = 0.0;
    for (const int k : free_slots_of(finger)) {
      if (k < 0 || (flexion_only && k == kAbd)) continue;
      const size_t u = static_cast<size_t>(k);
      const double r = y[u] - a[u] - sm * (b[u] - a[u]);
      r2 += r * r;
    }
    if (r2 < best.distance2) {
      best.segment = static_cast<int>(m);
      best.s = sm;
      best.distance2 = r2;
    }
  }
  return best;
}

int ArticulationFilter::samples_per_step() const noexcept {
  if (params_.method == ArticulationMethod::kManifold && params_.factorised)
    return kFingers * n_ * std::max(1, params_.sweeps);
  return n_;
}

JointAngles ArticulationFilter::joints_of(const space::ConfigVector& x) const noexcept {
  JointAngles j = space_->to_joints(x);
  if (left_hand_) j = mirrored_joints(j);
  for (int k = 0; k < kJoints; ++k) j[k] += residual_[k];
  return clamp_to_limits(*model_, j);
}

space::ConfigVector ArticulationFilter::particle(int n) const noexcept {
  space::ConfigVector x(dim_);
  for (int d = 0; d < dim_; ++d) x[d] = x_[static_cast<size_t>(d) * n_ + n];
  return x;
}

void ArticulationFilter::reset(const JointAngles& joints) noexcept {
  residual_.fill(0.0);
  set_refined(joints);
  for (int i = 0; i < n_; ++i)
    for (int d = 0; d < dim_; ++d) {
      x_[static_cast<size_t>(d) * n_ + i] = estimate_.x[d];
      prev_x_[static_cast<size_t>(d) * n_ + i] = estimate_.x[d];
    }
  std::fill(weight_.begin(), weight_.end(), 1.0 / n_);
  std::fill(prev_weight_.begin(), prev_weight_.end(), 1.0 / n_);
  // Prior: the start configuration with the dynamics spread only.
  prior_mean_ = estimate_.x;
  prior_chol_ = ConfigMatrix::Zero(dim_, dim_);
  double log_det = 0.0;
  for (int d = 0; d < dim_; ++d) {
    prior_chol_(d, d) = params_.dynamics_scale * std_[d];
    log_det += std::log(prior_chol_(d, d));
  }
  prior_log_norm_ = -log_det - 0.5 * dim_ * kLog2Pi;
}

void ArticulationFilter::set_refined(const JointAngles& joints) noexcept {
  const JointAngles right = left_hand_ ? mirrored_joints(joints) : joints;
  estimate_.x = space_->from_joints(right);
  JointAngles recon = space_->to_joints(estimate_.x);
  if (left_hand_) recon = mirrored_joints(recon);
  for (int k = 0; k < kJoints; ++k) residual_[k] = joints[k] - recon[k];
  estimate_.joints = clamp_to_limits(*model_, joints);
  prior_mean_ = estimate_.x;
}

double ArticulationFilter::log_prior_f(const double* x) const noexcept {
  space::ConfigVector diff(dim_);
  for (int d = 0; d < dim_; ++d) diff[d] = x[d] - prior_mean_[d];
  const space::ConfigVector z = prior_chol_.triangularView<Eigen::Lower>().solve(diff);
  return prior_log_norm_ - 0.5 * z.squaredNorm();
}

FilterStatus ArticulationFilter::step(const Pose& pose, uint64_t frame, int iteration) noexcept {
  propose_and_weigh(pose, frame, iteration);
  return estimate_and_resample(frame, iteration);
}

void ArticulationFilter::propose_and_weigh(const Pose& pose, uint64_t frame, int iteration) noexcept {
  if (params_.method == ArticulationMethod::kManifold && params_.factorised) {
    factorised_step(pose, frame, iteration);
    return;
  }
  // Cumulative weights of the previous posterior set (ancestor draws).
  double acc = 0.0;
  for (int i = 0; i < n_; ++i) {
    acc += prev_weight_[static_cast<size_t>(i)];
    cumulative_[static_cast<size_t>(i)] = acc;
  }
  propose(frame, iteration);
  weigh(pose);
}

FilterStatus ArticulationFilter::estimate_and_resample(uint64_t frame, int iteration) noexcept {
  // Factorised: propose_and_weigh() estimated already; there is no hand set to resample.
  if (params_.method == ArticulationMethod::kManifold && params_.factorised)
    return factorised_collapsed_ ? FilterStatus::kCollapsed : FilterStatus::kOk;
  const FilterStatus status = normalise_and_estimate();
  if (status == FilterStatus::kOk) {
    update_prior();
    resample(frame, iteration);
  }
  return status;
}

FilterStatus ArticulationFilter::reweight(const Pose& pose) noexcept {
  if (params_.method == ArticulationMethod::kManifold && params_.factorised) {
    // A further factorised step for the new pose from the current estimate
    // (its own random streams: iteration 1).
    factorised_step(pose, last_frame_, 1);
    return factorised_collapsed_ ? FilterStatus::kCollapsed : FilterStatus::kOk;
  }
  weigh(pose);
  const FilterStatus status = normalise_and_estimate();
  if (status == FilterStatus::kOk) update_prior();
  return status;
}

void ArticulationFilter::propose(uint64_t frame, int iteration) noexcept {
  const space::ConfigurationSpace& sp = *space_;
  const ArticulationMethod method = params_.method;
  const space::ManifoldPoint centre = sp.nearest_manifold(estimate_.x);
  estimate_.manifold = centre.manifold;
  estimate_.s = centre.s;
  // At a basis state b_k: samples pick any manifold starting at b_k (section 4.1).
  int basis_k = -1;
  if (centre.manifold >= 0) {
    if (centre.s >= 1.0 - params_.basis_radius) basis_k = centre.i;
    else if (centre.s <= params_.basis_radius) basis_k = centre.j;
  }
  const double sigma_s = std::max(1e-6, params_.sigma_s);
  const double alpha = std::clamp(params_.prior_fraction, 0.0, 1.0);
  const double log_alpha = std::log(std::max(alpha, 1e-300)), log_1ma = std::log(std::max(1.0 - alpha, 1e-300));
  // Density of x under the manifold proposal of one manifold m = (b_i, b_j)
  // (eqs. 4-6): s ~ N(s_c, sigma_s^2), x ~ N(X~(s), W) with
  // X~(s) = b_j + s e, e = b_i - b_j, W = walk^2 diag(PCA variances).
  // Integrating s out gives exactly x ~ N(b_j + s_c e, W + sigma_s^2 e e^T),
  // a density over x alone, so it mixes with the prior f(x) in g (eq. 7) in
  // the same units (the joint density of (s, x) would not). With W diagonal,
  // Sherman-Morrison: with a = e'W^-1 e, b = r'W^-1 e, c = r'W^-1 r,
  // r = x - b_j - s_c e:  quad = c - sigma_s^2 b^2 / (1 + sigma_s^2 a),
  // log det = log det W + log(1 + sigma_s^2 a).
  double log_walk_det = 0.0;
  for (int d = 0; d < dim_; ++d) log_walk_det += 2.0 * std::log(params_.walk_scale * std_[d]);
  const double s2 = sigma_s * sigma_s;
  auto manifold_log_density = [&](const double* x, int m, double s_centre) {
    const auto& pair = sp.manifolds()[static_cast<size_t>(m)];
    const auto& bi = sp.basis()[static_cast<size_t>(pair.first)].x;
    const auto& bj = sp.basis()[static_cast<size_t>(pair.second)].x;
    double a = 0.0, b = 0.0, c = 0.0;
    for (int d = 0; d < dim_; ++d) {
      const double inv_w2 = 1.0 / (params_.walk_scale * params_.walk_scale * std_[d] * std_[d]);
      const double e = bi[d] - bj[d];
      const double r = x[d] - bj[d] - s_centre * e;
      a += e * e * inv_w2;
      b += r * e * inv_w2;
      c += r * r * inv_w2;
    }
    const double k = 1.0 + s2 * a;
    return -0.5 * (c - s2 * b * b / k + log_walk_det + std::log(k) + dim_ * kLog2Pi);
  };

  const std::vector<int>* from_k = basis_k >= 0 ? &sp.manifolds_from(basis_k) : nullptr;
  auto s_start = [&](int m) {
    // s of b_k on manifold m: 1 when b_k is its b_i, 0 when it is its b_j.
    return sp.manifolds()[static_cast<size_t>(m)].first == basis_k ? 1.0 : 0.0;
  };

  auto body = [&](int i) {
    kernels::CounterRng rng(kernels::stream_key(params_.seed, frame, static_cast<uint64_t>(iteration),
                                                static_cast<uint64_t>(i)));
    double x[space::kMaxDim];
    const size_t n = static_cast<size_t>(n_);
    if (method == ArticulationMethod::kRandomSearch) {
      for (int d = 0; d < dim_; ++d) x[d] = estimate_.x[d] + params_.random_search_scale * std_[d] * rng.normal();
      manifold_[i] = -1;
      log_f_[i] = log_g_[i] = 0.0;
    } else if (method == ArticulationMethod::kCondensation || centre.manifold < 0 || rng.uniform() < alpha) {
      // From the previous posterior: ancestor by its weight, then the dynamics random walk.
      // (CONDENSATION's previous set is already resampled: particle i continues its own ancestor.)
      int anc = i;
      if (method != ArticulationMethod::kCondensation) {
        const double u = rng.uniform() * cumulative_[n - 1];
        anc = static_cast<int>(std::lower_bound(cumulative_.begin(), cumulative_.end(), u) - cumulative_.begin());
        anc = std::min(anc, n_ - 1);
      }
      for (int d = 0; d < dim_; ++d)
        x[d] = prev_x_[static_cast<size_t>(d) * n + anc] + params_.dynamics_scale * std_[d] * rng.normal();
      manifold_[i] = -1;
      s_[i] = 0.0;
    } else {
      // Manifold sample, eqs. 4-6.
      int m = centre.manifold;
      double sc = centre.s;
      if (from_k && !from_k->empty()) {
        m = (*from_k)[rng.below(static_cast<uint32_t>(from_k->size()))];
        sc = s_start(m);
      }
      const double s = sc + sigma_s * rng.normal();
      const auto& pair = sp.manifolds()[static_cast<size_t>(m)];
      const auto& bi = sp.basis()[static_cast<size_t>(pair.first)].x;
      const auto& bj = sp.basis()[static_cast<size_t>(pair.second)].x;
      for (int d = 0; d < dim_; ++d)
        x[d] = s * bi[d] + (1.0 - s) * bj[d] + params_.walk_scale * std_[d] * rng.normal();
      manifold_[i] = m;
      s_[i] = s;
    }
    for (int d = 0; d < dim_; ++d) x_[static_cast<size_t>(d) * n + i] = x[d];
    if (method == ArticulationMethod::kManifold) {
      // Importance density g: the mixture actually sampled (manifold part as the
      // paper's g of eq. 7, prior part approximated by f), and the prior f.
      log_f_[i] = log_prior_f(x);
      // At a basis state the manifold part is the uniform mixture over the
      // manifolds that start there (each drawn with probability 1/M), so g
      // holds their mean density, for every sample whichever part drew it.
      double log_man;
      if (centre.manifold < 0) {
        log_man = -std::numeric_limits<double>::infinity();
      } else if (from_k && !from_k->empty()) {
        // Streaming log-sum-exp (running maximum, rescaled sum): no buffer.
        double mx = -std::numeric_limits<double>::infinity(), sum = 0.0;
        for (const int m : *from_k) {
          const double l = manifold_log_density(x, m, s_start(m));
          if (l > mx) {
            sum = sum * std::exp(mx - l) + 1.0;
            mx = l;
          } else {
            sum += std::exp(l - mx);
          }
        }
        const double count = static_cast<double>(from_k->size());
        log_man = mx + std::log(sum / count);
      } else {
        log_man = manifold_log_density(x, centre.manifold, centre.s);
      }
      log_g_[i] = log_sum_exp(log_alpha + log_f_[i], log_1ma + log_man);
    } else if (method == ArticulationMethod::kCondensation) {
      log_f_[i] = log_g_[i] = 0.0;  // g = f: the weights are the likelihoods
    }
  };

  // A sample costs well under a microsecond here (its likelihood is weighed
  // in weigh()), so a small set is drawn on this thread: handing it to the
  // arena costs more than it saves. Each sample has its own random stream,
  // so the draws are the same either way.
  if (arena_ && n_ >= kParallelProposalMin) {
    arena_->execute([&] {
      tbb::parallel_for(tbb::blocked_range<int>(0, n_, 16), [&](const tbb::blocked_range<int>& r) {
        for (int i = r.begin(); i < r.end(); ++i) body(i);
      });
    });
  } else {
    for (int i = 0; i < n_; ++i) body(i);
  }
}

void ArticulationFilter::weigh(const Pose& pose) noexcept {
  const double inv_t = 1.0 / std::max(1e-9, likelihood_->params().temperature);
  auto block = [&](const tbb::blocked_range<int>& r) {
    const int slot = arena_ ? std::max(0, tbb::this_task_arena::current_thread_index()) : 0;
    space::ConfigVector x(dim_);
    for (int i = r.begin(); i < r.end(); ++i) {
      for (int d = 0; d < dim_; ++d) x[d] = x_[static_cast<size_t>(d) * n_ + i];
      const LikelihoodTerms t = likelihood_->evaluate(pose, joints_of(x), slot);
      log_like_[static_cast<size_t>(i)] = t.total * inv_t;
    }
  };
  if (arena_) {
    arena_->execute([&] { tbb::parallel_for(tbb::blocked_range<int>(0, n_, 8), block); });
  } else {
    block(tbb::blocked_range<int>(0, n_));
  }
}

FilterStatus ArticulationFilter::normalise_and_estimate() noexcept {
  double best = -std::numeric_limits<double>::infinity();
  int best_i = -1;
  double max_lw = -std::numeric_limits<double>::infinity();
  for (int i = 0; i < n_; ++i) {
    const size_t k = static_cast<size_t>(i);
    log_w_[k] = log_like_[k] + log_f_[k] - log_g_[k];
    if (!std::isfinite(log_w_[k])) log_w_[k] = -std::numeric_limits<double>::infinity();
    if (log_w_[k] > max_lw) max_lw = log_w_[k];
    if (std::isfinite(log_like_[k]) && log_like_[k] > best) {
      best = log_like_[k];
      best_i = i;
    }
  }
  if (!std::isfinite(max_lw) || best_i < 0) return FilterStatus::kCollapsed;
  double sum = 0.0;
  for (int i = 0; i < n_; ++i) sum += (weight_[static_cast<size_t>(i)] = std::exp(log_w_[static_cast<size_t>(i)] - max_lw));
  double sum2 = 0.0;
  for (auto& w : weight_) {
    w /= sum;
    sum2 += w * w;
  }
  estimate_.ess = 1.0 / sum2;
  estimate_.log_likelihood = best * likelihood_->params().temperature;
  space::ConfigVector x = space::ConfigVector::Zero(dim_);
  if (params_.method == ArticulationMethod::kRandomSearch) {
    x = particle(best_i);
  } else {
    for (int d = 0; d < dim_; ++d) {
      double m = 0.0;
      const double* col = x_.data() + static_cast<size_t>(d) * n_;
      for (int i = 0; i < n_; ++i) m += weight_[static_cast<size_t>(i)] * col[i];
      x[d] = m;
    }
  }
  estimate_.x = x;
  estimate_.joints = joints_of(x);
  return FilterStatus::kOk;
}

void ArticulationFilter::update_prior() noexcept {
  // f for the next frame: N(mu, C + Q), mu the estimate, C the weighted
  // covariance of the particles, Q the dynamics (moment matching of the
  // propagated posterior).
  ConfigMatrix cov = ConfigMatrix::Zero(dim_, dim_);
  if (params_.method != ArticulationMethod::kRandomSearch) {
    for (int a = 0; a < dim_; ++a)
      for (int b = 0; b <= a; ++b) {
        const double* xa = x_.data() + static_cast<size_t>(a) * n_;
        const double* xb = x_.data() + static_cast<size_t>(b) * n_;
        double c = 0.0;
        for (int i = 0; i < n_; ++i)
          c += weight_[static_cast<size_t>(i)] * (xa[i] - estimate_.x[a]) * (xb[i] - estimate_.x[b]);
        cov(a, b) = cov(b, a) = c;
      }
  }
  for (int d = 0; d < dim_; ++d) cov(d, d) += params_.dynamics_scale * params_.dynamics_scale * std_[d] * std_[d];
  Eigen::LLT<ConfigMatrix> llt(cov);
  if (llt.info() != Eigen::Success) return;  // keep the previous prior
  prior_chol_ = llt.matrixL();
  double log_det = 0.0;
  for (int d = 0; d < dim_; ++d) log_det += std::log(prior_chol_(d, d));
  prior_log_norm_ = -log_det - 0.5 * dim_ * kLog2Pi;
  prior_mean_ = estimate_.x;
}

void ArticulationFilter::resample(uint64_t frame, int iteration) noexcept {
  const size_t n = static_cast<size_t>(n_);
  const bool always = params_.method == ArticulationMethod::kCondensation;
  if (!always && estimate_.ess >= params_.resample_ess * n_) {
    prev_x_ = x_;  // same size: copies into the existing storage
    prev_weight_ = weight_;
    return;
  }
  // Systematic resampling: one uniform offset, N evenly spaced pointers.
  kernels::CounterRng rng(kernels::stream_key(params_.seed, frame, static_cast<uint64_t>(iteration), kResampleStream));
  const double step = 1.0 / n_;
  double u = rng.uniform() * step;
  double c = weight_[0];
  size_t j = 0;
  for (size_t i = 0; i < n; ++i) {
    while (u > c && j + 1 < n) c += weight_[++j];
    ancestors_[i] = static_cast<int32_t>(j);
    u += step;
  }
  for (int d = 0; d < dim_; ++d) {
    const double* src = x_.data() + static_cast<size_t>(d) * n;
    double* dst = prev_x_.data() + static_cast<size_t>(d) * n;
    for (size_t i = 0; i < n; ++i) dst[i] = src[ancestors_[i]];
  }
  std::fill(prev_weight_.begin(), prev_weight_.end(), step);
}


double ArticulationFilter::finger_log_f(int finger, const std::array<double, kJointsPerFinger>& y,
                                        const std::array<double, kJointsPerFinger>& centre,
                                        double scale) const noexcept {
  double l = 0.0;
  for_free_slots(finger, [&](int k) {
    const double q = scale * (k == kAbd ? params_.finger_dynamics_abd_deg : params_.finger_dynamics_deg);
    const double z = (y[static_cast<size_t>(k)] - centre[static_cast<size_t>(k)]) / q;
    l += -0.5 * z * z - std::log(q) - 0.5 * kLog2Pi;
  });
  if (params_.finger_tube_deg > 0) {
    // Natural postures lie near the finger's segments (section 4.1: "around
    // a basis state or on the manifold"): -r^2 / 2, r the distance of the
    // flexion joints from the nearest segment in units of finger_tube_deg.
    const double r2 = nearest_finger_segment(finger, y, true).distance2;
    l -= 0.5 * r2 / (params_.finger_tube_deg * params_.finger_tube_deg);
  }
  if (finger != kThumb) {
    if (params_.abduction_sigma_range_deg > 0) {
      const double c = std::max(0.0, std::cos(y[kFlex1] * kRadPerDeg));
      const double sigma = params_.abduction_sigma_min_deg + params_.abduction_sigma_range_deg * c * c;
      const double z = y[kAbd] / sigma;
      l += -0.5 * z * z - std::log(sigma);
    }
    if (params_.hyperextension_sigma_deg > 0) {
      const double h = std::min(0.0, y[kFlex1]) / params_.hyperextension_sigma_deg;
      l += -0.5 * h * h;
    }
  }
  return l;
}

void ArticulationFilter::sample_finger(const Pose& pose, const JointAngles& hand, int finger, int sweep,
                                       uint64_t frame, int iteration, int slot) noexcept {
  const size_t fi = static_cast<size_t>(finger);
  FingerSamples& fs = finger_[fi];
  const auto& lim = model_->fingers[fi].limits;
  const auto& states = finger_states_[fi];
  const auto& segments = finger_segments_[fi];
  const double scale = std::pow(std::clamp(params_.sweep_shrink, 1e-3, 1.0), sweep);
  const double sigma_s = std::max(1e-6, scale * params_.finger_sigma_s);
  const double alpha = std::clamp(params_.finger_prior_fraction, 0.0, 1.0);
  const double log_alpha = std::log(std::max(alpha, 1e-300)), log_1ma = std::log(std::max(1.0 - alpha, 1e-300));
  const double inv_t = 1.0 / std::max(1e-9, likelihood_->params().temperature);
  std::array<double, kJointsPerFinger> centre{}, w{}, q{};
  for (int k = 0; k < kJointsPerFinger; ++k) {
    centre[static_cast<size_t>(k)] = hand[joint_index(finger, k)];
    w[static_cast<size_t>(k)] = scale * (k == kAbd ? params_.finger_walk_abd_deg : params_.finger_walk_deg);
    q[static_cast<size_t>(k)] = scale * (k == kAbd ? params_.finger_dynamics_abd_deg : params_.finger_dynamics_deg);
  }
  // Section 4.1 per finger: the finger's current joints projected onto the
  // nearest segment (s_t); within basis_radius of a state, every segment
  // from that state is chosen with the same probability and s starts at the
  // state. Each choice c is a segment from a_c to b_c with centre s_c.
  struct Choice {
    std::array<double, kJointsPerFinger> a, d;
    double s_centre;
  };
  std::array<Choice, kMaxFingerSegments> choices{};
  int n_choices = 0;
  const SegmentPoint near = nearest_finger_segment(finger, centre, false);
  {
    const auto& seg = segments[static_cast<size_t>(near.segment)];
    int at_state = -1;
    if (near.s <= params_.basis_radius) at_state = seg.first;
    else if (near.s >= 1.0 - params_.basis_radius) at_state = seg.second;
    for (size_t m = 0; m < segments.size(); ++m) {
      const auto& sm = segments[m];
      if (at_state >= 0 ? (sm.first != at_state && sm.second != at_state) : static_cast<int>(m) != near.segment)
        continue;
      Choice& c = choices[static_cast<size_t>(n_choices++)];
      const auto& a = states[static_cast<size_t>(sm.first)];
      const auto& b = states[static_cast<size_t>(sm.second)];
      c.a = a;
      for (int k = 0; k < kJointsPerFinger; ++k) c.d[static_cast<size_t>(k)] = b[static_cast<size_t>(k)] - a[static_cast<size_t>(k)];
      c.s_centre = at_state < 0 ? near.s : (sm.first == at_state ? 0.0 : 1.0);
    }
  }
  // Manifold part of g with s integrated out (as in propose()): for choice
  // c the finger's free joints are N(a_c + s_c d_c, W + sigma_s^2 d_c d_c^T)
  // (Sherman-Morrison, W diagonal); g's manifold part is their mean.
  double log_walk_det = 0.0;
  int free_dims = 0;
  for_free_slots(finger, [&](int k) {
    log_walk_det += 2.0 * std::log(w[static_cast<size_t>(k)]);
    ++free_dims;
  });
  std::array<double, kMaxFingerSegments> choice_a{};
  for (int m = 0; m < n_choices; ++m) {
    double a = 0.0;
    for_free_slots(finger, [&](int k) {
      const size_t u = static_cast<size_t>(k);
      a += choices[static_cast<size_t>(m)].d[u] * choices[static_cast<size_t>(m)].d[u] / (w[u] * w[u]);
    });
    choice_a[static_cast<size_t>(m)] = a;
  }
  const double s2 = sigma_s * sigma_s;
  auto log_manifold = [&](const std::array<double, kJointsPerFinger>& y) {
    double mx = -std::numeric_limits<double>::infinity(), sum = 0.0;
    for (int m = 0; m < n_choices; ++m) {
      const Choice& c = choices[static_cast<size_t>(m)];
      double b = 0.0, cq = 0.0;
      for_free_slots(finger, [&](int k) {
        const size_t u = static_cast<size_t>(k);
        const double inv_w2 = 1.0 / (w[u] * w[u]);
        const double r = y[u] - c.a[u] - c.s_centre * c.d[u];
        b += r * c.d[u] * inv_w2;
        cq += r * r * inv_w2;
      });
      const double kk = 1.0 + s2 * choice_a[static_cast<size_t>(m)];
      const double l = -0.5 * (cq - s2 * b * b / kk + log_walk_det + std::log(kk) + free_dims * kLog2Pi);
      if (l > mx) {
        sum = sum * std::exp(mx - l) + 1.0;
        mx = l;
      } else {
        sum += std::exp(l - mx);
      }
    }
    return mx + std::log(sum / n_choices);
  };
  auto log_dynamics = [&](const std::array<double, kJointsPerFinger>& y) {
    double l = 0.0;
    for_free_slots(finger, [&](int k) {
      const size_t u = static_cast<size_t>(k);
      const double z = (y[u] - centre[u]) / q[u];
      l += -0.5 * z * z - std::log(q[u]) - 0.5 * kLog2Pi;
    });
    return l;
  };
  JointAngles cand = hand;
  const uint64_t stream_iteration = 1024 + static_cast<uint64_t>(iteration) * 64 + static_cast<uint64_t>(sweep);
  for (int i = 0; i < n_; ++i) {
    const size_t ui = static_cast<size_t>(i);
    kernels::CounterRng rng(kernels::stream_key(params_.seed, frame, stream_iteration,
                                                static_cast<uint64_t>(finger) * static_cast<uint64_t>(n_) + ui));
    std::array<double, kJointsPerFinger> y = centre;
    if (rng.uniform() < alpha) {
      for_free_slots(finger, [&](int k) { y[static_cast<size_t>(k)] = centre[static_cast<size_t>(k)] + q[static_cast<size_t>(k)] * rng.normal(); });
      fs.s[ui] = -1.0;
    } else {
      const Choice& c = choices[n_choices > 1 ? rng.below(static_cast<uint32_t>(n_choices)) : 0];
      const double s = c.s_centre + sigma_s * rng.normal();  // eq. 4
      for_free_slots(finger, [&](int k) {
        const size_t u = static_cast<size_t>(k);
        y[u] = c.a[u] + s * c.d[u] + w[u] * rng.normal();  // eqs. 5, 6
      });
      fs.s[ui] = s;
    }
    for_free_slots(finger, [&](int k) {
      y[static_cast<size_t>(k)] = std::clamp(y[static_cast<size_t>(k)], lim[static_cast<size_t>(k)].lo, lim[static_cast<size_t>(k)].hi);
    });
    if (finger != kThumb)
      y[kFlex3] = std::clamp(params_.dip_pip_ratio * y[kFlex2], lim[kFlex3].lo, lim[kFlex3].hi);
    // f and g at the sample as evaluated (within the joint limits).
    fs.log_f[ui] = finger_log_f(finger, y, centre, scale);
    fs.log_g[ui] = log_sum_exp(log_alpha + log_dynamics(y), log_1ma + log_manifold(y));
    for (int k = 0; k < kJointsPerFinger; ++k) cand[joint_index(finger, k)] = y[static_cast<size_t>(k)];
    fs.log_like[ui] = likelihood_->evaluate_finger(pose, cand, slot).total * inv_t;
    fs.joints[ui] = y;
  }
  // Weights of eq. 7, normalised over the finger's samples; the estimate is
  // their weighted mean.
  double mx = -std::numeric_limits<double>::infinity();
  for (int i = 0; i < n_; ++i) {
    const size_t ui = static_cast<size_t>(i);
    double lw = fs.log_like[ui] + fs.log_f[ui] - fs.log_g[ui];
    if (!std::isfinite(lw)) lw = -std::numeric_limits<double>::infinity();
    fs.weight[ui] = lw;
    mx = std::max(mx, lw);
  }
  if (!std::isfinite(mx)) {
    finger_mean_[fi] = centre;
    finger_ess_[fi] = 0.0;
    return;
  }
  double sum = 0.0, sum2 = 0.0;
  for (double& v : fs.weight) sum += (v = std::exp(v - mx));
  std::array<double, kJointsPerFinger> mean{};
  for (int i = 0; i < n_; ++i) {
    const size_t ui = static_cast<size_t>(i);
    const double wi = fs.weight[ui] /= sum;
    sum2 += wi * wi;
    for (int k = 0; k < kJointsPerFinger; ++k) mean[static_cast<size_t>(k)] += wi * fs.joints[ui][static_cast<size_t>(k)];
  }
  finger_mean_[fi] = mean;
  finger_ess_[fi] = 1.0 / sum2;
}

void ArticulationFilter::factorised_step(const Pose& pose, uint64_t frame, int iteration) noexcept {
  last_frame_ = frame;
  JointAngles hand = estimate_.joints;
  factorised_collapsed_ = false;
  const int sweeps = std::max(1, params_.sweeps);
  for (int sweep = 0; sweep < sweeps; ++sweep) {
    // Every finger of a sweep against the same hand (Jacobi): the result
    // does not depend on which thread samples which finger.
    auto finger_body = [&](int f) {
      const int slot = arena_ ? std::max(0, tbb::this_task_arena::current_thread_index()) : 0;
      likelihood_->begin_finger(pose, hand, f, slot);
      sample_finger(pose, hand, f, sweep, frame, iteration, slot);
    };
    if (arena_) {
      arena_->execute([&] {
        tbb::parallel_for(tbb::blocked_range<int>(0, kFingers, 1), [&](const tbb::blocked_range<int>& r) {
          for (int f = r.begin(); f < r.end(); ++f) finger_body(f);
        });
      });
    } else {
      for (int f = 0; f < kFingers; ++f) finger_body(f);
    }
    for (int f = 0; f < kFingers; ++f) {
      if (finger_ess_[static_cast<size_t>(f)] <= 0.0) factorised_collapsed_ = true;
      for (int k = 0; k < kJointsPerFinger; ++k) hand[joint_index(f, k)] = finger_mean_[static_cast<size_t>(f)][static_cast<size_t>(k)];
    }
  }
  double ess = 0.0;
  for (const double v : finger_ess_) ess += v / kFingers;
  set_refined(hand);
  estimate_.ess = ess;
  estimate_.log_likelihood = likelihood_->evaluate(pose, estimate_.joints, 0).total;
  const space::ManifoldPoint centre = space_->nearest_manifold(estimate_.x);
  estimate_.manifold = centre.manifold;
  estimate_.s = centre.s;
}

}  // namespace handcap
