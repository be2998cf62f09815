// Finger articulation by sequential Monte Carlo (engine/filter/articulation_filter,
// paper section 4.1): the importance weights of eq. 7 against the exposed
// log f, log g and likelihoods, f and g recomputed independently from eqs. 4-6,
// the statistics of samples drawn along a manifold and at a basis state,
// thread-count and seed determinism for all three methods, and the filter
// (and the joint refiner) moving the estimate toward the rendered articulation.
#include <algorithm>
#include <array>
#include <cmath>
#include <limits>
#include <span>
#include <vector>

#include <Eigen/Cholesky>
#include <gtest/gtest.h>
#include <tbb/task_arena.h>

#include "engine/filter/articulation_filter.hpp"
#include "engine/filter/joint_refiner.hpp"
#include "engine/space/configuration_space.hpp"
#include "tests/unit/test_filter_fixtures.hpp"

using namespace handcap;

namespace {

constexpr int kW = 640, kH = 480;
constexpr double kLog2Pi = 1.8378770664093454836;

struct Scene {
  HandModel model = default_hand_model();
  const space::ConfigurationSpace& space = space::default_space();
  test::RenderedFrames frames{model, kW, kH};
  HandLikelihood like;
  Pose pose = test::frontal_pose(330, 300, 1.45, 6.0, 6.0, -4.0);
  Scene() { like.configure(model, kW, kH, LikelihoodParams{}, 2); }
  void show(const JointAngles& joints, uint64_t key = 1) {
    ASSERT_EQ(frames.render(test::record(pose, joints), key), kernels::EdgeStatus::kOk);
    like.prepare_frame(frames.maps());
  }
};

double mean_abs_joint_error(const JointAngles& a, const JointAngles& b) {
  double e = 0.0;
  for (int k = 0; k < kJoints; ++k) e += std::fabs(a[k] - b[k]);
  return e / kJoints;
}

// Weights of eq. 7 from the exposed logs: w_i ∝ exp(log L_i + log f_i - log g_i).
void expect_weights_follow_eq7(const ArticulationFilter& f) {
  const int n = f.particles();
  std::vector<double> lw(n);
  double mx = -std::numeric_limits<double>::infinity();
  for (int i = 0; i < n; ++i) {
    lw[i] = f.log_likelihoods()[i] + f.log_f()[i] - f.log_g()[i];
    mx = std::max(mx, lw[i]);
  }
  ASSERT_TRUE(std::isfinite(mx));
  double sum = 0.0, sum2 = 0.0;
  for (int i = 0; i < n; ++i) sum += std::exp(lw[i] - mx);
  for (int i = 0; i < n; ++i) {
    const double w = std::exp(lw[i] - mx) / sum;
    EXPECT_NEAR(f.weights()[i], w, 1e-12 + 1e-9 * w) << "particle " << i;
    sum2 += w * w;
  }
  EXPECT_NEAR(f.estimate().ess, 1.0 / sum2, 1e-9 / sum2);
}

// log of N(x; mean, diag(sd^2)).
double log_normal_diag(const space::ConfigVector& x, const space::ConfigVector& mean, const space::ConfigVector& sd) {
  double q = 0.0, ld = 0.0;
  for (int d = 0; d < x.size(); ++d) {
    const double z = (x[d] - mean[d]) / sd[d];
    q += z * z;
    ld += std::log(sd[d]);
  }
  return -0.5 * q - ld - 0.5 * static_cast<double>(x.size()) * kLog2Pi;
}

// log of N(x; mean, cov) for a full covariance (Cholesky), independent of
// the filter's closed form.
double log_normal_full(const space::ConfigVector& x, const space::ConfigVector& mean, const Eigen::MatrixXd& cov) {
  const Eigen::LLT<Eigen::MatrixXd> llt(cov);
  const Eigen::VectorXd z = llt.matrixL().solve(Eigen::VectorXd(x - mean));
  const double log_det = 2.0 * llt.matrixL().toDenseMatrix().diagonal().array().log().sum();
  return -0.5 * (z.squaredNorm() + log_det + static_cast<double>(x.size()) * kLog2Pi);
}

// Density of the manifold proposal of eqs. 4-6 with s integrated out:
// x = b_j + s (b_i - b_j) + walk noise, s ~ N(s_c, sigma_s^2), so x is
// Gaussian with mean b_j + s_c e and covariance W + sigma_s^2 e e^T.
double log_manifold_density(const space::ConfigVector& x, const space::ConfigVector& bi, const space::ConfigVector& bj,
                            double s_centre, double sigma_s, const space::ConfigVector& walk_sd) {
  const Eigen::VectorXd e = bi - bj;
  Eigen::MatrixXd cov = Eigen::MatrixXd(walk_sd.array().square().matrix().asDiagonal());
  cov += sigma_s * sigma_s * e * e.transpose();
  return log_normal_full(x, bj + s_centre * e, cov);
}

space::ConfigVector pca_sd(const space::ConfigurationSpace& sp, double scale) {
  space::ConfigVector sd(sp.dim());
  for (int d = 0; d < sp.dim(); ++d) sd[d] = scale * std::sqrt(sp.variances()[d]);
  return sd;
}

// A configuration in the middle of a manifold (not at a basis state): the
// midpoint of the open hand and the fist, moved a little toward the index.
space::ConfigVector mid_manifold_point(const space::ConfigurationSpace& sp) {
  const int open = 0, fist = static_cast<int>(sp.basis().size()) - 1;
  return 0.5 * sp.basis()[open].x + 0.3 * sp.basis()[fist].x + 0.2 * sp.basis()[2].x;
}

struct MomentStats {
  double n = 0, mean = 0, var = 0;
};
MomentStats moments(const std::vector<double>& v) {
  MomentStats m;
  m.n = static_cast<double>(v.size());
  for (double x : v) m.mean += x;
  m.mean /= m.n;
  for (double x : v) m.var += (x - m.mean) * (x - m.mean);
  m.var /= m.n - 1;
  return m;
}

}  // namespace

