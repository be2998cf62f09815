// Edge-search kernel of the articulation likelihood (kernels/likelihood,
// paper eq. 8's edge factor): the SIMD version against the scalar reference
// on random inputs, the scalar reference against the formula written out
// independently in double precision, and hidden points contributing nothing.
#include <cmath>
#include <cstdint>
#include <vector>

#include <gtest/gtest.h>

#include "kernels/likelihood/edge_search.hpp"
#include "kernels/random/counter_rng.hpp"

using namespace handcap::kernels;

namespace {

struct RandomScene {
  PaddedEdgeMapBuffer map;
  EdgeSearchPoints points;
  int width = 0, height = 0;
};

// A map of `density` edge pixels (soft strengths in [0, 1] when `soft`) and
// `count` points anywhere in the image, right up to its border (so taps reach
// into the zero padding), with random unit normals and ~30% hidden points.
void make_scene(RandomScene& s, CounterRng& rng, int width, int height, int half_length, int count, double density,
                bool soft) {
  s.width = width;
  s.height = height;
  s.map.allocate(width, height, half_length + 2);
  for (int y = 0; y < height; ++y)
    for (int x = 0; x < width; ++x)
      s.map.row(y)[x] = rng.uniform() < density ? (soft ? static_cast<float>(rng.uniform()) : 1.f) : 0.f;
  s.points.reserve(count);
  s.points.count = count;
  for (int i = 0; i < count; ++i) {
    const double a = 2.0 * M_PI * rng.uniform();
    s.points.x[i] = static_cast<int32_t>(std::lround(rng.uniform() * (width - 1) * kFixedOne));
    s.points.y[i] = static_cast<int32_t>(std::lround(rng.uniform() * (height - 1) * kFixedOne));
    s.points.nx[i] = static_cast<int32_t>(std::lround(std::cos(a) * kFixedOne));
    s.points.ny[i] = static_cast<int32_t>(std::lround(std::sin(a) * kFixedOne));
    s.points.visible[i] = rng.uniform() < 0.3 ? 0.f : 1.f;
  }
  s.points.finish();
}

std::vector<float> taps_for(const EdgeSearchParams& p) {
  std::vector<float> taps(2 * kEdgeSearchMaxHalfLength + 1, 0.f);
  edge_search_tap_weights(p, taps.data());
  return taps;
}

// The kernel's formula written out in double precision from the header's text:
// p_k = 1 + C sum_d w_d e(round(x_k + d n_k)), w_d = exp(-d^2 / (2 sigma^2)).
double reference_log_p(const RandomScene& s, int i, const EdgeSearchParams& p) {
  double sum = 0.0;
  for (int d = -p.half_length; d <= p.half_length; ++d) {
    const double x = (s.points.x[i] + static_cast<double>(d) * s.points.nx[i]) / kFixedOne;
    const double y = (s.points.y[i] + static_cast<double>(d) * s.points.ny[i]) / kFixedOne;
    const int xi = static_cast<int>(std::floor(x + 0.5)), yi = static_cast<int>(std::floor(y + 0.5));
    double e = 0.0;
    if (xi >= 0 && yi >= 0 && xi < s.width && yi < s.height)
      e = s.map.view().data[static_cast<size_t>(yi + s.map.view().pad) * s.map.view().stride + xi + s.map.view().pad];
    sum += std::exp(-(d * d) / (2.0 * p.sigma_e * p.sigma_e)) * e;
  }
  return s.points.visible[i] * std::log(1.0 + p.clutter_gain * sum);
}

}  // namespace

TEST(EdgeSearchKernel, SimdSumsBitIdenticalToScalarAndLogWithinStatedTolerance) {
  CounterRng rng(2024);
  int cases = 0;
  for (const int half_length : {1, 4, 10, 17, kEdgeSearchMaxHalfLength})
    for (const int count : {1, 15, 16, 17, 100, 163})
      for (const bool soft : {false, true}) {
        RandomScene s;
        make_scene(s, rng, 97, 61, half_length, count, 0.08, soft);
        EdgeSearchParams p{half_length, 0.5f + 3.0f * static_cast<float>(rng.uniform()), 20.0f};
        const std::vector<float> taps = taps_for(p);
        const int n = s.points.padded_count();
        std::vector<float> sums_simd(n, -1.f), sums_ref(n, -2.f), pp_simd(n, -1.f), pp_ref(n, -2.f);
        edge_search_sums(s.map.view(), s.points, taps.data(), half_length, sums_simd.data());
        edge_search_sums_scalar(s.map.view(), s.points, taps.data(), half_length, sums_ref.data());
        for (int i = 0; i < n; ++i) ASSERT_EQ(sums_simd[i], sums_ref[i]) << "L " << half_length << " point " << i;

        const float total_simd =
            edge_log_likelihood(s.map.view(), s.points, taps.data(), half_length, p.clutter_gain, pp_simd.data());
        const float total_ref = edge_log_likelihood_scalar(s.map.view(), s.points, taps.data(), half_length,
                                                           p.clutter_gain, pp_ref.data());
        double abs_sum = 0.0;
        for (int i = 0; i < n; ++i) {
          // Highway's Log: a few ulp (header: ~4 ulp); 1e-6 relative plus a tiny absolute floor.
          EXPECT_NEAR(pp_simd[i], pp_ref[i], 1e-6 * std::fabs(pp_ref[i]) + 1e-7) << "point " << i;
          if (s.points.visible[i] == 0.f) {
            EXPECT_EQ(pp_simd[i], 0.f);
            EXPECT_EQ(pp_ref[i], 0.f);
          }
          abs_sum += std::fabs(pp_ref[i]);
        }
        // Totals: another reduction order, ~1e-6 relative (of the sum of magnitudes).
        EXPECT_NEAR(total_simd, total_ref, 2e-6 * abs_sum + 1e-6);
        // The per-point output is optional and does not change the total.
        EXPECT_EQ(edge_log_likelihood(s.map.view(), s.points, taps.data(), half_length, p.clutter_gain, nullptr),
                  total_simd);
        ++cases;
      }
  EXPECT_EQ(cases, 60);
}

