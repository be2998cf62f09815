#include "engine/tracker/auto_init.hpp"

#include <cmath>

#include "engine/model/hand_raster.hpp"
#include "engine/model/kinematics.hpp"
#include "platform/terminal/signals.hpp"

namespace handcap {

SilhouetteMoments silhouette_moments(const uint8_t* mask, int stride, const kernels::PixelBox& box) noexcept {
  SilhouetteMoments m;
  if (box.empty()) return m;
  double n = 0, sx = 0, sy = 0, sxx = 0, sxy = 0, syy = 0;
  for (int y = box.y0; y <= box.y1; ++y) {
    const uint8_t* row = mask + static_cast<std::ptrdiff_t>(y) * stride;
    for (int x = box.x0; x <= box.x1; ++x) {
      if (!row[x]) continue;
      n += 1;
      sx += x;
      sy += y;
      sxx += static_cast<double>(x) * x;
      sxy += static_cast<double>(x) * y;
      syy += static_cast<double>(y) * y;
    }
  }
  if (n < 1) return m;
  m.area = n;
  m.centroid = {sx / n, sy / n};
  const double cxx = sxx / n - m.centroid.x() * m.centroid.x();
  const double cxy = sxy / n - m.centroid.x() * m.centroid.y();
  const double cyy = syy / n - m.centroid.y() * m.centroid.y();
  // Major axis direction (dx, dy) of the covariance; its angle from "up".
  const double theta = 0.5 * std::atan2(2.0 * cxy, cxx - cyy);  // from +u toward +v
  const double dx = std::cos(theta), dy = std::sin(theta);
  double a = std::atan2(dx, -dy) * kDegPerRad;  // from -v toward +u
  if (a > 90.0) a -= 180.0;
  if (a <= -90.0) a += 180.0;
  m.axis_deg = a;
  const double tr = cxx + cyy, det = cxx * cyy - cxy * cxy;
  const double disc = std::sqrt(std::max(0.0, 0.25 * tr * tr - det));
  const double l1 = 0.5 * tr + disc, l2 = std::max(1e-9, 0.5 * tr - disc);
  m.elongation = std::sqrt(l1 / l2);
  return m;
}

namespace {
constexpr double kModelScale = 2.0;  // px per mm of the finder's model raster
}

void HandFinder::configure(const HandModel& model, const JointAngles& open_joints, const AutoInitParams& params) {
  model_ = model;
  open_ = clamp_to_limits(model, open_joints);
  params_ = params;
  rasterizer_.configure(model_);
  // Room for any posture: the chains' total reach around the palm.
  const double reach = hand_reach_mm(model) + 20.0;
  const int side = static_cast<int>(2.0 * reach * kModelScale) + 8;
  raster_.configure(side, side, false);
  mask_.assign(static_cast<size_t>(side) * side, 0);
  raster_pose_.s = kModelScale;
  raster_pose_.tx = raster_pose_.ty = 0.5 * side;
}

HandFinder::ModelMoments HandFinder::model_moments(const JointAngles& joints) noexcept {
  HandGeometry g;
  forward_kinematics(model_, joints, g);
  raster_.clear();
  rasterizer_.draw(model_, g, raster_pose_, RasterWindow{}, raster_);
  const kernels::PixelBox box = raster_.touched();
  const int w = raster_.width();
  for (int y = box.y0; y <= box.y1; ++y)
    for (int x = box.x0; x <= box.x1; ++x) mask_[static_cast<size_t>(y) * w + x] = raster_.label_at(x, y) != 0;
  const SilhouetteMoments m = silhouette_moments(mask_.data(), w, box);
  for (int y = box.y0; y <= box.y1; ++y)
    for (int x = box.x0; x <= box.x1; ++x) mask_[static_cast<size_t>(y) * w + x] = 0;
  ModelMoments out;
  out.area_mm2 = m.area / (kModelScale * kModelScale);
  out.centroid_mm = {(m.centroid.x() - raster_pose_.tx) / kModelScale, (raster_pose_.ty - m.centroid.y()) / kModelScale};
  out.axis_deg = m.axis_deg;  // fingers up: psi = 0 maps hand +y to image up
  return out;
}

bool HandFinder::fit(const kernels::EdgeMaps& maps, const JointAngles& joints, HandLikelihood& likelihood, int slot,
                     FoundHand& out) noexcept {
  if (maps.silhouette_area <= 0) return false;
  const ModelMoments mm = model_moments(joints);
  if (mm.area_mm2 <= 0) return false;
  const SilhouetteMoments m = silhouette_moments(maps.silhouette.data(), maps.width, maps.silhouette_box);
  if (m.area <= 0) return false;
  const double s0 = std::sqrt(m.area / mm.area_mm2);
  auto place = [&](double psi, double s) {
    Pose p;
    p.R = rotation_from_angles_deg(psi, 0.0, 0.0);
    p.s = s;
    // Put the model's silhouette centroid on the image's.
    const Eigen::Vector2d c = project(p, {mm.centroid_mm.x(), mm.centroid_mm.y(), 0.0});
    p.tx = m.centroid.x() - c.x();
    p.ty = m.centroid.y() - c.y();
    return p;
  };
  auto score = [&](const Pose& p) { return likelihood.evaluate(p, joints, slot).total; };
  // Two candidates from the principal axis: fingers toward either end.
  const double psi0 = m.axis_deg - mm.axis_deg;
  Pose best;
  double best_score = -1e300;
  for (const double flip : {0.0, 180.0}) {
    const Pose p = place(wrap_deg(psi0 + flip), s0);
    const double l = score(p);
    if (l > best_score) {
      best_score = l;
      best = p;
    }
  }
  // Local search: rotation and scale about the moment estimate, re-centred.
  double dpsi = params_.search_psi_deg, dscale = params_.search_scale;
  for (int round = 0; round < params_.search_rounds && !platform::stop_signalled(); ++round) {
    const double psi_c = in_plane_rotation_deg(best.R), s_c = best.s;
    Pose round_best = best;
    for (const double a : {-dpsi, 0.0, dpsi})
      for (const double b : {-dscale, 0.0, dscale}) {
        if (a == 0.0 && b == 0.0) continue;
        const Pose p = place(wrap_deg(psi_c + a), s_c * (1.0 + b));
        const double l = score(p);
        if (l > best_score) {
          best_score = l;
          round_best = p;
        }
      }
    best = round_best;
    dpsi *= 0.5;
    dscale *= 0.5;
  }
  const LikelihoodTerms t = likelihood.evaluate(best, joints, slot);
  out.pose = best;
  out.iou = likelihood.silhouette_iou(t);
  return out.iou >= params_.min_iou;
}

}  // namespace handcap