TEST(ArticulationFilter, ImportanceWeightsFollowEq7) {
  // Weights against the exposed logs for every method, and, for the
  // manifold method on its first step after reset, f and g recomputed from
  // the paper's densities: f = N(x0, (dynamics sd)^2) (the start's prior),
  // g = alpha f + (1 - alpha) p_m(x), p_m the density of x under eqs. 4-6
  // (s ~ N(s_t, sigma), x ~ N(X~(s), Sigma), s integrated out).
  Scene sc;
  sc.show(test::named_posture("grasp"), 3);
  tbb::task_arena arena(2);
  const space::ConfigurationSpace& sp = sc.space;
  for (const ArticulationMethod method :
       {ArticulationMethod::kManifold, ArticulationMethod::kCondensation, ArticulationMethod::kRandomSearch}) {
    FilterParams fp;
    fp.method = method;
    fp.factorised = false;  // the paper's whole-hand sampler (the factorised one: FactorisedWeightsFollowEq7)
    fp.particles = 400;
    ArticulationFilter f;
    f.configure(sp, sc.model, fp, &sc.like, &arena);
    f.reset(clamp_to_limits(sc.model, sp.to_joints(mid_manifold_point(sp))));
    const space::ConfigVector x0 = f.estimate().x;
    ASSERT_EQ(f.step(sc.pose, 1, 0), FilterStatus::kOk);
    expect_weights_follow_eq7(f);
    if (method == ArticulationMethod::kCondensation || method == ArticulationMethod::kRandomSearch) {
      for (int i = 0; i < f.particles(); ++i) {
        EXPECT_EQ(f.log_f()[i], 0.0);
        EXPECT_EQ(f.log_g()[i], 0.0);
      }
    }
    if (method == ArticulationMethod::kRandomSearch) {
      // The best sample is the estimate.
      const auto& ll = f.log_likelihoods();
      const int best = static_cast<int>(std::max_element(ll.begin(), ll.end()) - ll.begin());
      EXPECT_EQ(f.estimate().x, f.particle(best));
      EXPECT_DOUBLE_EQ(f.estimate().log_likelihood, ll[best] * sc.like.params().temperature);
    }
    if (method != ArticulationMethod::kManifold) continue;

    const space::ManifoldPoint centre = sp.nearest_manifold(x0);
    ASSERT_GT(centre.s, fp.basis_radius);
    ASSERT_LT(centre.s, 1.0 - fp.basis_radius);
    EXPECT_EQ(f.estimate().manifold, centre.manifold);
    EXPECT_DOUBLE_EQ(f.estimate().s, centre.s);
    const auto& bi = sp.basis()[centre.i].x;
    const auto& bj = sp.basis()[centre.j].x;
    const space::ConfigVector f_sd = pca_sd(sp, fp.dynamics_scale), walk_sd = pca_sd(sp, fp.walk_scale);
    int manifold_samples = 0;
    for (int i = 0; i < f.particles(); ++i) {
      const space::ConfigVector x = f.particle(i);
      const double lf = log_normal_diag(x, x0, f_sd);
      EXPECT_NEAR(f.log_f()[i], lf, 1e-9 * std::fabs(lf)) << i;
      // Manifold component: the proposal's density of x (s integrated out),
      // whichever part of the mixture drew the sample.
      if (f.particle_s(i) != 0.0) ++manifold_samples;
      const double lm = log_manifold_density(x, bi, bj, centre.s, fp.sigma_s, walk_sd);
      const double a = fp.prior_fraction;
      const double lg = std::log(a * std::exp(lf) + (1.0 - a) * std::exp(lm));
      EXPECT_NEAR(f.log_g()[i], lg, 1e-8 * std::fabs(lg)) << i;
    }
    EXPECT_GT(manifold_samples, 200);
  }
}

TEST(ArticulationFilter, ImportanceDensityAtABasisStateIsTheMeanOverItsManifolds) {
  // At a basis state b_k every sample picks one of the M manifolds from b_k
  // uniformly (section 4.1), so g = alpha f + (1 - alpha) (1/M) sum_m p_m(x),
  // for manifold and prior samples alike.
  Scene sc;
  sc.show(test::named_posture("open"), 5);
  tbb::task_arena arena(2);
  const space::ConfigurationSpace& sp = sc.space;
  FilterParams fp;
  fp.factorised = false;
  fp.particles = 300;
  ArticulationFilter f;
  f.configure(sp, sc.model, fp, &sc.like, &arena);
  const int basis = 3;
  f.reset(clamp_to_limits(sc.model, sp.to_joints(sp.basis()[basis].x)));
  const space::ConfigVector x0 = f.estimate().x;
  const space::ManifoldPoint centre = sp.nearest_manifold(x0);
  const int k = centre.s >= 0.5 ? centre.i : centre.j;
  ASSERT_TRUE(centre.s >= 1.0 - fp.basis_radius || centre.s <= fp.basis_radius);
  const std::vector<int>& from = sp.manifolds_from(k);
  ASSERT_GT(from.size(), 1u);
  ASSERT_EQ(f.step(sc.pose, 2, 0), FilterStatus::kOk);
  const space::ConfigVector f_sd = pca_sd(sp, fp.dynamics_scale), walk_sd = pca_sd(sp, fp.walk_scale);
  for (int i = 0; i < f.particles(); ++i) {
    const space::ConfigVector x = f.particle(i);
    double mean_density = 0.0;
    for (const int m : from) {
      const auto& pair = sp.manifolds()[static_cast<size_t>(m)];
      const double s_k = pair.first == k ? 1.0 : 0.0;
      mean_density += std::exp(log_manifold_density(x, sp.basis()[pair.first].x, sp.basis()[pair.second].x, s_k,
                                                    fp.sigma_s, walk_sd));
    }
    mean_density /= static_cast<double>(from.size());
    const double a = fp.prior_fraction;
    const double lg = std::log(a * std::exp(log_normal_diag(x, x0, f_sd)) + (1.0 - a) * mean_density);
    EXPECT_NEAR(f.log_g()[i], lg, 1e-8 * std::fabs(lg)) << i;
  }
}

