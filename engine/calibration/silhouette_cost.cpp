#include "engine/calibration/silhouette_cost.hpp"

#include <algorithm>
#include <cmath>

namespace handcap::calibration {

void SilhouetteTarget::assign(const uint8_t* mask, int stride, const kernels::PixelBox& box) {
  box_ = box;
  area_ = 0;
  if (box.empty()) {
    width_ = 0;
    prefix_.clear();
    return;
  }
  width_ = box.x1 - box.x0 + 1;
  const int h = box.y1 - box.y0 + 1;
  prefix_.assign(static_cast<size_t>(h) * (width_ + 1), 0);
  for (int r = 0; r < h; ++r) {
    const uint8_t* row = mask + static_cast<std::ptrdiff_t>(box.y0 + r) * stride + box.x0;
    int32_t* p = prefix_.data() + static_cast<size_t>(r) * (width_ + 1);
    int32_t acc = 0;
    p[0] = 0;
    for (int x = 0; x < width_; ++x) {
      const bool fg = row[x] != 0;
      area_ += fg;
      acc += fg ? -1 : 1;
      p[x + 1] = acc;
    }
  }
}

double SilhouetteTarget::row_integral(int row, double u) const noexcept {
  const double t = u - (box_.x0 - 0.5);
  if (t <= 0.0) return t;
  const int32_t* p = prefix_.data() + static_cast<size_t>(row - box_.y0) * (width_ + 1);
  if (t >= width_) return p[width_] + (t - width_);
  const int k = static_cast<int>(t);
  const double frac = t - k;
  return p[k] + frac * (p[k + 1] - p[k]);
}

void SilhouetteCost::configure(int palm_vertices, int subrows) {
  subrows_ = std::clamp(subrows, 1, 64);
  const int n = palm_vertices + 4 * kPatches;
  pts_.assign(static_cast<size_t>(n), Eigen::Vector2d::Zero());
  polys_.assign(1 + kPatches, Poly{});
  crossings_.assign(static_cast<size_t>(std::max(palm_vertices, 4)) + 2, 0.0);
  spans_.clear();
  spans_.reserve(static_cast<size_t>(palm_vertices) + 2 * kPatches + 8);
}

namespace {
template <typename T, typename Less>
void insertion_sort(T* a, int n, Less less) {
  for (int i = 1; i < n; ++i) {
    T v = a[i];
    int j = i - 1;
    while (j >= 0 && less(v, a[j])) {
      a[j + 1] = a[j];
      --j;
    }
    a[j + 1] = v;
  }
}
}  // namespace

CoverageTerms SilhouetteCost::evaluate(const HandModel& model, const HandGeometry& geometry, const Pose& pose,
                                       const SilhouetteTarget& target) noexcept {
  CoverageTerms out;
  const int palm_n = static_cast<int>(model.palm_polygon.size());
  if (palm_n + 4 * kPatches > static_cast<int>(pts_.size())) return out;  // not configured for this model
  int n = 0;
  auto add_poly = [&](int index, int count) {
    Poly& p = polys_[static_cast<size_t>(index)];
    p.first = n - count;
    p.count = count;
    p.ymin = p.ymax = pts_[static_cast<size_t>(p.first)].y();
    for (int i = p.first + 1; i < n; ++i) {
      p.ymin = std::min(p.ymin, pts_[static_cast<size_t>(i)].y());
      p.ymax = std::max(p.ymax, pts_[static_cast<size_t>(i)].y());
    }
  };
  for (const auto& v : model.palm_polygon) pts_[static_cast<size_t>(n++)] = project(pose, {v.x(), v.y(), 0.0});
  add_poly(0, palm_n);
  for (int k = 0; k < kPatches; ++k) {
    for (const auto& c : geometry.patches[static_cast<size_t>(k)].corners) pts_[static_cast<size_t>(n++)] = project(pose, c);
    add_poly(1 + k, 4);
  }
  double ymin = polys_[0].ymin, ymax = polys_[0].ymax;
  for (const auto& p : polys_) {
    ymin = std::min(ymin, p.ymin);
    ymax = std::max(ymax, p.ymax);
  }
  if (!(ymin == ymin) || !(ymax == ymax)) {  // NaN pose: the worst possible fit
    out.disagreement = 1e300;
    return out;
  }
  const double F = subrows_;
  // Scanline k sits at y = (k + 0.5) / F - 0.5, inside pixel row floor((k + 0.5) / F).
  const long long k0 = static_cast<long long>(std::ceil((ymin + 0.5) * F - 0.5));
  const long long k1 = static_cast<long long>(std::floor((ymax + 0.5) * F - 0.5));
  double sum = 0.0, area = 0.0;
  double* xs = crossings_.data();
  for (long long k = k0; k <= k1; ++k) {
    const double y = (static_cast<double>(k) + 0.5) / F - 0.5;
    spans_.clear();
    for (const auto& p : polys_) {
      if (y < p.ymin || y > p.ymax) continue;
      int m = 0;
      const Eigen::Vector2d* v = pts_.data() + p.first;
      for (int i = 0, j = p.count - 1; i < p.count; j = i++) {
        const double y0 = v[j].y(), y1 = v[i].y();
        if ((y0 <= y) != (y1 <= y)) xs[m++] = v[j].x() + (y - y0) / (y1 - y0) * (v[i].x() - v[j].x());
      }
      insertion_sort(xs, m, [](double a, double b) { return a < b; });
      for (int i = 0; i + 1 < m; i += 2)
        if (xs[i + 1] > xs[i]) spans_.emplace_back(xs[i], xs[i + 1]);
    }
    if (spans_.empty()) continue;
    insertion_sort(spans_.data(), static_cast<int>(spans_.size()),
                   [](const std::pair<double, double>& a, const std::pair<double, double>& b) { return a.first < b.first; });
    const long long row_ll = k >= 0 ? k / subrows_ : -((-k - 1) / subrows_) - 1;
    const int row = static_cast<int>(std::clamp<long long>(row_ll, -1, 1 << 30));
    const bool inside = target.row_inside(row);
    double a = spans_[0].first, b = spans_[0].second;
    auto flush = [&] {
      area += b - a;
      sum += inside ? target.row_integral(row, b) - target.row_integral(row, a) : b - a;
    };
    for (size_t i = 1; i < spans_.size(); ++i) {
      if (spans_[i].first <= b) {
        b = std::max(b, spans_[i].second);
      } else {
        flush();
        a = spans_[i].first;
        b = spans_[i].second;
      }
    }
    flush();
  }
  out.model_area = area / F;
  out.disagreement = target.area() + sum / F;
  const double inter = 0.5 * (out.model_area + target.area() - out.disagreement);
  const double uni = out.model_area + target.area() - inter;
  out.iou = uni > 0 ? inter / uni : 0.0;
  return out;
}

}  // namespace handcap::calibration
