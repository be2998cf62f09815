#include "engine/filter/hand_likelihood.hpp"

#include <algorithm>
#include <cmath>

#include "engine/model/hand_raster.hpp"
#include "kernels/raster/raster_index.hpp"

namespace handcap {

namespace {
constexpr int kPrimitives = kPatches + 1;  // palm + patches

// Fixed-point coordinate of the edge-search kernel, rounded half away from
// zero as std::lround does, without its library call (|v| is far below 2^31
// here: image coordinates and unit normals times kFixedOne).
inline int32_t to_fixed(double v) noexcept {
  const double f = v * kernels::kFixedOne;
  return static_cast<int32_t>(f >= 0.0 ? f + 0.5 : f - 0.5);
}

// Image point to raster coordinates (pixel centres of a 1/scale raster).
inline void to_raster(const Eigen::Vector2d& img, double inv_scale, float& rx, float& ry) noexcept {
  rx = static_cast<float>((img.x() + 0.5) * inv_scale - 0.5);
  ry = static_cast<float>((img.y() + 0.5) * inv_scale - 0.5);
}

// Painter's keys: the depth of each primitive (palm, then the patches), the
// mean over its corners; larger is farther. Also each patch's projected
// corners into `quads`.
void depth_keys(const Pose& pose, const std::vector<Eigen::Vector3d>& palm3, const HandGeometry& geometry,
                std::array<std::array<Eigen::Vector2d, 4>, kPatches>& quads,
                std::array<double, kPrimitives>& key) noexcept {
  double palm_depth = 0.0;
  for (const auto& p : palm3) palm_depth += depth(pose, p);
  key[0] = palm_depth / static_cast<double>(std::max<size_t>(1, palm3.size()));
  for (int p = 0; p < kPatches; ++p) {
    const PatchGeometry& g = geometry.patches[p];
    double z = 0.0;
    for (int c = 0; c < 4; ++c) {
      quads[p][c] = project(pose, g.corners[c]);
      z += depth(pose, g.corners[c]);
    }
    key[p + 1] = 0.25 * z;
  }
}

// Paints primitive `prim` (0 the palm, p + 1 patch p, from its projected
// corners in `quads`) into `raster`; xs, ys hold the palm's vertex count.
void fill_primitive(const Pose& pose, const std::vector<Eigen::Vector3d>& palm3,
                    const std::array<std::array<Eigen::Vector2d, 4>, kPatches>& quads, double inv_scale,
                    std::vector<float>& xs, std::vector<float>& ys, int prim, kernels::LabelRaster& raster) noexcept {
  if (prim == 0) {
    for (size_t k = 0; k < palm3.size(); ++k) to_raster(project(pose, palm3[k]), inv_scale, xs[k], ys[k]);
    raster.fill(xs.data(), ys.data(), static_cast<int>(palm3.size()), kPalmLabel);
  } else {
    const int p = prim - 1;
    for (int c = 0; c < 4; ++c) to_raster(quads[p][c], inv_scale, xs[c], ys[c]);
    raster.fill(xs.data(), ys.data(), 4, patch_label(p));
  }
}

// order[0..n) sorted far to near by key[order[i]]: a stable insertion sort
// (at most 16 primitives), so equal depths keep their index order.
void sort_far_to_near(int* order, int n, const double* key) noexcept {
  for (int i = 1; i < n; ++i) {
    const int v = order[i];
    int j = i - 1;
    while (j >= 0 && key[order[j]] < key[v]) {
      order[j + 1] = order[j];
      --j;
    }
    order[j + 1] = v;
  }
}

// The silhouette terms of eq. 8 (area) and of the overlap extension, from
// t.model_area and t.overlap_area.
void set_silhouette_terms(LikelihoodTerms& t, int image_area, const LikelihoodParams& params) noexcept {
  // A frame without silhouette says nothing about the hand's shape (the
  // tracker calls such a frame hand-less unless keypoints say otherwise).
  if (image_area <= 0) {
    t.area = t.overlap = 0.0;
    return;
  }
  const double sigma_a = std::max(1.0, params.sigma_area_frac * image_area);
  const double da = static_cast<double>(image_area - t.model_area);
  t.area = -da * da / (2.0 * sigma_a * sigma_a);
  t.overlap = -params.overlap_weight * static_cast<double>(image_area + t.model_area - 2 * t.overlap_area);
}
}  // namespace

void HandLikelihood::configure(const HandModel& model, int width, int height, const LikelihoodParams& params,
                               int slots) {
  model_ = model;
  params_ = params;
  params_.edge.half_length = std::clamp(params_.edge.half_length, 1, kernels::kEdgeSearchMaxHalfLength);
  params_.raster_scale = std::clamp(params_.raster_scale, 1, 8);
  params_.points_per_lateral = std::clamp(params_.points_per_lateral, 1, 16);
  params_.points_per_tip = std::clamp(params_.points_per_tip, 0, 8);
  params_.points_per_joint = std::clamp(params_.points_per_joint, 0, 8);
  width_ = width;
  height_ = height;
  low_w_ = (width + params_.raster_scale - 1) / params_.raster_scale;
  low_h_ = (height + params_.raster_scale - 1) / params_.raster_scale;
  palm3_.clear();
  for (const auto& p : model.palm_polygon) palm3_.emplace_back(p.x(), p.y(), 0.0);
  taps_.assign(2 * kernels::kEdgeSearchMaxHalfLength + 1, 0.f);
  kernels::edge_search_tap_weights(params_.edge, taps_.data());
  edge_map_.allocate(width, height, params_.edge.half_length + 2);
  low_silhouette_.assign(static_cast<size_t>(low_w_) * low_h_, 0);
  edge_box_ = low_box_ = kernels::PixelBox{};
  const int max_points =
      kPatches * 2 * params_.points_per_lateral + kFingers * (params_.points_per_tip + 2 * params_.points_per_joint);
  scratch_.resize(static_cast<size_t>(std::max(1, slots)));
  for (auto& s : scratch_) {
    s.raster.configure(low_w_, low_h_);
    s.own.configure(low_w_, low_h_);
    s.points.reserve(max_points);
    s.xs.assign(std::max<size_t>(palm3_.size(), 4), 0.f);
    s.ys.assign(s.xs.size(), 0.f);
  }
}

void HandLikelihood::prepare_frame(const kernels::EdgeMaps& maps) noexcept {
  // Edge strengths: 1 at edge pixels of this frame's region of interest.
  if (!edge_box_.empty()) edge_map_.clear_box(edge_box_.x0, edge_box_.y0, edge_box_.x1, edge_box_.y1);
  edge_box_ = maps.roi;
  if (!edge_box_.empty() && maps.width == width_ && maps.height == height_) {
    for (int y = edge_box_.y0; y <= edge_box_.y1; ++y) {
      float* out = edge_map_.row(y);
      const uint8_t* in = maps.edge.data() + maps.index(0, y);
      for (int x = edge_box_.x0; x <= edge_box_.x1; ++x) out[x] = in[x] ? 1.0f : 0.0f;
    }
  } else {
    edge_box_ = kernels::PixelBox{};
  }
  // Silhouette at the raster's resolution: a low-resolution pixel is inside
  // when at least half of the image pixels it covers are.
  const int S = params_.raster_scale;
  if (!low_box_.empty())
    for (int y = low_box_.y0; y <= low_box_.y1; ++y)
      std::fill_n(low_silhouette_.begin() + static_cast<size_t>(y) * low_w_ + low_box_.x0, low_box_.x1 - low_box_.x0 + 1, 0);
  image_area_ = 0;
  low_box_ = kernels::PixelBox{};
  const kernels::PixelBox& sb = maps.silhouette_box;
  if (sb.empty() || maps.width != width_ || maps.height != height_) return;
  low_box_ = {sb.x0 / S, sb.y0 / S, std::min(low_w_ - 1, sb.x1 / S), std::min(low_h_ - 1, sb.y1 / S)};
  const int half = (S * S + 1) / 2;
  for (int ly = low_box_.y0; ly <= low_box_.y1; ++ly) {
    uint8_t* out = low_silhouette_.data() + static_cast<size_t>(ly) * low_w_;
    const uint8_t* in = maps.silhouette.data() + maps.index(0, ly * S);
    // The frame may cut the last row and column of blocks: the bounds are
    // taken once per block instead of tested per pixel.
    const int rows = std::min(S, height_ - ly * S);
    for (int lx = low_box_.x0; lx <= low_box_.x1; ++lx) {
      const int x0 = lx * S, cols = std::min(S, width_ - x0);
      int on = 0;
      for (int dy = 0; dy < rows; ++dy) {
        const uint8_t* row = in + static_cast<size_t>(dy) * maps.width + x0;
        for (int dx = 0; dx < cols; ++dx) on += row[dx] != 0;
      }
      out[lx] = on >= half;
      image_area_ += on >= half;
    }
  }
}

void HandLikelihood::rasterize(const Pose& pose, Scratch& s) noexcept {
  std::array<double, kPrimitives> key{};
  depth_keys(pose, palm3_, s.geometry, s.quads, key);
  std::array<int, kPrimitives> order{};
  for (int i = 0; i < kPrimitives; ++i) order[i] = i;
  sort_far_to_near(order.data(), kPrimitives, key.data());
  s.raster.clear();
  const double inv = 1.0 / params_.raster_scale;
  for (int i = 0; i < kPrimitives; ++i) fill_primitive(pose, palm3_, s.quads, inv, s.xs, s.ys, order[i], s.raster);
}


template <class LabelAt>
void HandLikelihood::add_segment_points(Scratch& s, const Eigen::Vector2d& a, const Eigen::Vector2d& b,
                                        const Eigen::Vector2d& inward, uint8_t label, int count,
                                        double full_length_px, LabelAt&& label_at) noexcept {
  const Eigen::Vector2d ab = b - a;
  const double len = ab.norm();
  // Foreshortening weight of this segment's points (LikelihoodParams::length_weighted_points).
  const float weight = params_.length_weighted_points && full_length_px > 1e-9
                           ? static_cast<float>(std::min(1.0, len / full_length_px))
                           : 1.0f;
  auto& pts = s.points;
  const Eigen::Vector2d dir = len > 1e-9 ? Eigen::Vector2d(ab / len) : Eigen::Vector2d(1.0, 0.0);
  const Eigen::Vector2d normal(-dir.y(), dir.x());
  // Probe for the occlusion map: a little inside the patch, about one raster pixel.
  const double in_norm = inward.norm();
  const Eigen::Vector2d probe_step =
      in_norm > 1e-9 ? Eigen::Vector2d(inward / in_norm * (0.9 * params_.raster_scale)) : Eigen::Vector2d::Zero();
  const double inv = 1.0 / params_.raster_scale;
  for (int i = 0; i < count; ++i) {
    const int k = pts.count;
    if (k >= pts.capacity()) return;
    const Eigen::Vector2d q = a + ((i + 0.5) / count) * ab;
    bool visible = len >= 2.0 && q.x() >= 0 && q.y() >= 0 && q.x() <= width_ - 1 && q.y() <= height_ - 1;
    if (visible) {
      const Eigen::Vector2d probe = q + probe_step;
      const int rx = kernels::floor_saturated((probe.x() + 0.5) * inv);
      const int ry = kernels::floor_saturated((probe.y() + 0.5) * inv);
      visible = label_at(rx, ry) == label;
    }
    if (visible) {
      pts.x[k] = to_fixed(q.x());
      pts.y[k] = to_fixed(q.y());
      pts.nx[k] = to_fixed(normal.x());
      pts.ny[k] = to_fixed(normal.y());
      pts.visible[k] = weight;
    } else {
      pts.x[k] = pts.y[k] = pts.nx[k] = pts.ny[k] = 0;
      pts.visible[k] = 0.0f;
    }
    ++pts.count;
  }
}

template <class LabelAt>
void HandLikelihood::add_finger_points(Scratch& s, int f, double pose_scale, LabelAt&& label_at) noexcept {
  for (int k = 0; k < kPatchesPerFinger; ++k) {
    const int p = patch_index(f, k);
    const auto& q = s.quads[p];
    const PatchGeometry& g = s.geometry.patches[p];
    const uint8_t label = patch_label(p);
    // Unforeshortened image lengths: laterals along the patch, ends across it.
    const double lateral_px = pose_scale * (g.end - g.start).norm();
    const double end_px = pose_scale * g.width;
    add_segment_points(s, q[0], q[1], q[3] - q[0], label, params_.points_per_lateral, lateral_px, label_at);
    add_segment_points(s, q[3], q[2], q[0] - q[3], label, params_.points_per_lateral, lateral_px, label_at);
    if (k == kPatchesPerFinger - 1 && params_.points_per_tip > 0)
      add_segment_points(s, q[1], q[2], q[0] - q[1], label, params_.points_per_tip, end_px, label_at);
    else if (k < kPatchesPerFinger - 1 && params_.points_per_joint > 0)
      add_segment_points(s, q[1], q[2], q[0] - q[1], label, params_.points_per_joint, end_px, label_at);
  }
}

void HandLikelihood::begin_finger(const Pose& pose, const JointAngles& joints, int finger, int slot) noexcept {
  Scratch& s = scratch_[static_cast<size_t>(slot)];
  s.finger = finger;
  forward_kinematics(model_, joints, s.geometry);
  // The same painter's keys and order as rasterize(), without the finger.
  std::array<double, kPrimitives> key{};
  depth_keys(pose, palm3_, s.geometry, s.quads, key);
  s.key_of_label[kPalmLabel] = key[0];
  s.prim_of_label[kPalmLabel] = 0;
  for (int p = 0; p < kPatches; ++p) {
    s.key_of_label[patch_label(p)] = key[p + 1];
    s.prim_of_label[patch_label(p)] = p + 1;
  }
  std::array<int, kPrimitives> order{};
  int n = 0;
  for (int i = 0; i < kPrimitives; ++i)
    if (i == 0 || (i - 1) / kPatchesPerFinger != finger) order[n++] = i;  // patch_index(f, k) = f * 3 + k
  sort_far_to_near(order.data(), n, key.data());
  s.raster.clear();
  const double inv = 1.0 / params_.raster_scale;
  for (int i = 0; i < n; ++i) fill_primitive(pose, palm3_, s.quads, inv, s.xs, s.ys, order[i], s.raster);
  s.raster.count(low_silhouette_.data(), s.rest_area, s.rest_overlap);
}

void HandLikelihood::finish_edge_terms(Scratch& s, LikelihoodTerms& t) const noexcept {
  s.points.finish();
  for (int i = 0; i < s.points.count; ++i) {
    t.visible_points += s.points.visible[i] != 0.f;
    t.visible_weight += s.points.visible[i];
  }
  // sum_k w_k log p^e_k (kernel) minus the per-point cost, weighted alike.
  t.edge = kernels::edge_log_likelihood(edge_map_.view(), s.points, taps_.data(), params_.edge.half_length,
                                        params_.edge.clutter_gain, nullptr);
  t.edge -= params_.point_cost * t.visible_weight;
}

LikelihoodTerms HandLikelihood::evaluate_finger(const Pose& pose, const JointAngles& joints, int slot) noexcept {
  Scratch& s = scratch_[static_cast<size_t>(slot)];
  const int f = s.finger;
  LikelihoodTerms t;
  if (f < 0 || f >= kFingers) return t;
  // Only this finger moved since begin_finger(); only its geometry is read below.
  forward_kinematics_finger(model_, joints, f, s.geometry);
  // The finger's patches in their own painter's order (far to near, stable).
  std::array<int, kPatchesPerFinger> order{};
  std::array<double, kPatchesPerFinger> key{};
  for (int k = 0; k < kPatchesPerFinger; ++k) {
    const int p = patch_index(f, k);
    const PatchGeometry& g = s.geometry.patches[p];
    double z = 0.0;
    for (int c = 0; c < 4; ++c) {
      s.quads[p][c] = project(pose, g.corners[c]);
      z += depth(pose, g.corners[c]);
    }
    key[k] = 0.25 * z;
    s.key_of_label[patch_label(p)] = key[k];
    order[k] = k;
  }
  sort_far_to_near(order.data(), kPatchesPerFinger, key.data());
  s.own.clear();
  const double inv = 1.0 / params_.raster_scale;
  for (int i = 0; i < kPatchesPerFinger; ++i)
    fill_primitive(pose, palm3_, s.quads, inv, s.xs, s.ys, patch_index(f, order[i]) + 1, s.own);
  // Union with the rest of the hand: A_M = |rest| + |own \ rest|.
  int added = 0, added_overlap = 0;
  s.own.count_not_in(s.raster, low_silhouette_.data(), added, added_overlap);
  t.model_area = s.rest_area + added;
  t.overlap_area = s.rest_overlap + added_overlap;
  set_silhouette_terms(t, image_area_, params_);

  // The label the full painter's raster would hold: the finger's patch where
  // it is painted over the rest of the hand, the rest's label otherwise.
  const auto label_at = [&s](int rx, int ry) -> uint8_t {
    const uint8_t mine = s.own.at_clamped(rx, ry);
    const uint8_t rest = s.raster.at_clamped(rx, ry);
    if (mine == 0) return rest;
    if (rest == 0) return mine;
    return painted_over(s.key_of_label[mine], s.prim_of_label[mine], s.key_of_label[rest], s.prim_of_label[rest])
               ? mine
               : rest;
  };
  s.points.count = 0;
  add_finger_points(s, f, pose.s, label_at);
  finish_edge_terms(s, t);
  t.keypoints = keypoint_term(pose, s.geometry, 1u << f);
  t.total = params_.image_weight * (t.edge + t.area + t.overlap) + t.keypoints;
  return t;
}

LikelihoodTerms HandLikelihood::evaluate(const Pose& pose, const JointAngles& joints, int slot,
                                         uint32_t finger_mask) noexcept {
  Scratch& s = scratch_[static_cast<size_t>(slot)];
  forward_kinematics(model_, joints, s.geometry);
  rasterize(pose, s);

  LikelihoodTerms t;
  // Silhouette terms.
  s.raster.count(low_silhouette_.data(), t.model_area, t.overlap_area);
  set_silhouette_terms(t, image_area_, params_);

  // Edge terms on the laterals (and fingertip ends) of the patches.
  s.points.count = 0;
  const auto label_at = [&s](int rx, int ry) { return s.raster.at_clamped(rx, ry); };
  for (int f = 0; f < kFingers; ++f)
    if (finger_mask & (1u << f)) add_finger_points(s, f, pose.s, label_at);
  finish_edge_terms(s, t);
  t.keypoints = keypoint_term(pose, s.geometry, finger_mask);
  t.total = params_.image_weight * (t.edge + t.area + t.overlap) + t.keypoints;
  return t;
}

void HandLikelihood::set_keypoints(const KeypointObservation* kp) noexcept {
  have_keypoints_ = kp != nullptr && kp->hand && params_.keypoint_weight > 0;
  if (!have_keypoints_) return;
  kp_uv_ = kp->uv;
  kp_weight_ = kp->weight;
}

double HandLikelihood::keypoint_term(const Pose& pose, const HandGeometry& g, uint32_t mask) const noexcept {
  if (!have_keypoints_) return 0.0;
  const double inv_var = 1.0 / (params_.keypoint_sigma_px * params_.keypoint_sigma_px);
  double sum = 0.0;
  auto add = [&](int k) {
    const double w = kp_weight_[static_cast<size_t>(k)];
    if (!(w > 0)) return;
    const double d2 = (project(pose, g.keypoints[static_cast<size_t>(k)]) - kp_uv_[static_cast<size_t>(k)]).squaredNorm();
    sum += w * std::log1p(d2 * inv_var);
  };
  add(0);
  for (int f = 0; f < kFingers; ++f) {
    add(1 + 4 * f);  // the finger's base: fixed by the pose alone
    if (mask & (1u << f))
      for (int k = 2; k <= 4; ++k) add(k + 4 * f);
  }
  return -params_.keypoint_weight * sum;
}

void HandLikelihood::find_fingertips(const Pose& pose, const JointAngles& joints, int slot,
                                     std::array<Eigen::Vector2d, kFingers>& tips,
                                     std::array<bool, kFingers>& found) noexcept {
  Scratch& s = scratch_[static_cast<size_t>(slot)];
  forward_kinematics(model_, joints, s.geometry);
  rasterize(pose, s);
  const kernels::PaddedEdgeMap map = edge_map_.view();
  const int L = params_.edge.half_length;
  const double inv = 1.0 / params_.raster_scale;
  for (int f = 0; f < kFingers; ++f) {
    const PatchGeometry& g = s.geometry.patches[patch_index(f, 2)];
    const Eigen::Vector2d tip = project(pose, g.end);
    const Eigen::Vector2d base = project(pose, g.start);
    tips[f] = tip;
    found[f] = false;
    const Eigen::Vector2d axis = tip - base;
    const double len = axis.norm();
    if (len < 3.0) continue;  // distal patch seen end-on: no tip edge to find
    const Eigen::Vector2d dir = axis / len;
    const Eigen::Vector2d probe = tip - dir * (1.5 * params_.raster_scale);
    if (s.raster.at_clamped(kernels::floor_saturated((probe.x() + 0.5) * inv),
                            kernels::floor_saturated((probe.y() + 0.5) * inv)) != patch_label(patch_index(f, 2)))
      continue;  // the tip is hidden
    int best = L + 1;
    for (int d = 0; d <= L && best > L; ++d)
      for (int sign : {1, -1}) {
        const int dd = sign * d;
        const int x = kernels::round_saturated(tip.x() + dd * dir.x());
        const int y = kernels::round_saturated(tip.y() + dd * dir.y());
        if (x < 0 || y < 0 || x >= width_ || y >= height_) continue;
        if (map.data[(y + map.pad) * map.stride + x + map.pad] > 0.f) {
          best = dd;
          break;
        }
      }
    if (best <= L) {
      tips[f] = tip + best * dir;
      found[f] = true;
    }
  }
}

}  // namespace handcap