TEST(ArticulationFilter, ManifoldSamplesFollowEqs4To6) {
  // Mid-manifold: s ~ N(s_t, sigma_s) (eq. 4), X~ = s b_i + (1 - s) b_j (eq. 5),
  // X ~ N(X~, walk^2 diag(variances)) (eq. 6), on a (1 - alpha) share of the
  // samples; the rest are the previous posterior (here the start) plus the
  // dynamics random walk.
  Scene sc;
  sc.show(test::named_posture("grasp"), 4);
  tbb::task_arena arena(2);
  const space::ConfigurationSpace& sp = sc.space;
  FilterParams fp;
  fp.factorised = false;
  fp.particles = 3000;
  ArticulationFilter f;
  f.configure(sp, sc.model, fp, &sc.like, &arena);
  f.reset(clamp_to_limits(sc.model, sp.to_joints(mid_manifold_point(sp))));
  const space::ConfigVector x0 = f.estimate().x;
  const space::ManifoldPoint centre = sp.nearest_manifold(x0);
  ASSERT_EQ(f.step(sc.pose, 7, 0), FilterStatus::kOk);
  const auto& bi = sp.basis()[centre.i].x;
  const auto& bj = sp.basis()[centre.j].x;
  std::vector<double> s_values, within;
  std::vector<std::vector<double>> walk(sp.dim()), prior(sp.dim());
  for (int i = 0; i < f.particles(); ++i) {
    const space::ConfigVector x = f.particle(i);
    const double s = f.particle_s(i);
    if (s != 0.0) {
      s_values.push_back(s);
      within.push_back(std::fabs(s - centre.s) < fp.sigma_s ? 1.0 : 0.0);
      const space::ConfigVector r = x - (s * bi + (1.0 - s) * bj);
      for (int d = 0; d < sp.dim(); ++d) walk[d].push_back(r[d] / (fp.walk_scale * std::sqrt(sp.variances()[d])));
    } else {
      for (int d = 0; d < sp.dim(); ++d)
        prior[d].push_back((x[d] - x0[d]) / (fp.dynamics_scale * std::sqrt(sp.variances()[d])));
    }
  }
  const double n = f.particles(), a = fp.prior_fraction;
  const double m = static_cast<double>(s_values.size());
  // Share of manifold samples: binomial, 5 sd.
  EXPECT_NEAR(m / n, 1.0 - a, 5.0 * std::sqrt(a * (1 - a) / n));
  const MomentStats st = moments(s_values);
  // (Measured figures: docs/tuning.md, "Figures the unit tests are checked
  // against".)
  // Mean within 5 standard errors; variance ratio within 5 sd of its sampling
  // distribution (sqrt(2 / m) ~ 0.03 for m ~ 2100).
  EXPECT_NEAR(st.mean, centre.s, 5.0 * fp.sigma_s / std::sqrt(m));
  EXPECT_NEAR(st.var / (fp.sigma_s * fp.sigma_s), 1.0, 5.0 * std::sqrt(2.0 / m));
  // Gaussian shape: P(|s - s_t| < sigma) = 0.6827.
  EXPECT_NEAR(moments(within).mean, 0.6827, 5.0 * std::sqrt(0.6827 * 0.3173 / m));
  for (int d = 0; d < sp.dim(); ++d) {
    const MomentStats w = moments(walk[d]), p = moments(prior[d]);
    EXPECT_NEAR(w.mean, 0.0, 5.0 / std::sqrt(w.n)) << "walk, axis " << d;
    EXPECT_NEAR(w.var, 1.0, 5.0 * std::sqrt(2.0 / w.n)) << "walk, axis " << d;
    EXPECT_NEAR(p.mean, 0.0, 5.0 / std::sqrt(p.n)) << "prior, axis " << d;
    EXPECT_NEAR(p.var, 1.0, 5.0 * std::sqrt(2.0 / p.n)) << "prior, axis " << d;
  }
}