TEST(EdgeSearchKernel, ScalarReferenceMatchesTheFormula) {
  CounterRng rng(77);
  for (const int half_length : {3, 10, 25}) {
    RandomScene s;
    make_scene(s, rng, 80, 50, half_length, 120, 0.1, true);
    const EdgeSearchParams p{half_length, 2.0f, 20.0f};
    const std::vector<float> taps = taps_for(p);
    for (int d = -half_length; d <= half_length; ++d)
      EXPECT_NEAR(taps[d + half_length], std::exp(-(d * d) / 8.0), 1e-7);
    std::vector<float> pp(s.points.padded_count());
    const float total =
        edge_log_likelihood_scalar(s.map.view(), s.points, taps.data(), half_length, p.clutter_gain, pp.data());
    double ref_total = 0.0;
    for (int i = 0; i < s.points.padded_count(); ++i) {
      const double ref = reference_log_p(s, i, p);
      EXPECT_NEAR(pp[i], ref, 1e-5 * std::fabs(ref) + 1e-6) << "point " << i;
      ref_total += ref;
    }
    EXPECT_NEAR(total, ref_total, 1e-5 * std::fabs(ref_total));
  }
}

TEST(EdgeSearchKernel, SingleEdgeGivesGaussianInItsDistanceAlongTheNormal) {
  // One vertical edge column, one point with a horizontal normal at distance
  // d from it: log(1 + C exp(-d^2 / (2 sigma^2))), and nothing beyond L.
  const int L = 10;
  const EdgeSearchParams p{L, 2.0f, 20.0f};
  const std::vector<float> taps = taps_for(p);
  PaddedEdgeMapBuffer map;
  map.allocate(64, 32, L + 2);
  for (int y = 0; y < 32; ++y) map.row(y)[30] = 1.f;
  EdgeSearchPoints pts;
  pts.reserve(2 * L + 5);
  pts.count = 2 * L + 5;
  for (int i = 0; i < pts.count; ++i) {
    const int d = i - (L + 2);  // -12 .. 12
    pts.x[i] = (30 + d) * kFixedOne;
    pts.y[i] = 16 * kFixedOne;
    pts.nx[i] = kFixedOne;
    pts.ny[i] = 0;
    pts.visible[i] = 1.f;
  }
  pts.finish();
  std::vector<float> pp(pts.padded_count());
  edge_log_likelihood(map.view(), pts, taps.data(), L, p.clutter_gain, pp.data());
  for (int i = 0; i < pts.count; ++i) {
    const int d = i - (L + 2);
    const double expect = std::abs(d) > L ? 0.0 : std::log(1.0 + 20.0 * std::exp(-d * d / 8.0));
    EXPECT_NEAR(pp[i], expect, 1e-5) << "distance " << d;
  }
}

TEST(EdgeSearchKernel, HiddenPointsContributeNothing) {
  // Hiding points gives the same total as dropping them, whatever lies under them.
  CounterRng rng(5);
  RandomScene s;
  make_scene(s, rng, 120, 90, 10, 90, 0.1, false);
  const EdgeSearchParams p;
  const std::vector<float> taps = taps_for(p);
  EdgeSearchPoints visible_only;
  visible_only.reserve(s.points.count);
  for (int i = 0; i < s.points.count; ++i) {
    if (s.points.visible[i] == 0.f) continue;
    const int k = visible_only.count++;
    visible_only.x[k] = s.points.x[i];
    visible_only.y[k] = s.points.y[i];
    visible_only.nx[k] = s.points.nx[i];
    visible_only.ny[k] = s.points.ny[i];
    visible_only.visible[k] = 1.f;
  }
  visible_only.finish();
  ASSERT_LT(visible_only.count, s.points.count);
  ASSERT_GT(visible_only.count, 0);
  const double a = edge_log_likelihood_scalar(s.map.view(), s.points, taps.data(), p.half_length, p.clutter_gain, nullptr);
  const double b =
      edge_log_likelihood_scalar(s.map.view(), visible_only, taps.data(), p.half_length, p.clutter_gain, nullptr);
  EXPECT_NEAR(a, b, 1e-5 * std::fabs(b));
  EXPECT_GT(b, 0.0);
  // Filling the whole map with edges changes the visible points' terms only.
  for (int y = 0; y < s.height; ++y)
    for (int x = 0; x < s.width; ++x) s.map.row(y)[x] = 1.f;
  std::vector<float> pp(s.points.padded_count());
  edge_log_likelihood(s.map.view(), s.points, taps.data(), p.half_length, p.clutter_gain, pp.data());
  for (int i = 0; i < s.points.padded_count(); ++i) {
    if (s.points.visible[i] == 0.f) EXPECT_EQ(pp[i], 0.f) << i;
    else EXPECT_GT(pp[i], 0.f) << i;
  }
}
