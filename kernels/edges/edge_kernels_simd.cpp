// SIMD versions of the edge-stage kernels (formulas and exactness in
// edge_kernels.hpp). Highway dynamic dispatch: compiled for every target of the
// architecture, the best one chosen at run time. Every kernel is integer (the
// distance is the correctly rounded sqrt of an exact integer), so each result
// is bit-identical to its scalar reference. Vector loops over padded scratch
// rows may run past the row's end into the slack; writes to the caller's
// planes are full vectors only while they stay inside the box, the remainder
// is finished by the same formula in scalar code.
#undef HWY_TARGET_INCLUDE
#define HWY_TARGET_INCLUDE "kernels/edges/edge_kernels_simd.cpp"
#include <hwy/foreach_target.h>  // IWYU pragma: keep

#include <hwy/highway.h>

#include <algorithm>
#include <cmath>
#include <cstdlib>
#include <cstring>

#include "kernels/edges/canny_detail.hpp"
#include "kernels/edges/edge_kernels.hpp"

HWY_BEFORE_NAMESPACE();
namespace handcap::kernels {
namespace HWY_NAMESPACE {
namespace hn = hwy::HWY_NAMESPACE;

constexpr int P = EdgeScratch::kPad;

// --- silhouette ---------------------------------------------------------------

// mask[i] = |row[i] - background| > threshold for i < width; mask beyond stays 0.
HWY_INLINE void ForegroundRow(const uint8_t* HWY_RESTRICT row, int width, uint8_t background, uint8_t threshold,
                              uint8_t* HWY_RESTRICT mask) {
  const hn::ScalableTag<uint8_t> d;
  const int N = static_cast<int>(hn::Lanes(d));
  const auto bg = hn::Set(d, background);
  const auto thr = hn::Set(d, threshold);
  const auto one = hn::Set(d, 1);
  const auto zero = hn::Zero(d);
  int i = 0;
  for (; i + N <= width; i += N) {
    const auto v = hn::LoadU(d, row + i);
    const auto diff = hn::Or(hn::SaturatedSub(v, bg), hn::SaturatedSub(bg, v));
    // diff > thr  <=>  diff -sat thr != 0 (unsigned compare without a signed trick)
    const auto fg = hn::Ne(hn::SaturatedSub(diff, thr), zero);
    hn::StoreU(hn::IfThenElseZero(fg, one), d, mask + i);
  }
  for (; i < width; ++i)
    mask[i] = std::abs(static_cast<int>(row[i]) - static_cast<int>(background)) > static_cast<int>(threshold) ? 1 : 0;
}

SilhouetteResult SilhouetteImpl(const uint8_t* image, std::ptrdiff_t image_stride, int width, int height,
                                uint8_t background, uint8_t threshold, uint8_t* silhouette,
                                std::ptrdiff_t silhouette_stride, EdgeScratch& scratch) {
  const hn::ScalableTag<uint8_t> d;
  const int N = static_cast<int>(hn::Lanes(d));
  const auto row_bytes = static_cast<std::size_t>(scratch.row_stride);
  // Mask rows are zero outside [0, width): pixels beyond the frame are background.
  for (int k = 0; k < 3; ++k) std::memset(scratch.row_u8[k].data(), 0, row_bytes);
  uint8_t* prev = scratch.row_u8[0].data() + P;
  uint8_t* cur = scratch.row_u8[1].data() + P;
  uint8_t* next = scratch.row_u8[2].data() + P;
  uint8_t* vsum = scratch.row_u8[4].data() + P;
  uint8_t* out = scratch.row_u8[5].data() + P;
  uint8_t* columns = scratch.row_u8[6].data() + P;  // OR of the silhouette rows
  std::memset(scratch.row_u8[6].data(), 0, row_bytes);

  SilhouetteResult result;
  if (height > 0) ForegroundRow(image, width, background, threshold, cur);
  const auto four = hn::Set(d, 4);
  for (int y = 0; y < height; ++y) {
    if (y + 1 < height)
      ForegroundRow(image + static_cast<std::ptrdiff_t>(y + 1) * image_stride, width, background, threshold, next);
    else
      std::memset(next - P, 0, row_bytes);
    // Vertical sums over [-1, width + N]: zero outside the frame.
    for (int i = -1; i <= width + N; i += N)
      hn::StoreU(hn::Add(hn::Add(hn::LoadU(d, prev + i), hn::LoadU(d, cur + i)), hn::LoadU(d, next + i)), d,
                 vsum + i);
    // Horizontal sums, majority (>= 5 of 9). Lanes beyond the width see at
    // most one foreground column (<= 3 votes) and stay 0.
    std::size_t row_area = 0;
    for (int i = 0; i < width; i += N) {
      const auto votes =
          hn::Add(hn::Add(hn::LoadU(d, vsum + i - 1), hn::LoadU(d, vsum + i)), hn::LoadU(d, vsum + i + 1));
      const auto on = hn::Gt(hn::BitCast(hn::RebindToSigned<decltype(d)>(), votes),
                             hn::BitCast(hn::RebindToSigned<decltype(d)>(), four));
      const auto on_u = hn::RebindMask(d, on);
      const auto value = hn::VecFromMask(d, on_u);
      hn::StoreU(value, d, out + i);
      hn::StoreU(hn::Or(hn::LoadU(d, columns + i), value), d, columns + i);
      row_area += hn::CountTrue(d, on_u);
    }
    std::memcpy(silhouette + static_cast<std::ptrdiff_t>(y) * silhouette_stride, out, static_cast<std::size_t>(width));
    if (row_area > 0) {
      if (result.area == 0) result.box.y0 = y;
      result.box.y1 = y;
      result.area += static_cast<int>(row_area);
    }
    uint8_t* recycled = prev;
    prev = cur;
    cur = next;
    next = recycled;
  }
  if (result.area > 0) {
    int x0 = 0, x1 = width - 1;
    while (columns[x0] == 0) ++x0;
    while (columns[x1] == 0) --x1;
    result.box.x0 = x0;
    result.box.x1 = x1;
  } else {
    result.box = PixelBox{};
  }
  return result;
}

// --- Gaussian 5x5 ---------------------------------------------------------------

void Gaussian5Impl(const uint8_t* src, std::ptrdiff_t src_stride, uint8_t* dst, std::ptrdiff_t dst_stride,
                   const PixelBox& box, EdgeScratch& scratch) {
  const hn::ScalableTag<uint16_t> d16;
  const hn::Rebind<uint8_t, decltype(d16)> d8;
  const hn::RebindToSigned<decltype(d16)> di16;
  const int N = static_cast<int>(hn::Lanes(d16));
  const int w = box.x1 - box.x0 + 1;
  uint16_t* t = scratch.row_u16[0].data() + P;
  const auto k128 = hn::Set(d16, 128);
  for (int y = box.y0; y <= box.y1; ++y) {
    const uint8_t* r[5];
    for (int k = 0; k < 5; ++k)
      r[k] = src + static_cast<std::ptrdiff_t>(std::clamp(y + k - 2, box.y0, box.y1)) * src_stride + box.x0;
    // Vertical [1 4 6 4 1] (<= 4080).
    int i = 0;
    for (; i + N <= w; i += N) {
      const auto a = hn::PromoteTo(d16, hn::LoadU(d8, r[0] + i));
      const auto b = hn::PromoteTo(d16, hn::LoadU(d8, r[1] + i));
      const auto c = hn::PromoteTo(d16, hn::LoadU(d8, r[2] + i));
      const auto e = hn::PromoteTo(d16, hn::LoadU(d8, r[3] + i));
      const auto f = hn::PromoteTo(d16, hn::LoadU(d8, r[4] + i));
      const auto sum = hn::Add(hn::Add(hn::Add(a, f), hn::ShiftLeft<2>(hn::Add(b, e))),
                               hn::Add(hn::ShiftLeft<2>(c), hn::ShiftLeft<1>(c)));
      hn::StoreU(sum, d16, t + i);
    }
    for (; i < w; ++i) t[i] = static_cast<uint16_t>(r[0][i] + 4 * r[1][i] + 6 * r[2][i] + 4 * r[3][i] + r[4][i]);
    t[-2] = t[-1] = t[0];
    t[w] = t[w + 1] = t[w - 1];
    // Horizontal [1 4 6 4 1] (<= 65280), round, shift by 8.
    uint8_t* out = dst + static_cast<std::ptrdiff_t>(y) * dst_stride + box.x0;
    for (i = 0; i + N <= w; i += N) {
      const auto c = hn::LoadU(d16, t + i);
      const auto sum = hn::Add(hn::Add(hn::Add(hn::LoadU(d16, t + i - 2), hn::LoadU(d16, t + i + 2)),
                                       hn::ShiftLeft<2>(hn::Add(hn::LoadU(d16, t + i - 1), hn::LoadU(d16, t + i + 1)))),
                               hn::Add(hn::ShiftLeft<2>(c), hn::ShiftLeft<1>(c)));
      // <= 255 after the shift: the signed-to-unsigned demotion is exact.
      hn::StoreU(hn::DemoteTo(d8, hn::BitCast(di16, hn::ShiftRight<8>(hn::Add(sum, k128)))), d8, out + i);
    }
    for (; i < w; ++i) {
      const unsigned s = t[i - 2] + 4u * t[i - 1] + 6u * t[i] + 4u * t[i + 1] + t[i + 2];
      out[i] = static_cast<uint8_t>((s + 128u) >> 8);
    }
  }
}

// --- Sobel ------------------------------------------------------------------------

void Sobel3Impl(const uint8_t* src, std::ptrdiff_t src_stride, int16_t* gx, int16_t* gy, uint16_t* magnitude,
                std::ptrdiff_t stride, const PixelBox& box, EdgeScratch& scratch) {
  const hn::ScalableTag<int16_t> di;
  const hn::RebindToUnsigned<decltype(di)> du;
  const hn::Rebind<uint8_t, decltype(di)> d8;
  const int N = static_cast<int>(hn::Lanes(di));
  const int w = box.x1 - box.x0 + 1;
  int16_t* vsum = scratch.row_i16[0].data() + P;
  int16_t* vdiff = scratch.row_i16[1].data() + P;
  for (int y = box.y0; y <= box.y1; ++y) {
    const uint8_t* a = src + static_cast<std::ptrdiff_t>(std::max(y - 1, box.y0)) * src_stride + box.x0;
    const uint8_t* b = src + static_cast<std::ptrdiff_t>(y) * src_stride + box.x0;
    const uint8_t* c = src + static_cast<std::ptrdiff_t>(std::min(y + 1, box.y1)) * src_stride + box.x0;
    int i = 0;
    for (; i + N <= w; i += N) {
      const auto va = hn::PromoteTo(di, hn::LoadU(d8, a + i));
      const auto vb = hn::PromoteTo(di, hn::LoadU(d8, b + i));
      const auto vc = hn::PromoteTo(di, hn::LoadU(d8, c + i));
      hn::StoreU(hn::Add(hn::Add(va, vc), hn::ShiftLeft<1>(vb)), di, vsum + i);
      hn::StoreU(hn::Sub(vc, va), di, vdiff + i);
    }
    for (; i < w; ++i) {
      vsum[i] = static_cast<int16_t>(a[i] + 2 * b[i] + c[i]);
      vdiff[i] = static_cast<int16_t>(c[i] - a[i]);
    }
    vsum[-1] = vsum[0];
    vsum[w] = vsum[w - 1];
    vdiff[-1] = vdiff[0];
    vdiff[w] = vdiff[w - 1];
    const std::ptrdiff_t row = static_cast<std::ptrdiff_t>(y) * stride + box.x0;
    for (i = 0; i + N <= w; i += N) {
      const auto sx = hn::Sub(hn::LoadU(di, vsum + i + 1), hn::LoadU(di, vsum + i - 1));
      const auto sy = hn::Add(hn::Add(hn::LoadU(di, vdiff + i - 1), hn::LoadU(di, vdiff + i + 1)),
                              hn::ShiftLeft<1>(hn::LoadU(di, vdiff + i)));
      hn::StoreU(sx, di, gx + row + i);
      hn::StoreU(sy, di, gy + row + i);
      hn::StoreU(hn::BitCast(du, hn::Add(hn::Abs(sx), hn::Abs(sy))), du, magnitude + row + i);
    }
    for (; i < w; ++i) {
      const int sx = vsum[i + 1] - vsum[i - 1];
      const int sy = vdiff[i - 1] + 2 * vdiff[i] + vdiff[i + 1];
      gx[row + i] = static_cast<int16_t>(sx);
      gy[row + i] = static_cast<int16_t>(sy);
      magnitude[row + i] = static_cast<uint16_t>(std::abs(sx) + std::abs(sy));
    }
  }
}

// --- Canny -------------------------------------------------------------------------

CannyResult CannyImpl(const int16_t* gx, const int16_t* gy, const uint16_t* magnitude, std::ptrdiff_t stride,
                      const PixelBox& box, int low, int high, uint8_t* edge, EdgeScratch& scratch) {
  const hn::ScalableTag<uint16_t> du;
  const hn::RebindToSigned<decltype(du)> di;
  const int N = static_cast<int>(hn::Lanes(du));
  // magnitude <= 2040 < 2^15: a signed compare is exact.
  const auto vlow = hn::Set(di, static_cast<int16_t>(std::min(low, 32767)));
  uint8_t bits[HWY_MAX_BYTES / 16 + 8] = {};  // one bit per u16 lane, plus slack for 8-byte reads
  canny_detail::Tracker t(edge, stride, scratch.stack.data());
  for (int y = box.y0; y <= box.y1; ++y) {
    const std::ptrdiff_t row = static_cast<std::ptrdiff_t>(y) * stride;
    std::memset(edge + row + box.x0, 0, static_cast<std::size_t>(box.x1 - box.x0 + 1));
    if (y == box.y0 || y == box.y1) continue;
    // Interior columns [x0 + 1, x1 - 1]; a row below this one exists (y < y1),
    // so full-vector loads past x1 stay inside the plane when N <= stride.
    if (N > stride) {
      for (int x = box.x0 + 1; x < box.x1; ++x)
        if (magnitude[row + x] > low) canny_detail::classify(gx, gy, magnitude, row + x, high, t);
      continue;
    }
    for (int x = box.x0 + 1; x < box.x1; x += N) {
      const auto m = hn::BitCast(di, hn::LoadU(du, magnitude + row + x));
      const auto candidates = hn::Lt(vlow, m);
      if (hn::AllFalse(di, candidates)) continue;
      hn::StoreMaskBits(di, candidates, bits);
      // Visit the set lanes in order, 64 at a time; lanes at or past x1 are not interior.
      const int lanes = std::min(N, box.x1 - x);
      for (int base = 0; base < lanes; base += 64) {
        uint64_t word = 0;
        std::memcpy(&word, bits + base / 8, std::min<std::size_t>(8, (static_cast<std::size_t>(N) - base + 7) / 8));
        if (lanes - base < 64) word &= (uint64_t{1} << (lanes - base)) - 1;
        while (word != 0) {
          const int i = base + static_cast<int>(hwy::Num0BitsBelowLS1Bit_Nonzero64(word));
          word &= word - 1;
          canny_detail::classify(gx, gy, magnitude, row + x + i, high, t);
        }
      }
    }
  }
  return canny_detail::finish(box, t);
}

// --- distance transform --------------------------------------------------------------

void DistanceTransformImpl(const uint8_t* edge, std::ptrdiff_t stride, const PixelBox& box, float max_distance,
                           float* distance, int32_t* nearest, EdgeScratch& scratch) {
  const hn::ScalableTag<int16_t> di;
  const hn::Rebind<uint8_t, decltype(di)> d8;
  const int N = static_cast<int>(hn::Lanes(di));
  const int cap = std::clamp(static_cast<int>(std::floor(max_distance)), 1, kMaxDistanceCap);
  const int cap_sq = static_cast<int>(std::floor(static_cast<double>(max_distance) * max_distance));
  const int far = cap + 1;
  const int16_t far_sq = static_cast<int16_t>(far * far);
  const int w = box.x1 - box.x0 + 1, h = box.y1 - box.y0 + 1;
  const std::ptrdiff_t S = scratch.row_stride;
  const auto vfar = hn::Set(di, static_cast<int16_t>(far));
  const auto one = hn::Set(di, 1);
  const auto zero = hn::Zero(di);

  // Column pass, downward: offset to the nearest edge above (far when none).
  for (int r = 0; r < h; ++r) {
    const uint8_t* e = edge + static_cast<std::ptrdiff_t>(box.y0 + r) * stride + box.x0;
    int16_t* up = scratch.plane_i16.data() + r * S + P;
    const int16_t* up_prev = r > 0 ? up - S : up;  // unused in the first row
    int i = 0;
    for (; i + N <= w; i += N) {
      const auto is_edge = hn::Ne(hn::PromoteTo(di, hn::LoadU(d8, e + i)), zero);
      const auto above = r == 0 ? vfar : hn::Min(hn::Add(hn::LoadU(di, up_prev + i), one), vfar);
      hn::StoreU(hn::IfThenZeroElse(is_edge, above), di, up + i);
    }
    for (; i < w; ++i) up[i] = static_cast<int16_t>(e[i] ? 0 : (r == 0 ? far : std::min(up_prev[i] + 1, far)));
  }
  // Column pass, upward: merge with the nearest edge below (ties: above).
  int16_t* down = scratch.row_i16[0].data() + P;
  for (int r = h - 1; r >= 0; --r) {
    const uint8_t* e = edge + static_cast<std::ptrdiff_t>(box.y0 + r) * stride + box.x0;
    int16_t* sdy = scratch.plane_i16.data() + r * S + P;
    int16_t* sq = reinterpret_cast<int16_t*>(scratch.plane_u16.data() + r * S + P);
    int i = 0;
    for (; i + N <= w; i += N) {
      const auto is_edge = hn::Ne(hn::PromoteTo(di, hn::LoadU(d8, e + i)), zero);
      const auto below = r == h - 1 ? vfar : hn::Min(hn::Add(hn::LoadU(di, down + i), one), vfar);
      const auto dn = hn::IfThenZeroElse(is_edge, below);
      hn::StoreU(dn, di, down + i);
      const auto u = hn::LoadU(di, sdy + i);
      const auto take_below = hn::Lt(dn, u);
      hn::StoreU(hn::IfThenElse(take_below, dn, hn::Neg(u)), di, sdy + i);
      const auto dy = hn::Min(u, dn);
      hn::StoreU(hn::Mul(dy, dy), di, sq + i);
    }
    for (; i < w; ++i) {
      const int dn = e[i] ? 0 : (r == h - 1 ? far : std::min(down[i] + 1, far));
      down[i] = static_cast<int16_t>(dn);
      const int u = sdy[i];
      const int dy = u <= dn ? u : dn;
      sdy[i] = static_cast<int16_t>(u <= dn ? -u : dn);
      sq[i] = static_cast<int16_t>(dy * dy);
    }
    // Beyond the box: no edge (the row pass reads [-cap, w + N + cap)).
    std::fill(sq - cap, sq, far_sq);
    std::fill(sq + w, sq + w + N + cap, far_sq);
  }

  // Row pass: per vector of pixels, best = min over offsets k of sq(x + k) + k^2,
  // offsets in the order 0, -1, +1, -2, +2, ...; stop when k^2 >= best everywhere.
  int16_t* best_row = reinterpret_cast<int16_t*>(scratch.row_u16[1].data() + P);
  int16_t* k_row = scratch.row_i16[1].data() + P;
  int16_t* dy_row = scratch.row_i16[2].data() + P;
  const hn::ScalableTag<int32_t> d32;
  const hn::Rebind<int16_t, decltype(d32)> d16h;
  const hn::Rebind<float, decltype(d32)> df;
  const int N32 = static_cast<int>(hn::Lanes(d32));
  const auto v_cap_sq1 = hn::Set(d32, cap_sq + 1);
  const auto v_stride = hn::Set(d32, static_cast<int32_t>(stride));
  const auto v_none = hn::Set(d32, -1);
  const auto v_max = hn::Set(df, max_distance);
  const auto lane_index = hn::Iota(d32, 0);  // hoisted: Iota is slow on some targets
  float* dist_tail = scratch.row_f32.data() + P;
  int32_t* near_tail = scratch.row_i32.data() + P;
  for (int r = 0; r < h; ++r) {
    const int16_t* sq = reinterpret_cast<const int16_t*>(scratch.plane_u16.data() + r * S + P);
    const int16_t* sdy = scratch.plane_i16.data() + r * S + P;
    for (int i = 0; i < w; i += N) {
      // Lower bound of the column term over the block's whole window
      // [i - cap, i + N + cap): once it plus k^2 exceeds the cap, no offset
      // >= k can give a distance within the cap (ends the work early in
      // regions beyond the cap, e.g. inside a wide palm).
      auto window_min = hn::LoadU(di, sq + i + cap);
      for (int j = i - cap; j < i + cap; j += N) window_min = hn::Min(window_min, hn::LoadU(di, sq + j));
      const int column_floor = hn::GetLane(hn::MinOfLanes(di, window_min));
      auto best = hn::LoadU(di, sq + i);
      auto best_k = zero;
      auto best_dy = hn::LoadU(di, sdy + i);
      for (int kk = 1; kk <= cap; ++kk) {
        const auto kk2 = hn::Set(di, static_cast<int16_t>(kk * kk));
        if (column_floor + kk * kk > cap_sq || hn::AllFalse(di, hn::Lt(kk2, best))) break;
        // The pair -kk, +kk first (ties: -kk), then against the best so far
        // (ties: the best): the same pick as testing -kk then +kk in order, with
        // one compare on the loop-carried chain instead of two.
        const auto v_minus = hn::Add(hn::LoadU(di, sq + i - kk), kk2);
        const auto v_plus = hn::Add(hn::LoadU(di, sq + i + kk), kk2);
        const auto plus = hn::Lt(v_plus, v_minus);
        const auto v = hn::IfThenElse(plus, v_plus, v_minus);
        const auto k = hn::IfThenElse(plus, hn::Set(di, static_cast<int16_t>(kk)), hn::Set(di, static_cast<int16_t>(-kk)));
        const auto dy = hn::IfThenElse(plus, hn::LoadU(di, sdy + i + kk), hn::LoadU(di, sdy + i - kk));
        const auto better = hn::Lt(v, best);
        best = hn::IfThenElse(better, v, best);
        best_k = hn::IfThenElse(better, k, best_k);
        best_dy = hn::IfThenElse(better, dy, best_dy);
      }
      hn::StoreU(best, di, best_row + i);
      hn::StoreU(best_k, di, k_row + i);
      hn::StoreU(best_dy, di, dy_row + i);
    }
    // Widen to 32 bits: distance = sqrt(best), nearest = (y + dy) * stride + x + k.
    const int y = box.y0 + r;
    float* dist = distance + static_cast<std::ptrdiff_t>(y) * stride + box.x0;
    int32_t* near = nearest + static_cast<std::ptrdiff_t>(y) * stride + box.x0;
    const auto vy = hn::Set(d32, y);
    for (int j = 0; j < w; j += N32) {
      const auto b = hn::PromoteTo(d32, hn::LoadU(d16h, best_row + j));
      const auto valid = hn::Lt(b, v_cap_sq1);
      const auto dv = hn::IfThenElse(hn::RebindMask(df, valid), hn::Sqrt(hn::ConvertTo(df, b)), v_max);
      const auto nx = hn::Add(hn::Add(hn::Set(d32, box.x0 + j), lane_index), hn::PromoteTo(d32, hn::LoadU(d16h, k_row + j)));
      const auto ny = hn::Add(vy, hn::PromoteTo(d32, hn::LoadU(d16h, dy_row + j)));
      const auto nv = hn::IfThenElse(valid, hn::Add(hn::Mul(ny, v_stride), nx), v_none);
      if (j + N32 <= w) {
        hn::StoreU(dv, df, dist + j);
        hn::StoreU(nv, d32, near + j);
      } else {
        hn::StoreU(dv, df, dist_tail);
        hn::StoreU(nv, d32, near_tail);
        std::memcpy(dist + j, dist_tail, static_cast<std::size_t>(w - j) * sizeof(float));
        std::memcpy(near + j, near_tail, static_cast<std::size_t>(w - j) * sizeof(int32_t));
      }
    }
  }
}

}  // namespace HWY_NAMESPACE
}  // namespace handcap::kernels
HWY_AFTER_NAMESPACE();