TEST(ArticulationFilter, AtABasisStateSamplesPickAManifoldFromItUniformly) {
  // At b_k (section 4.1): each sample picks one of the manifolds that start at
  // b_k with equal probability and draws s around b_k's end of it. The walk is
  // made negligible so each sample's manifold can be read off its position.
  Scene sc;
  sc.show(test::named_posture("open"), 5);
  tbb::task_arena arena(2);
  const space::ConfigurationSpace& sp = sc.space;
  const int k = 0;  // the open hand
  const std::vector<int>& from_k = sp.manifolds_from(k);
  ASSERT_GE(from_k.size(), 5u);
  FilterParams fp;
  fp.factorised = false;
  fp.particles = 2000;
  fp.prior_fraction = 0.0;
  fp.walk_scale = 1e-7;
  ArticulationFilter f;
  f.configure(sp, sc.model, fp, &sc.like, &arena);
  f.reset(sp.basis()[k].joints);
  ASSERT_LT((f.estimate().x - sp.basis()[k].x).norm(), 1e-9);
  ASSERT_EQ(f.step(sc.pose, 3, 0), FilterStatus::kOk);
  std::vector<int> counts(from_k.size(), 0);
  std::vector<double> offsets;  // s - s(b_k) on the chosen manifold
  int identified = 0;
  for (int i = 0; i < f.particles(); ++i) {
    const space::ConfigVector x = f.particle(i);
    const double s = f.particle_s(i);
    double best = 1e300, second = 1e300;
    size_t best_m = 0;
    for (size_t q = 0; q < from_k.size(); ++q) {
      const double r = (x - sp.on_manifold(from_k[q], s)).norm();
      if (r < best) {
        second = best;
        best = r;
        best_m = q;
      } else {
        second = std::min(second, r);
      }
    }
    ASSERT_LT(best, 1e-4) << "sample " << i << " is on no manifold from b_k";
    if (second < 100.0 * best + 1e-3) continue;  // too close to b_k to tell the lines apart (docs/tuning.md)
    ++counts[best_m];
    ++identified;
    const double s_k = sp.manifolds()[from_k[best_m]].first == k ? 1.0 : 0.0;
    offsets.push_back(s - s_k);
  }
  ASSERT_GT(identified, 1900);  // measured: docs/tuning.md
  // Uniform choice: chi-square with |from_k| - 1 degrees of freedom below its
  // 99.9% quantile (df 26: 54.05; measured: docs/tuning.md).
  const double expect = static_cast<double>(identified) / from_k.size();
  double chi2 = 0.0;
  for (int c : counts) chi2 += (c - expect) * (c - expect) / expect;
  ASSERT_EQ(from_k.size(), 27u);
  EXPECT_LT(chi2, 54.05);
  // s around b_k's end: mean 0, sd sigma_s (5 sd of the sample sd: 8%).
  const MomentStats st = moments(offsets);
  EXPECT_NEAR(st.mean, 0.0, 5.0 * fp.sigma_s / std::sqrt(st.n));
  EXPECT_NEAR(std::sqrt(st.var), fp.sigma_s, 0.08 * fp.sigma_s);
}

TEST(ArticulationFilter, SameOutputForOneAndTwoThreadsAndForASeed) {
  Scene sc;
  const JointAngles& start = test::named_posture("open");
  const JointAngles& target = test::named_posture("grasp");
  std::vector<kernels::EdgeMaps> frames;
  for (int k = 0; k < 3; ++k) {
    JointAngles j = start;
    for (int q = 0; q < kJoints; ++q) j[q] += (k + 1) / 3.0 * (target[q] - start[q]);
    sc.show(j, 60 + k);
    frames.push_back(sc.frames.maps());
  }
  struct Run {
    std::vector<double> weights, log_like;
    std::vector<space::ConfigVector> estimates;
  };
  auto run = [&](ArticulationMethod method, bool factorised, int threads, uint64_t seed) {
    tbb::task_arena arena(threads);
    HandLikelihood like;
    like.configure(sc.model, kW, kH, LikelihoodParams{}, threads);
    FilterParams fp;
    fp.method = method;
    fp.factorised = factorised;
    fp.particles = factorised ? 60 : 600;  // enough work for the second thread to take part
    fp.seed = seed;
    ArticulationFilter f;
    f.configure(sc.space, sc.model, fp, &like, &arena);
    f.reset(start);
    Run r;
    for (int k = 0; k < 3; ++k) {
      like.prepare_frame(frames[k]);
      EXPECT_EQ(f.step(sc.pose, 10 + k, 0), FilterStatus::kOk);
      r.estimates.push_back(f.estimate().x);
    }
    r.weights = f.weights();
    r.log_like = f.log_likelihoods();
    if (factorised)
      for (int finger = 0; finger < kFingers; ++finger) {
        const auto& fs = f.finger_samples(finger);
        r.weights.insert(r.weights.end(), fs.weight.begin(), fs.weight.end());
        r.log_like.insert(r.log_like.end(), fs.log_like.begin(), fs.log_like.end());
      }
    // Whether the second thread took part depends on the scheduler (on a
    // loaded machine TBB may run every block on one thread), so it is not
    // asserted; 600 particles in blocks (five fingers) give it the chance on
    // an idle machine.
    return r;
  };
  struct Case {
    ArticulationMethod method;
    bool factorised;
  };
  for (const Case c : {Case{ArticulationMethod::kManifold, true}, Case{ArticulationMethod::kManifold, false},
                       Case{ArticulationMethod::kCondensation, false}, Case{ArticulationMethod::kRandomSearch, false}}) {
    const std::string name = std::string(method_name(c.method)) + (c.factorised ? " (factorised)" : "");
    const Run one = run(c.method, c.factorised, 1, 5), two = run(c.method, c.factorised, 2, 5),
              again = run(c.method, c.factorised, 2, 5), other = run(c.method, c.factorised, 2, 6);
    EXPECT_EQ(one.weights, two.weights) << name;
    EXPECT_EQ(one.log_like, two.log_like) << name;
    EXPECT_EQ(one.estimates, two.estimates) << name;
    EXPECT_EQ(two.log_like, again.log_like) << name;
    EXPECT_EQ(two.estimates, again.estimates) << name;
    EXPECT_NE(two.log_like, other.log_like) << name;
    EXPECT_NE(two.estimates.back(), other.estimates.back()) << name;
  }
}

