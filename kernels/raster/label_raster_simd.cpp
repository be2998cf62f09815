// LabelRaster::count() and count_not_in() with Highway (dynamic dispatch over
// the targets of this architecture). Per raster row, over its labelled extent:
//   count:        labelled += #{x : label[x] != 0},  overlap += #{x : label[x] != 0 and mask[x] != 0}
//   count_not_in: the same with "label[x] != 0" replaced by
//                 "label[x] != 0 and other[x] == 0"
// whole vectors via CountTrue; the remainder of the row as one more 16-lane
// vector whose lanes past the row are masked off (FirstN), reading on into
// the next row (inside the buffer; the buffer's last bytes in scalar code).
// Pixels are counted in each row's labelled extent only (nothing is labelled
// outside it; LabelRaster::row_x0/row_x1).
// Integer counts: exactly count_reference().
#undef HWY_TARGET_INCLUDE
#define HWY_TARGET_INCLUDE "kernels/raster/label_raster_simd.cpp"
#include <hwy/foreach_target.h>  // IWYU pragma: keep

#include <hwy/highway.h>

#include "kernels/raster/label_raster.hpp"

HWY_BEFORE_NAMESPACE();
namespace handcap::kernels {
namespace HWY_NAMESPACE {
namespace hn = hwy::HWY_NAMESPACE;

// Counts the pixels of one vector of tag D at row, other, m, among the lanes
// in `keep`: a pixel counts when row[x] != 0 and, with kNotIn, other[x] == 0.
template <bool kNotIn, class D, class Mask>
HWY_INLINE void CountVector(D d, Mask keep, const uint8_t* HWY_RESTRICT row, const uint8_t* HWY_RESTRICT other,
                            const uint8_t* HWY_RESTRICT m, size_t& l, size_t& o) {
  const auto zero = hn::Zero(d);
  auto on = hn::And(keep, hn::Ne(hn::LoadU(d, row), zero));
  if constexpr (kNotIn) on = hn::AndNot(hn::Ne(hn::LoadU(d, other), zero), on);
  l += hn::CountTrue(d, on);
  o += hn::CountTrue(d, hn::And(on, hn::Ne(hn::LoadU(d, m), zero)));
}

// Counts one row segment of `len` pixels with whole vectors of tag D;
// returns the number of pixels consumed (a multiple of the lane count).
template <bool kNotIn, class D>
HWY_INLINE size_t CountRow(D d, const uint8_t* HWY_RESTRICT row, const uint8_t* HWY_RESTRICT other,
                           const uint8_t* HWY_RESTRICT m, size_t len, size_t& l, size_t& o) {
  const size_t lanes = hn::Lanes(d);
  const auto all = hn::FirstN(d, lanes);
  size_t x = 0;
  for (; x + lanes <= len; x += lanes) CountVector<kNotIn>(d, all, row + x, kNotIn ? other + x : nullptr, m + x, l, o);
  return x;
}

// Both counts over rows y0..y1, row y from x0[y] to x1[y] (empty when
// x1[y] < x0[y]); `other` is read only with kNotIn.
template <bool kNotIn>
void CountRows(const uint8_t* HWY_RESTRICT labels, const uint8_t* HWY_RESTRICT other,
               const uint8_t* HWY_RESTRICT mask, int stride, size_t size, int y0, int y1,
               const int* HWY_RESTRICT x0, const int* HWY_RESTRICT x1, int* counted, int* overlap) {
  // Hand rows are 20-150 raster pixels: vectors of at most 32 lanes (a 64-lane
  // AVX-512 vector would leave most rows to the scalar tail), then 16, then scalar.
  const hn::CappedTag<uint8_t, 32> d32;
  const hn::CappedTag<uint8_t, 16> d16;
  size_t l = 0, o = 0;
  for (int y = y0; y <= y1; ++y) {
    if (x1[y] < x0[y]) continue;
    const size_t len = static_cast<size_t>(x1[y] - x0[y] + 1);
    const size_t off = static_cast<size_t>(y) * static_cast<size_t>(stride) + static_cast<size_t>(x0[y]);
    const uint8_t* HWY_RESTRICT row = labels + off;
    const uint8_t* HWY_RESTRICT oth = kNotIn ? other + off : nullptr;
    const uint8_t* HWY_RESTRICT m = mask + off;
    size_t x = CountRow<kNotIn>(d32, row, oth, m, len, l, o);
    x += CountRow<kNotIn>(d16, row + x, kNotIn ? oth + x : nullptr, m + x, len - x, l, o);
    if (x < len && off + x + hn::Lanes(d16) <= size) {
      // Fewer than 16 pixels left (most rows of a finger patch): one masked vector.
      CountVector<kNotIn>(d16, hn::FirstN(d16, len - x), row + x, kNotIn ? oth + x : nullptr, m + x, l, o);
      continue;
    }
    for (; x < len; ++x) {
      const bool on = row[x] != 0 && (!kNotIn || oth[x] == 0);
      l += on;
      o += on && m[x] != 0;
    }
  }
  *counted = static_cast<int>(l);
  *overlap = static_cast<int>(o);
}

void CountLabelled(const uint8_t* HWY_RESTRICT labels, const uint8_t* HWY_RESTRICT mask, int stride, size_t size,
                   int y0, int y1, const int* HWY_RESTRICT x0, const int* HWY_RESTRICT x1, int* labelled,
                   int* overlap) {
  CountRows<false>(labels, nullptr, mask, stride, size, y0, y1, x0, x1, labelled, overlap);
}

void CountNotIn(const uint8_t* HWY_RESTRICT labels, const uint8_t* HWY_RESTRICT other,
                const uint8_t* HWY_RESTRICT mask, int stride, size_t size, int y0, int y1,
                const int* HWY_RESTRICT x0, const int* HWY_RESTRICT x1, int* added, int* overlap) {
  CountRows<true>(labels, other, mask, stride, size, y0, y1, x0, x1, added, overlap);
}

}  // namespace HWY_NAMESPACE
}  // namespace handcap::kernels
HWY_AFTER_NAMESPACE();

#if HWY_ONCE
namespace handcap::kernels {
HWY_EXPORT(CountLabelled);
HWY_EXPORT(CountNotIn);

void LabelRaster::count(const uint8_t* mask, int& labelled, int& overlap) const noexcept {
  labelled = 0;
  overlap = 0;
  if (touched_.empty()) return;
  HWY_DYNAMIC_DISPATCH(CountLabelled)(labels_.data(), mask, width_, labels_.size(), touched_.y0, touched_.y1, row_x0_.data(),
                                      row_x1_.data(), &labelled, &overlap);
}

void LabelRaster::count_not_in(const LabelRaster& other, const uint8_t* mask, int& added, int& overlap) const noexcept {
  added = 0;
  overlap = 0;
  if (touched_.empty() || other.width_ != width_ || other.height_ != height_) return;
  HWY_DYNAMIC_DISPATCH(CountNotIn)(labels_.data(), other.labels_.data(), mask, width_, labels_.size(), touched_.y0, touched_.y1,
                                   row_x0_.data(), row_x1_.data(), &added, &overlap);
}
}  // namespace handcap::kernels
#endif
