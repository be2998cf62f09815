#include "engine/model/hand_raster.hpp"

#include <cmath>

namespace handcap {

void HandRasterizer::configure(const HandModel& model) {
  palm3_.resize(model.palm_polygon.size());
  for (size_t i = 0; i < palm3_.size(); ++i)
    palm3_[i] = Eigen::Vector3d(model.palm_polygon[i].x(), model.palm_polygon[i].y(), 0.0);
  xs_.assign(std::max<size_t>(palm3_.size(), 4), 0.f);
  ys_.assign(xs_.size(), 0.f);
}

void HandRasterizer::draw_planar(const Eigen::Vector3d* pts, int n, const Eigen::Vector3d& origin,
                                 const Eigen::Vector3d& e1, const Eigen::Vector3d& e2, const Pose& pose,
                                 const RasterWindow& window, uint8_t label, float value,
                                 kernels::DepthRaster& raster) noexcept {
  // The polygon lies in the plane origin + a e1 + b e2. Its raster position is an
  // affine function of (a, b), and so is its depth: invert the 2x2 map to get the
  // depth plane z(x, y) of the raster. An edge-on plane (singular map) covers no
  // pixel centres and is skipped.
  const Eigen::Vector2d o = window.to_raster(project(pose, origin));
  const Eigen::Vector2d a1 = window.to_raster(project(pose, origin + e1)) - o;
  const Eigen::Vector2d a2 = window.to_raster(project(pose, origin + e2)) - o;
  const double det = a1.x() * a2.y() - a1.y() * a2.x();
  if (std::abs(det) < 1e-9) return;
  const double z0 = depth(pose, origin);
  const double z1 = depth(pose, origin + e1) - z0;
  const double z2 = depth(pose, origin + e2) - z0;
  // (a, b) = inv([a1 a2]) (p - o); z = z0 + z1 a + z2 b.
  const double i00 = a2.y() / det, i01 = -a2.x() / det, i10 = -a1.y() / det, i11 = a1.x() / det;
  const double gx = z1 * i00 + z2 * i10, gy = z1 * i01 + z2 * i11;
  kernels::RasterPolygon poly;
  for (int i = 0; i < n; ++i) {
    const Eigen::Vector2d r = window.to_raster(project(pose, pts[i]));
    xs_[i] = static_cast<float>(r.x());
    ys_[i] = static_cast<float>(r.y());
  }
  poly.x = xs_.data();
  poly.y = ys_.data();
  poly.n = n;
  poly.za = static_cast<float>(gx);
  poly.zb = static_cast<float>(gy);
  poly.zc = static_cast<float>(z0 - gx * o.x() - gy * o.y());
  poly.label = label;
  poly.value = value;
  raster.draw(poly);
}

void HandRasterizer::draw(const HandModel& model, const HandGeometry& geometry, const Pose& pose,
                          const RasterWindow& window, kernels::DepthRaster& raster, const Shading* shading) noexcept {
  (void)model;
  const Eigen::Vector3d ex(1, 0, 0), ey(0, 1, 0);
  const float palm_value = shading ? static_cast<float>(shading->intensity(pose.R.col(2))) : 0.f;
  draw_planar(palm3_.data(), static_cast<int>(palm3_.size()), Eigen::Vector3d::Zero(), ex, ey, pose, window,
              kPalmLabel, palm_value, raster);
  for (int p = 0; p < kPatches; ++p) {
    const PatchGeometry& g = geometry.patches[p];
    const float value = shading ? static_cast<float>(shading->intensity(pose.R * g.normal)) : 0.f;
    draw_planar(g.corners.data(), 4, g.start, g.direction, g.width_axis, pose, window, patch_label(p), value,
                raster);
  }
}

}  // namespace handcap