TEST(ArticulationFilter, EstimateMovesTowardTheRenderedArticulation) {
  // Start open, the frame shows "grasp": six SMC steps on the same frame at
  // least halve the mean joint error, for each method with 150 samples (no
  // method can reach 0: the best point of the 9-D space plus the start's
  // residual, which reset() keeps, is off; measured: docs/tuning.md).
  Scene sc;
  const JointAngles& start = test::named_posture("open");
  const JointAngles truth = clamp_to_limits(sc.model, test::named_posture("grasp"));
  sc.show(truth, 70);
  tbb::task_arena arena(2);
  const double before = mean_abs_joint_error(start, truth);
  for (const ArticulationMethod method :
       {ArticulationMethod::kManifold, ArticulationMethod::kCondensation, ArticulationMethod::kRandomSearch}) {
    for (const bool factorised : {false, true}) {
      if (factorised && method != ArticulationMethod::kManifold) continue;
      FilterParams fp;
      fp.method = method;
      fp.factorised = factorised;
      fp.particles = factorised ? 30 : 150;
      ArticulationFilter f;
      f.configure(sc.space, sc.model, fp, &sc.like, &arena);
      f.reset(start);
      for (int k = 0; k < 6; ++k) ASSERT_EQ(f.step(sc.pose, 1 + k, 0), FilterStatus::kOk);
      EXPECT_LT(mean_abs_joint_error(f.estimate().joints, truth), 0.5 * before)
          << method_name(method) << (factorised ? " (factorised)" : "");
    }
  }
}

namespace {

// The free joints of a finger in the factorised sampler (DIP = r PIP for the
// four fingers, all four joints for the thumb).
std::vector<int> free_slots(int finger) {
  return finger == kThumb ? std::vector<int>{kFlex1, kAbd, kFlex2, kFlex3} : std::vector<int>{kFlex1, kAbd, kFlex2};
}

// A start posture off every finger segment: each finger flexed at the MCP
// with the PIP nearly straight (no point of the extended-curled, extended-
// hooked or hooked-curled segments is near it).
JointAngles off_segment_start() {
  JointAngles j{};
  for (int f = 0; f < kFingers; ++f) {
    j[joint_index(f, kFlex1)] = f == kThumb ? 25.0 : 45.0;
    j[joint_index(f, kAbd)] = f == kThumb ? 10.0 : 0.0;
    j[joint_index(f, kFlex2)] = f == kThumb ? 30.0 : 20.0;
    j[joint_index(f, kFlex3)] = f == kThumb ? 35.0 : 20.0 * 2.0 / 3.0;
  }
  return j;
}

// Squared distance of the flexion joints (abduction aside) of y from a
// finger's nearest segment, and that segment with y's parameter on it,
// recomputed from the exposed states and segments.
struct Nearest {
  int segment = -1;
  double s = 0, r2 = 1e300;
};
Nearest nearest_segment(const ArticulationFilter& f, int finger, const std::array<double, kJointsPerFinger>& y,
                        const std::vector<int>& slots, bool flexion_only) {
  Nearest best;
  const auto& st = f.finger_states(finger);
  const auto& sg = f.finger_segments(finger);
  for (size_t m = 0; m < sg.size(); ++m) {
    const auto& a = st[static_cast<size_t>(sg[m].first)];
    const auto& b = st[static_cast<size_t>(sg[m].second)];
    double dd = 0.0, pd = 0.0;
    for (const int sl : slots) {
      if (flexion_only && sl == kAbd) continue;
      const size_t u = static_cast<size_t>(sl);
      dd += (b[u] - a[u]) * (b[u] - a[u]);
      pd += (y[u] - a[u]) * (b[u] - a[u]);
    }
    const double sp = std::clamp(pd / dd, 0.0, 1.0);
    double r2 = 0.0;
    for (const int sl : slots) {
      if (flexion_only && sl == kAbd) continue;
      const size_t u = static_cast<size_t>(sl);
      const double r = y[u] - a[u] - sp * (b[u] - a[u]);
      r2 += r * r;
    }
    if (r2 < best.r2) best = {static_cast<int>(m), sp, r2};
  }
  return best;
}

}  // namespace

