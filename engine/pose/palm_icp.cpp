#include "engine/pose/palm_icp.hpp"

#include <algorithm>
#include <cmath>
#include <stdexcept>

namespace handcap {

PalmContour sample_palm_contour(const std::vector<Eigen::Vector2d>& polygon, double spacing_mm) {
  if (polygon.size() < 3) throw std::invalid_argument("palm polygon needs at least 3 vertices");
  if (!(spacing_mm > 0.0)) throw std::invalid_argument("contour spacing must be > 0");
  const double orientation = polygon_signed_area(polygon) >= 0.0 ? 1.0 : -1.0;
  PalmContour c;
  const int nv = static_cast<int>(polygon.size());
  for (int k = 0; k < nv; ++k) {
    const Eigen::Vector2d a = polygon[k], b = polygon[(k + 1) % nv];
    const Eigen::Vector2d e = b - a;
    const double len = e.norm();
    if (!(len > 0.0)) continue;
    // Counter-clockwise: the interior is on the left of e, the outward normal
    // is e turned clockwise.
    const Eigen::Vector2d normal = orientation * Eigen::Vector2d(e.y(), -e.x()) / len;
    const int count = std::max(1, static_cast<int>(std::lround(len / spacing_mm)));
    for (int j = 0; j < count; ++j) {
      c.points.push_back(a + e * ((j + 0.5) / count));
      c.normals.push_back(normal);
      c.edge.push_back(k);
    }
  }
  if (c.points.size() < 3) throw std::invalid_argument("palm polygon is degenerate");
  return c;
}

void PalmIcp::configure(const HandModel& model, int image_width, int image_height, const PalmIcpParams& params) {
  if (image_width <= 0 || image_height <= 0) throw std::invalid_argument("image size must be positive");
  if (!(params.gate_px > 0.0) || !(params.min_gate_px > 0.0) || params.min_gate_px > params.gate_px)
    throw std::invalid_argument("ICP gate must satisfy 0 < min_gate_px <= gate_px");
  if (params.max_iterations < 1) throw std::invalid_argument("ICP needs at least one iteration");
  if (params.min_matches < 3) throw std::invalid_argument("ICP min_matches must be >= 3");
  params_ = params;
  contour_ = sample_palm_contour(model.palm_polygon, params.contour_spacing_mm);
  width_ = image_width;
  height_ = image_height;
  const std::size_t n = contour_.points.size();
  targets_.assign(n, Eigen::Vector2d::Zero());
  image_normals_.assign(n, Eigen::Vector2d::Zero());
  weights_.assign(n, 0.0);
  distances_.assign(n, 0.0);
  configured_ = true;
}

namespace {

// Affine image of the palm plane under a pose: m = B x + t, B = s A.
struct PlaneMap {
  Eigen::Matrix2d B;
  Eigen::Vector2d t;
  explicit PlaneMap(const Pose& p) : B(p.s * p.R.topLeftCorner<2, 2>()), t(p.tx, p.ty) {}
  Eigen::Vector2d operator()(const Eigen::Vector2d& x) const { return B * x + t; }
  // Image normal of the contour at a point with model normal n: perpendicular
  // to the image of the tangent, on the side of the image of n (an affine map
  // does not preserve normals). False when the tangent projects to nothing.
  bool normal(const Eigen::Vector2d& n, Eigen::Vector2d& out) const {
    const Eigen::Vector2d T = B * Eigen::Vector2d(-n.y(), n.x());
    const double len = T.norm();
    if (!(len > 1e-9)) return false;
    out = Eigen::Vector2d(T.y(), -T.x()) / len;
    if (out.dot(B * n) < 0.0) out = -out;
    return true;
  }
};

bool orientation_agrees(const kernels::EdgeMaps& e, std::size_t idx, const Eigen::Vector2d& n, double min_cos) {
  if (min_cos <= 0.0) return true;
  const double gx = e.gx[idx], gy = e.gy[idx];
  const double g2 = gx * gx + gy * gy;
  if (!(g2 > 0.0)) return false;
  const double c = gx * n.x() + gy * n.y();
  return c * c >= min_cos * min_cos * g2;  // |cos| >= min_cos, polarity free
}

double gradient_magnitude(const kernels::EdgeMaps& e, int x, int y) {
  const std::size_t i = e.index(x, y);
  return std::hypot(static_cast<double>(e.gx[i]), static_cast<double>(e.gy[i]));
}

// Sub-pixel position of an edge pixel: the vertex of the parabola through the
// gradient magnitude at the pixel and its two neighbours along the gradient
// (the usual refinement of a Canny maximum). Without it the targets move in
// whole pixels and ICP dithers between neighbouring fixed points.
Eigen::Vector2d subpixel_edge(const kernels::EdgeMaps& e, const Eigen::Vector2d& q) {
  const int x = static_cast<int>(q.x()), y = static_cast<int>(q.y());
  if (x < 1 || y < 1 || x >= e.width - 1 || y >= e.height - 1) return q;
  const std::size_t i = e.index(x, y);
  const double gx = e.gx[i], gy = e.gy[i];
  const double gm = std::hypot(gx, gy);
  if (!(gm > 0.0)) return q;
  const Eigen::Vector2d u(gx / gm, gy / gm);
  // Neighbour pixel along u (8-neighbourhood) and the distance to it along u.
  const int dx = static_cast<int>(std::lround(u.x())), dy = static_cast<int>(std::lround(u.y()));
  const double step = dx * u.x() + dy * u.y();
  if (!(step > 0.0)) return q;
  const double g_plus = gradient_magnitude(e, x + dx, y + dy), g_minus = gradient_magnitude(e, x - dx, y - dy);
  const double curvature = g_plus - 2.0 * gm + g_minus;
  if (!(curvature < 0.0)) return q;  // not a maximum along u
  const double offset = std::clamp(0.5 * (g_minus - g_plus) / curvature, -0.5, 0.5) * step;
  return q + offset * u;
}

}  // namespace

int PalmIcp::match(const kernels::EdgeMaps& edges, const Pose& pose, const uint8_t* usable, double gate,
                   double& mean, double& stddev) noexcept {
  const PlaneMap map(pose);
  const int n = contour_.size();
  int matched = 0;
  double sum = 0.0, sum2 = 0.0;
  const int steps = static_cast<int>(std::ceil(gate));
  for (int j = 0; j < n; ++j) {
    weights_[j] = 0.0;
    if (usable && !usable[j]) continue;
    const Eigen::Vector2d p = map(contour_.points[j]);
    Eigen::Vector2d nrm;
    if (!std::isfinite(p.x()) || !std::isfinite(p.y()) || !map.normal(contour_.normals[j], nrm)) continue;
    bool found = false;
    Eigen::Vector2d q;
    if (params_.matching == EdgeMatching::kNearestEdge) {
      const long px = std::lround(p.x()), py = std::lround(p.y());
      if (px < 0 || py < 0 || px >= width_ || py >= height_) continue;
      const int32_t near = edges.nearest[edges.index(static_cast<int>(px), static_cast<int>(py))];
      if (near < 0) continue;
      q = Eigen::Vector2d(near % width_, near / width_);
      found = (q - p).norm() <= gate && orientation_agrees(edges, static_cast<std::size_t>(near), nrm,
                                                           params_.min_orientation_cos);
    } else {
      // Offsets 0, +h, -h, +2h, -2h, ... along the normal with h = 1/2 px (a
      // diagonal one-pixel edge is only 0.7 px thick along its normal): the
      // first edge pixel with an agreeing gradient is the closest along it.
      for (int k = 0; k <= 4 * steps && !found; ++k) {
        const double o = (k & 1) ? 0.25 * (k + 1) : -0.25 * k;
        if (std::abs(o) > gate) continue;
        const Eigen::Vector2d s = p + o * nrm;
        const long px = std::lround(s.x()), py = std::lround(s.y());
        if (px < 0 || py < 0 || px >= width_ || py >= height_) continue;
        const std::size_t idx = edges.index(static_cast<int>(px), static_cast<int>(py));
        if (edges.edge[idx] == 0 || !orientation_agrees(edges, idx, nrm, params_.min_orientation_cos)) continue;
        q = Eigen::Vector2d(static_cast<double>(px), static_cast<double>(py));
        found = true;
      }
    }
    if (!found) continue;
    if (params_.subpixel) q = subpixel_edge(edges, q);
    const Eigen::Vector2d dq = q - p;
    double dist;
    image_normals_[j] = nrm;
    if (params_.solver != IcpSolver::kFactorization) {
      const double along = dq.dot(nrm);
      targets_[j] = p + along * nrm;
      dist = std::abs(along);
    } else {
      targets_[j] = q;
      dist = dq.norm();
    }
    weights_[j] = 1.0;  // eq. (2): w_j = 1 for a match
    distances_[j] = dist;
    sum += dist;
    sum2 += dist * dist;
    ++matched;
  }
  mean = matched > 0 ? sum / matched : 0.0;
  stddev = matched > 0 ? std::sqrt(std::max(0.0, sum2 / matched - mean * mean)) : 0.0;
  return matched;
}

PoseStatus PalmIcp::run(const kernels::EdgeMaps& edges, const Pose& start, const uint8_t* usable,
                        IcpReport& report) noexcept {
  report = IcpReport{};
  report.solution.candidates = {start, start};
  if (!configured_) return report.status = PoseStatus::kNotConfigured;
  const std::size_t pixels = static_cast<std::size_t>(width_) * static_cast<std::size_t>(height_);
  // The nearest-edge map exists only when the edge stage computes the
  // distance transform, which only nearest-edge matching needs.
  const bool need_nearest = params_.matching == EdgeMatching::kNearestEdge;
  if (edges.width != width_ || edges.height != height_ || edges.edge.size() != pixels ||
      (need_nearest && edges.nearest.size() != pixels) || edges.gx.size() != pixels || edges.gy.size() != pixels)
    return report.status = PoseStatus::kBadInput;
  if (!start.R.allFinite() || !std::isfinite(start.s) || !std::isfinite(start.tx) || !std::isfinite(start.ty) ||
      !(start.s > 0.0))
    return report.status = PoseStatus::kNonFinite;
  const int n = contour_.size();
  for (int j = 0; j < n; ++j) report.usable += (!usable || usable[j]) ? 1 : 0;

  Pose pose = start;
  const PlaneMap anchor(start);
  double gate = params_.gate_px;
  PlanarPoseSolution sol;
  bool have_solution = false;
  bool coarse_stage = params_.solver == IcpSolver::kPointToLine && params_.similarity_iterations > 0;
  int coarse_done = 0;
  for (int it = 0; it < params_.max_iterations; ++it) {
    double mean = 0.0, stddev = 0.0;
    const int matched = match(edges, pose, usable, gate, mean, stddev);
    report.iterations = it + 1;
    if (matched < params_.min_matches) {
      if (!have_solution) {
        report.matched = matched;
        return report.status = PoseStatus::kTooFewMatches;
      }
      break;  // keep the last good estimate (its matches are overwritten: re-match below)
    }
    PoseStatus st;
    const bool coarse = coarse_stage;
    if (params_.solver == IcpSolver::kPointToLine) {
      // The objective is linear in the map, so each solve is exact for its
      // matches; the damping anchors it at the start (the prediction): a
      // direction the visible outline does not constrain stays there instead
      // of drifting with the matching noise over the iterations.
      AffineFit fit;
      st = coarse ? fit_planar_similarity_point_to_line(contour_.points.data(), image_normals_.data(),
                                                        targets_.data(), weights_.data(), n, anchor.B, anchor.t,
                                                        params_.point_to_line_damping, fit)
                  : fit_planar_affine_point_to_line(contour_.points.data(), image_normals_.data(), targets_.data(),
                                                    weights_.data(), n, anchor.B, anchor.t,
                                                    params_.point_to_line_damping, fit);
      if (st == PoseStatus::kOk) st = planar_pose_from_fit(fit, sol);
    } else {
      st = solve_planar_pose(contour_.points.data(), targets_.data(), weights_.data(), n, sol,
                             params_.factorization);
    }
    if (st != PoseStatus::kOk) {
      if (!have_solution) {
        report.matched = matched;
        return report.status = st;
      }
      break;
    }
    have_solution = true;
    report.matched = matched;
    report.solution = sol;
    // Within ICP the branch does not matter (both candidates project the palm
    // identically); follow the one closest to the current rotation.
    const Pose next = sol.candidates[closest_candidate(sol.candidates, pose.R)];
    // Largest image motion of a contour point between iterations.
    const PlaneMap before(pose), after(next);
    double motion = 0.0;
    for (int j = 0; j < n; ++j) motion = std::max(motion, (after(contour_.points[j]) - before(contour_.points[j])).norm());
    pose = next;
    if (params_.adaptive_gate) gate = std::clamp(mean + 3.0 * stddev, params_.min_gate_px, params_.gate_px);
    if (coarse) {
      ++coarse_done;
      if (motion < params_.convergence_px || coarse_done >= params_.similarity_iterations) coarse_stage = false;
      continue;
    }
    if (motion < params_.convergence_px) {
      report.converged = true;
      break;
    }
  }
  report.final_gate_px = gate;
  // If the loop stopped on a failed match/solve, the target buffers belong to
  // that attempt: re-match at the final pose so targets()/weights() describe it.
  if (!report.converged && report.matched > 0) {
    double mean = 0.0, stddev = 0.0;
    const int m = match(edges, pose, usable, gate, mean, stddev);
    if (m >= 3) report.matched = m;
  }
  const PlaneMap final_map(pose);
  double res = 0.0;
  int cnt = 0;
  for (int j = 0; j < n; ++j) {
    if (!(weights_[j] > 0.0)) continue;
    const Eigen::Vector2d d = final_map(contour_.points[j]) - targets_[j];
    res += params_.solver == IcpSolver::kPointToLine ? std::abs(d.dot(image_normals_[j])) : d.norm();
    ++cnt;
  }
  report.mean_residual_px = cnt > 0 ? res / cnt : 0.0;
  report.observability =
      point_to_line_observability(contour_.points.data(), image_normals_.data(), weights_.data(), n);
  report.branch = closest_candidate(report.solution.candidates, start.R);
  return report.status = PoseStatus::kOk;
}

void contour_usability_from_labels(const PalmContour& contour, const kernels::DepthRaster& labels,
                                   const RasterWindow& window, const Pose& pose, double probe_px,
                                   double clearance_px, uint8_t* usable) noexcept {
  const PlaneMap map(pose);
  const int w = labels.width(), h = labels.height();
  auto label_at = [&](const Eigen::Vector2d& img, int& out) {
    const Eigen::Vector2d r = window.to_raster(img);
    const long x = std::lround(r.x()), y = std::lround(r.y());
    if (x < 0 || y < 0 || x >= w || y >= h) return false;
    out = labels.label_at(static_cast<int>(x), static_cast<int>(y));
    return true;
  };
  // Outside samples every raster pixel (at most 1 image px) up to the clearance.
  const double step = std::min(1.0, window.scale);
  for (int j = 0; j < contour.size(); ++j) {
    usable[j] = 0;
    const Eigen::Vector2d p = map(contour.points[j]);
    Eigen::Vector2d nrm;
    if (!map.normal(contour.normals[j], nrm)) continue;
    int inside = 0;
    if (!label_at(p - probe_px * nrm, inside) || inside != kPalmLabel) continue;
    bool clear = true;
    for (double o = probe_px; clear; o += step) {
      const double at = std::min(o, std::max(probe_px, clearance_px));
      int outside = 0;
      if (!label_at(p + at * nrm, outside) || outside != 0) clear = false;
      if (at >= clearance_px) break;
    }
    usable[j] = clear ? 1 : 0;
  }
}

}  // namespace handcap