#if HWY_ONCE
namespace handcap::kernels {
HWY_EXPORT(SilhouetteImpl);
HWY_EXPORT(Gaussian5Impl);
HWY_EXPORT(Sobel3Impl);
HWY_EXPORT(DistanceTransformImpl);
HWY_EXPORT(CannyImpl);

CannyResult canny_simd(const int16_t* gx, const int16_t* gy, const uint16_t* magnitude, std::ptrdiff_t stride,
                       const PixelBox& box, int low, int high, uint8_t* edge, EdgeScratch& scratch) noexcept {
  return HWY_DYNAMIC_DISPATCH(CannyImpl)(gx, gy, magnitude, stride, box, low, high, edge, scratch);
}

SilhouetteResult silhouette_simd(const uint8_t* image, std::ptrdiff_t image_stride, int width, int height,
                                 uint8_t background, uint8_t threshold, uint8_t* silhouette,
                                 std::ptrdiff_t silhouette_stride, EdgeScratch& scratch) noexcept {
  return HWY_DYNAMIC_DISPATCH(SilhouetteImpl)(image, image_stride, width, height, background, threshold, silhouette,
                                              silhouette_stride, scratch);
}

void gaussian5_simd(const uint8_t* src, std::ptrdiff_t src_stride, uint8_t* dst, std::ptrdiff_t dst_stride,
                    const PixelBox& box, EdgeScratch& scratch) noexcept {
  HWY_DYNAMIC_DISPATCH(Gaussian5Impl)(src, src_stride, dst, dst_stride, box, scratch);
}

void sobel3_simd(const uint8_t* src, std::ptrdiff_t src_stride, int16_t* gx, int16_t* gy, uint16_t* magnitude,
                 std::ptrdiff_t stride, const PixelBox& box, EdgeScratch& scratch) noexcept {
  HWY_DYNAMIC_DISPATCH(Sobel3Impl)(src, src_stride, gx, gy, magnitude, stride, box, scratch);
}

void distance_transform_simd(const uint8_t* edge, std::ptrdiff_t stride, const PixelBox& box, float max_distance,
                             float* distance, int32_t* nearest, EdgeScratch& scratch) noexcept {
  HWY_DYNAMIC_DISPATCH(DistanceTransformImpl)(edge, stride, box, max_distance, distance, nearest, scratch);
}
}  // namespace handcap::kernels
#endif