TEST(ArticulationFilter, FactorisedWeightsFollowEq7PerFinger) {
  // Per finger, from the exposed samples: f = N(y_t, Q) times the anatomical
  // and segment terms, g = alpha N(y_t, Q) + (1 - alpha) p_m, p_m the
  // density of eqs. 4-6 with s integrated out on the nearest segment
  // (N(a + s_t d, W + sigma_s^2 d d^T)), or at a state the mean over the
  // segments from it; weights ∝ L f / g normalised over the finger's
  // samples, DIP = r PIP, and the estimate their weighted mean. The start
  // is off every segment, and the open hand is at a state.
  for (const bool at_state : {false, true}) {
    Scene sc;
    sc.show(test::named_posture("grasp"), 8);
    tbb::task_arena arena(2);
    FilterParams fp;
    fp.particles = 200;
    ArticulationFilter f;
    f.configure(sc.space, sc.model, fp, &sc.like, &arena);
    JointAngles start = clamp_to_limits(sc.model, off_segment_start());
    if (at_state)
      for (int finger = 0; finger < kFingers; ++finger)
        for (int sl = 0; sl < kJointsPerFinger; ++sl)
          start[joint_index(finger, sl)] = f.finger_states(finger)[0][static_cast<size_t>(sl)];
    f.reset(start);
    ASSERT_EQ(f.step(sc.pose, 3, 0), FilterStatus::kOk);
    ASSERT_EQ(f.samples_per_step(), kFingers * fp.particles * fp.sweeps);
    for (int finger = 0; finger < kFingers; ++finger) {
      const auto& fs = f.finger_samples(finger);
      ASSERT_EQ(fs.weight.size(), static_cast<size_t>(fp.particles));
      const std::vector<int> slots = free_slots(finger);
      const int k = static_cast<int>(slots.size());
      std::array<double, kJointsPerFinger> y_arr{};
      space::ConfigVector y_t(k), q(k), w(k);
      for (int u = 0; u < k; ++u) {
        const int sl = slots[static_cast<size_t>(u)];
        y_t[u] = start[joint_index(finger, sl)];
        y_arr[static_cast<size_t>(sl)] = y_t[u];
        q[u] = sl == kAbd ? fp.finger_dynamics_abd_deg : fp.finger_dynamics_deg;
        w[u] = sl == kAbd ? fp.finger_walk_abd_deg : fp.finger_walk_deg;
      }
      // The proposal's segments: the nearest, or every one from the state.
      const Nearest near = nearest_segment(f, finger, y_arr, slots, false);
      const auto& st = f.finger_states(finger);
      const auto& sg = f.finger_segments(finger);
      int state = -1;
      if (near.s <= fp.basis_radius) state = sg[static_cast<size_t>(near.segment)].first;
      if (near.s >= 1.0 - fp.basis_radius) state = sg[static_cast<size_t>(near.segment)].second;
      EXPECT_EQ(state >= 0, at_state) << finger;
      struct Component {
        space::ConfigVector mean;
        Eigen::MatrixXd cov;
      };
      std::vector<Component> parts;
      for (size_t m = 0; m < sg.size(); ++m) {
        if (state >= 0 ? (sg[m].first != state && sg[m].second != state) : static_cast<int>(m) != near.segment) continue;
        space::ConfigVector a(k), dir(k);
        for (int u = 0; u < k; ++u) {
          const size_t sl = static_cast<size_t>(slots[static_cast<size_t>(u)]);
          a[u] = st[static_cast<size_t>(sg[m].first)][sl];
          dir[u] = st[static_cast<size_t>(sg[m].second)][sl] - a[u];
        }
        const double s_c = state < 0 ? near.s : (sg[m].first == state ? 0.0 : 1.0);
        Eigen::MatrixXd cov = Eigen::MatrixXd(w.array().square().matrix().asDiagonal());
        cov += fp.finger_sigma_s * fp.finger_sigma_s * Eigen::VectorXd(dir) * Eigen::VectorXd(dir).transpose();
        parts.push_back({a + s_c * dir, cov});
      }
      ASSERT_FALSE(parts.empty());
      if (at_state && finger != kThumb) {
        EXPECT_EQ(parts.size(), 2u) << finger;  // to curled and to hooked
      }
      std::vector<double> lw(fs.weight.size());
      double mx = -std::numeric_limits<double>::infinity();
      for (size_t i = 0; i < fs.weight.size(); ++i) {
        const auto& y = fs.joints[i];
        if (finger != kThumb) {
          EXPECT_NEAR(y[kFlex3], fp.dip_pip_ratio * y[kFlex2], 1e-9);
        }
        space::ConfigVector v(k);
        for (int u = 0; u < k; ++u) v[u] = y[static_cast<size_t>(slots[static_cast<size_t>(u)])];
        const double l_dyn = log_normal_diag(v, y_t, q);
        double l_prior = -0.5 * nearest_segment(f, finger, y, slots, true).r2 / (fp.finger_tube_deg * fp.finger_tube_deg);
        if (finger != kThumb) {
          const double cs = std::max(0.0, std::cos(y[kFlex1] * kRadPerDeg));
          const double sigma = fp.abduction_sigma_min_deg + fp.abduction_sigma_range_deg * cs * cs;
          l_prior += -0.5 * (y[kAbd] / sigma) * (y[kAbd] / sigma) - std::log(sigma);
          const double h = std::min(0.0, y[kFlex1]) / fp.hyperextension_sigma_deg;
          l_prior += -0.5 * h * h;
        }
        EXPECT_NEAR(fs.log_f[i], l_dyn + l_prior, 1e-9 * (1.0 + std::fabs(l_dyn + l_prior))) << finger << " " << i;
        double pm = 0.0;
        for (const auto& c : parts) pm += std::exp(log_normal_full(v, c.mean, c.cov)) / static_cast<double>(parts.size());
        const double a = fp.finger_prior_fraction;
        const double lg = std::log(a * std::exp(l_dyn) + (1.0 - a) * pm);
        EXPECT_NEAR(fs.log_g[i], lg, 1e-8 * (1.0 + std::fabs(lg))) << finger << " " << i;
        lw[i] = fs.log_like[i] + fs.log_f[i] - fs.log_g[i];
        mx = std::max(mx, lw[i]);
      }
      double sum = 0.0;
      for (const double l : lw) sum += std::exp(l - mx);
      std::array<double, kJointsPerFinger> mean{};
      for (size_t i = 0; i < lw.size(); ++i) {
        const double wi = std::exp(lw[i] - mx) / sum;
        EXPECT_NEAR(fs.weight[i], wi, 1e-12 + 1e-9 * wi) << finger << " " << i;
        for (int sl = 0; sl < kJointsPerFinger; ++sl)
          mean[static_cast<size_t>(sl)] += wi * fs.joints[i][static_cast<size_t>(sl)];
      }
      for (int sl = 0; sl < kJointsPerFinger; ++sl)
        EXPECT_NEAR(f.estimate().joints[joint_index(finger, sl)], mean[static_cast<size_t>(sl)], 1e-9)
            << finger << " " << sl;
    }
  }
}

