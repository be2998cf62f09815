// SIMD version of the edge search (see edge_search.hpp for the formula and
// the exactness statement). Highway dynamic dispatch: compiled for every
// target Highway supports on this architecture, the best one chosen at run time.
#undef HWY_TARGET_INCLUDE
#define HWY_TARGET_INCLUDE "kernels/likelihood/edge_search_simd.cpp"
#include <hwy/foreach_target.h>  // IWYU pragma: keep

#include <hwy/contrib/math/math-inl.h>
#include <hwy/highway.h>

#include "kernels/likelihood/edge_search.hpp"

HWY_BEFORE_NAMESPACE();
namespace handcap::kernels {
namespace HWY_NAMESPACE {
namespace hn = hwy::HWY_NAMESPACE;

// Accumulates S = sum_d w_d e(p + d n) for one vector of points starting at i.
template <class DF, class DI>
HWY_INLINE hn::Vec<DF> SumsAt(DF df, DI di, const PaddedEdgeMap& map, const EdgeSearchPoints& points,
                              const float* HWY_RESTRICT tap_weights, int half_length, int i) {
  const auto px = hn::LoadU(di, points.x.data() + i);
  const auto py = hn::LoadU(di, points.y.data() + i);
  const auto nx = hn::LoadU(di, points.nx.data() + i);
  const auto ny = hn::LoadU(di, points.ny.data() + i);
  const auto half = hn::Set(di, kFixedOne / 2);
  const auto pad = hn::Set(di, map.pad);
  const auto stride = hn::Set(di, map.stride);
  auto acc = hn::Zero(df);
  for (int d = -half_length; d <= half_length; ++d) {
    const auto vd = hn::Set(di, d);
    const auto xi = hn::ShiftRight<kFixedShift>(hn::Add(hn::Add(px, hn::Mul(vd, nx)), half));
    const auto yi = hn::ShiftRight<kFixedShift>(hn::Add(hn::Add(py, hn::Mul(vd, ny)), half));
    const auto index = hn::Add(hn::Mul(hn::Add(yi, pad), stride), hn::Add(xi, pad));
    const auto e = hn::GatherIndex(df, map.data, index);
    // Separate multiply and add: identical rounding to the scalar reference.
    acc = hn::Add(acc, hn::Mul(hn::Set(df, tap_weights[d + half_length]), e));
  }
  return acc;
}

void SearchSums(const PaddedEdgeMap& map, const EdgeSearchPoints& points, const float* HWY_RESTRICT tap_weights,
                int half_length, float* HWY_RESTRICT sums) {
  const hn::CappedTag<float, kEdgeSearchLanePadding> df;
  const hn::RebindToSigned<decltype(df)> di;
  const int lanes = static_cast<int>(hn::Lanes(df));
  const int n = points.padded_count();
  for (int i = 0; i < n; i += lanes) hn::StoreU(SumsAt(df, di, map, points, tap_weights, half_length, i), df, sums + i);
}

float LogLikelihood(const PaddedEdgeMap& map, const EdgeSearchPoints& points, const float* HWY_RESTRICT tap_weights,
                    int half_length, float clutter_gain, float* HWY_RESTRICT per_point) {
  const hn::CappedTag<float, kEdgeSearchLanePadding> df;
  const hn::RebindToSigned<decltype(df)> di;
  const int lanes = static_cast<int>(hn::Lanes(df));
  const int n = points.padded_count();
  const auto one = hn::Set(df, 1.0f);
  const auto gain = hn::Set(df, clutter_gain);
  auto total = hn::Zero(df);
  for (int i = 0; i < n; i += lanes) {
    const auto acc = SumsAt(df, di, map, points, tap_weights, half_length, i);
    const auto lp = hn::Mul(hn::LoadU(df, points.visible.data() + i), hn::Log(df, hn::Add(one, hn::Mul(gain, acc))));
    if (per_point) hn::StoreU(lp, df, per_point + i);
    total = hn::Add(total, lp);
  }
  return hn::GetLane(hn::SumOfLanes(df, total));
}

}  // namespace HWY_NAMESPACE
}  // namespace handcap::kernels
HWY_AFTER_NAMESPACE();

#if HWY_ONCE
namespace handcap::kernels {
HWY_EXPORT(SearchSums);
HWY_EXPORT(LogLikelihood);

void edge_search_sums(const PaddedEdgeMap& map, const EdgeSearchPoints& points, const float* tap_weights,
                      int half_length, float* sums) noexcept {
  HWY_DYNAMIC_DISPATCH(SearchSums)(map, points, tap_weights, half_length, sums);
}

float edge_log_likelihood(const PaddedEdgeMap& map, const EdgeSearchPoints& points, const float* tap_weights,
                          int half_length, float clutter_gain, float* per_point) noexcept {
  return HWY_DYNAMIC_DISPATCH(LogLikelihood)(map, points, tap_weights, half_length, clutter_gain, per_point);
}
}  // namespace handcap::kernels
#endif