TEST(ArticulationFilter, FactorisedWeightsWithAFlatLikelihoodRecoverTheTrackingPrior) {
  // Known answer of eq. 7: with a likelihood that says nothing (tempered
  // flat), pi = f / g, and the weighted samples represent f whatever g drew
  // them from. f is here N(y_t, Q) alone (the anatomical and segment terms
  // off), so the
  // weighted mean of every finger's free joints is y_t, although 80% of the
  // samples were drawn around the segment, away from y_t: their plain mean
  // is pulled toward it (which the check also asserts, so that a g that
  // ignored the manifold part would fail here too).
  Scene sc;
  sc.show(test::named_posture("open"), 9);
  LikelihoodParams lp;
  lp.temperature = 1e12;
  HandLikelihood flat;
  flat.configure(sc.model, kW, kH, lp, 2);
  flat.prepare_frame(sc.frames.maps());
  tbb::task_arena arena(2);
  FilterParams fp;
  fp.particles = 6000;
  fp.sweeps = 1;
  fp.finger_prior_fraction = 0.2;
  fp.finger_dynamics_deg = 6.0;
  fp.finger_dynamics_abd_deg = 3.0;
  fp.abduction_sigma_range_deg = 0.0;
  fp.hyperextension_sigma_deg = 0.0;
  fp.finger_tube_deg = 0.0;
  ArticulationFilter f;
  f.configure(sc.space, sc.model, fp, &flat, &arena);
  const JointAngles start = clamp_to_limits(sc.model, off_segment_start());
  f.reset(start);
  ASSERT_EQ(f.step(sc.pose, 4, 0), FilterStatus::kOk);
  for (int finger = 0; finger < kFingers; ++finger) {
    const auto& fs = f.finger_samples(finger);
    double sum2 = 0.0;
    for (const double w : fs.weight) sum2 += w * w;
    const double ess = 1.0 / sum2;
    for (const int sl : free_slots(finger)) {
      double weighted = 0.0, plain = 0.0;
      for (size_t i = 0; i < fs.weight.size(); ++i) {
        weighted += fs.weight[i] * fs.joints[i][static_cast<size_t>(sl)];
        plain += fs.joints[i][static_cast<size_t>(sl)] / static_cast<double>(fs.weight.size());
      }
      const double truth = start[joint_index(finger, sl)];
      const double q = sl == kAbd ? fp.finger_dynamics_abd_deg : fp.finger_dynamics_deg;
      // Monte Carlo error of a self-normalised estimate with this ESS.
      const double tolerance = 5.0 * q / std::sqrt(ess);
      EXPECT_NEAR(weighted, truth, tolerance) << "finger " << finger << " joint " << sl;
      if (sl == kFlex2 && finger != kThumb) {
        EXPECT_GT(std::fabs(plain - truth), 3.0 * tolerance) << finger;  // the segments pull the PIP up
      }
    }
  }
}

TEST(ArticulationFilter, ResetAndRefinedKeepJointsOutsideTheSpace) {
  Scene sc;
  tbb::task_arena arena(1);
  ArticulationFilter f;
  f.configure(sc.space, sc.model, FilterParams{}, &sc.like, &arena);
  // A posture the 9-D PCA does not hold exactly: the residual keeps it.
  JointAngles j = test::named_posture("pinch");
  j[joint_index(kIndex, kAbd)] = 12.0;
  f.reset(j);
  EXPECT_EQ(f.estimate().x, sc.space.from_joints(j));
  for (int i = 0; i < f.particles(); ++i) EXPECT_EQ(f.particle(i), f.estimate().x);
  const JointAngles back = f.joints_of(f.estimate().x);
  for (int k = 0; k < kJoints; ++k) EXPECT_NEAR(back[k], j[k], 1e-9) << k;
  EXPECT_GT(mean_abs_joint_error(sc.space.to_joints(f.estimate().x), j), 0.1);  // it is outside the space
  // set_refined: the estimate becomes the joints (clamped), the proposal centre their projection.
  JointAngles r = test::named_posture("hook");
  r[joint_index(kMiddle, kFlex2)] = 150.0;  // beyond the limit
  f.set_refined(r);
  EXPECT_EQ(f.estimate().joints, clamp_to_limits(sc.model, r));
  EXPECT_EQ(f.estimate().x, sc.space.from_joints(r));
  EXPECT_EQ(f.joints_of(f.estimate().x), clamp_to_limits(sc.model, r));
}

TEST(FilterJointRefiner, RefinesPerturbedFingersAndIgnoresTheThreadCount) {
  Scene sc;
  const JointAngles truth = clamp_to_limits(sc.model, test::named_posture("grasp"));
  sc.show(truth, 80);
  JointAngles start = truth;
  // Finger joints the image pins down (the thumb's are weakly observed from
  // the front and not perturbed).
  const int perturbed[] = {joint_index(kIndex, kFlex2), joint_index(kMiddle, kFlex1), joint_index(kRing, kFlex2),
                           joint_index(kLittle, kAbd)};
  // The flexions are off by more than the pattern search alone moves a joint
  // (3 + 1.5 + 0.75 deg): the start postures bring them back. No start
  // changes the abduction, so its offset stays within the search's reach.
  const double offsets[] = {25.0, -20.0, -20.0, 5.0};
  for (int q = 0; q < 4; ++q) start[perturbed[q]] += offsets[q];
  start = clamp_to_limits(sc.model, start);
  JointRefiner seq, par;
  tbb::task_arena arena(2);
  seq.configure(sc.model, &sc.like, nullptr, JointRefineParams{});
  par.configure(sc.model, &sc.like, &arena, JointRefineParams{});
  JointAngles a = start, b = start;
  const int evals = seq.refine(sc.pose, a, nullptr, true, 0);
  par.refine(sc.pose, b, nullptr, true, 0);
  EXPECT_EQ(a, b);
  EXPECT_GT(evals, 0);
  const double before = mean_abs_joint_error(start, truth), after = mean_abs_joint_error(a, truth);
  std::printf("joint error %.2f -> %.2f deg mean, %d likelihood evaluations\n", before, after, evals);
  // The error at least halves and the perturbed joints come back within
  // 4 deg (measured: docs/tuning.md).
  EXPECT_LT(after, 0.5 * before);
  for (int q = 0; q < 4; ++q) EXPECT_NEAR(a[perturbed[q]], truth[perturbed[q]], 4.0) << "joint " << perturbed[q];
  EXPECT_GT(sc.like.evaluate(sc.pose, a, 0).total, sc.like.evaluate(sc.pose, start, 0).total);
  for (int k = 0; k < kJoints; ++k) {
    const auto& lim = sc.model.fingers[k / kJointsPerFinger].limits[k % kJointsPerFinger];
    EXPECT_GE(a[k], lim.lo);
    EXPECT_LE(a[k], lim.hi);
  }
}

TEST(FilterJointRefiner, ABatchOfTwoRefinementsGivesWhatEachGivesAlone) {
  // refine_batch runs both tilt branches' refinements in one parallel loop
  // (the tracker's first pass); each must come out as refine() alone gives it.
  Scene sc;
  const JointAngles truth = clamp_to_limits(sc.model, test::named_posture("grasp"));
  sc.show(truth, 82);
  JointAngles start_a = truth, start_b = truth;
  start_a[joint_index(kIndex, kFlex2)] += 20.0;
  start_b[joint_index(kRing, kFlex1)] -= 15.0;
  start_b[joint_index(kThumb, kAbd)] += 8.0;
  start_a = clamp_to_limits(sc.model, start_a);
  start_b = clamp_to_limits(sc.model, start_b);
  Pose other = sc.pose;
  other.tx += 4.0;
  other.s *= 1.02;
  const JointAngles previous = truth;
  tbb::task_arena arena(2);
  for (tbb::task_arena* a : {static_cast<tbb::task_arena*>(nullptr), &arena}) {
    JointRefiner refiner;
    refiner.configure(sc.model, &sc.like, a, JointRefineParams{});
    JointAngles alone_a = start_a, alone_b = start_b;
    const int evals_a = refiner.refine(sc.pose, alone_a, &previous, true, 0, 3);
    const int evals_b = refiner.refine(other, alone_b, &previous, true, 0, 1);
    JointAngles batch_a = start_a, batch_b = start_b;
    const std::array<RefineJob, 2> jobs = {RefineJob{&sc.pose, &batch_a, true, 0, 3},
                                           RefineJob{&other, &batch_b, true, 0, 1}};
    const int evals = refiner.refine_batch(jobs, &previous);
    EXPECT_EQ(batch_a, alone_a) << (a ? "2 threads" : "sequential");
    EXPECT_EQ(batch_b, alone_b) << (a ? "2 threads" : "sequential");
    EXPECT_EQ(evals, evals_a + evals_b);
    EXPECT_NE(alone_a, start_a);  // both refinements did move
    EXPECT_NE(alone_b, start_b);
    // A batch of one job is refine() itself, also for the fine steps alone.
    JointAngles fine_alone = start_b, fine_batch = start_b;
    refiner.refine(other, fine_alone, nullptr, false, 2);
    const RefineJob fine{&other, &fine_batch, false, 2, 0};
    refiner.refine_batch(std::span<const RefineJob>(&fine, 1), nullptr);
    EXPECT_EQ(fine_batch, fine_alone);
  }
}

TEST(FilterJointRefiner, SearchingFromTheBestThreeStartsFindsAHookTheBestStartMisses) {
  // docs/tuning.md, "the three best starts refined": a ring finger half way
  // into a hook (MCP 5, PIP 60, DIP 40) estimated as an MCP flexion of about
  // the same projected length. Every start is scored before any search; the
  // hooked one only wins after the search has moved its PIP.
  Scene sc;
  JointAngles truth = clamp_to_limits(sc.model, test::named_posture("open"));
  truth[joint_index(kRing, kFlex1)] = 5.0;
  truth[joint_index(kRing, kFlex2)] = 60.0;
  truth[joint_index(kRing, kFlex3)] = 40.0;
  sc.show(truth, 81);
  JointAngles start = truth;
  start[joint_index(kRing, kFlex1)] = 30.0;
  start[joint_index(kRing, kFlex2)] = 42.0;
  start[joint_index(kRing, kFlex3)] = 28.0;
  auto ring_error = [&](const JointAngles& j) {
    double e = 0.0;
    for (const int s : {kFlex1, kFlex2, kFlex3}) e += std::fabs(j[joint_index(kRing, s)] - truth[joint_index(kRing, s)]);
    return e / 3.0;
  };
  auto refined = [&](int starts) {
    JointRefineParams params;
    params.refined_starts = starts;
    JointRefiner refiner;
    refiner.configure(sc.model, &sc.like, nullptr, params);
    JointAngles j = start;
    refiner.refine(sc.pose, j, nullptr, true, 0);
    return j;
  };
  const JointAngles one = refined(1), three = refined(3);
  std::printf("ring finger error: start %.1f, 1 start searched %.1f (%.0f %.0f %.0f), 3 starts searched %.1f (%.0f %.0f %.0f) deg\n",
              ring_error(start), ring_error(one), one[joint_index(kRing, kFlex1)], one[joint_index(kRing, kFlex2)],
              one[joint_index(kRing, kFlex3)], ring_error(three), three[joint_index(kRing, kFlex1)],
              three[joint_index(kRing, kFlex2)], three[joint_index(kRing, kFlex3)]);
  // One start searched ends at the hooked start posture, three find the
  // truth (measured: docs/tuning.md).
  EXPECT_GT(ring_error(one), 10.0);
  EXPECT_LT(ring_error(three), 7.0);
  EXPECT_GT(sc.like.evaluate(sc.pose, three, 0).total, sc.like.evaluate(sc.pose, one, 0).total);
}
