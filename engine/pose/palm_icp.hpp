// Iterative closest point on the palm contour (paper section 3.2, eq. 2): the
// palm polygon of the hand model, sampled into N chained points with outward
// normals, is projected with the current pose; each point is matched to an
// image edge pixel within a gate (w_j = 0 beyond it, or when the caller marks
// the point unusable); the pose is re-solved from the matches with the planar
// method of section 3.1 (planar_pose.hpp); repeat until the projected contour
// stops moving or an iteration cap is reached (bounded latency).
//
// Section 5 warns that "part of the index and little finger edge points will
// often be confused as palm edge points": contour points next to a finger, or
// covered by one, have no palm edge in the image. The caller passes a usable
// flag per contour point, e.g. from contour_usability_from_labels() on a label
// raster of the current full-hand estimate.
//
// Ownership: PalmIcp owns its buffers (sized in configure); run() borrows the
// EdgeMaps and the flags for the duration of the call.
#pragma once

#include <cstdint>
#include <vector>

#include <Eigen/Core>

#include "engine/model/hand_model.hpp"
#include "engine/model/hand_raster.hpp"
#include "engine/pose/planar_pose.hpp"
#include "kernels/edges/edge_maps.hpp"
#include "kernels/raster/depth_raster.hpp"

namespace handcap {

// The palm contour of the model as chained sample points (hand frame, z = 0).
struct PalmContour {
  std::vector<Eigen::Vector2d> points;   // mm
  std::vector<Eigen::Vector2d> normals;  // outward unit normal in the palm plane
  std::vector<int> edge;                 // polygon edge (from vertex k to k+1) of each point
  int size() const { return static_cast<int>(points.size()); }
};

// Samples every polygon edge at about `spacing_mm` (at least one point per
// edge, at the middle of equal sub-segments, so no point sits on a corner where
// the normal is undefined). The polygon is counter-clockwise (formats.md 2);
// a clockwise one is handled too (normals point away from the interior).
// Throws std::invalid_argument for fewer than 3 vertices or spacing <= 0
// (start-up only).
PalmContour sample_palm_contour(const std::vector<Eigen::Vector2d>& polygon, double spacing_mm);

// How a projected contour point finds its image edge.
enum class EdgeMatching : uint8_t {
  kNearestEdge,   // EdgeMaps::nearest at the point (the classic ICP closest point)
  kNormalSearch,  // first edge pixel along the projected normal, alternating sides
};

// How each ICP iteration re-solves the pose from the matches.
enum class IcpSolver : uint8_t {
  // Normal distance of each projected contour point to its match's edge line,
  // minimised over the affine map (fit_planar_affine_point_to_line), then the
  // Appendix. A straight outline may slide along itself, so the weakly
  // constrained directions (palm length when the fingers hide its top edge)
  // converge instead of being pinned by stale point pairs. Default.
  kPointToLine,
  // Paper 3.1 on point pairs: contour point <-> matched edge pixel.
  kFactorization,
  // Paper 3.1 with the foot of the matched pixel on the projected normal as
  // the target (removes the along-contour component of the pixel offset).
  kFactorizationFoot,
};

struct PalmIcpParams {
  double contour_spacing_mm = 3.0;
  EdgeMatching matching = EdgeMatching::kNormalSearch;
  double gate_px = 30.0;      // initial match gate; should cover the expected prediction error
  double min_gate_px = 4.0;   // the adaptive gate never shrinks below this
  bool adaptive_gate = true;  // gate <- mean + 3 std of the match distances (Zhang [15])
  // Minimum |cos| between the edge gradient (EdgeMaps gx, gy) and the projected
  // contour normal for a match (0.95: within 18 degrees); 0 disables the check.
  // Rejects finger edges that run across or obliquely near the palm outline
  // (docs/pose.md, "The gates and their defaults").
  double min_orientation_cos = 0.95;
  // Refine each matched edge pixel to the sub-pixel maximum of the gradient
  // magnitude along the gradient (EdgeMaps gx, gy).
  bool subpixel = true;
  IcpSolver solver = IcpSolver::kPointToLine;
  // Tikhonov weight toward the start pose (fit_planar_affine_point_to_line):
  // holds what the visible outline leaves unconstrained at the prediction.
  double point_to_line_damping = 1e-3;
  // Coarse-to-fine: iterate with B restricted to a similarity of the start's B
  // (translation, in-plane turn, scale: the usual prediction errors; tilt kept)
  // until it converges or this many iterations, then the full affine map.
  // 0 disables the coarse stage. kPointToLine only.
  int similarity_iterations = 10;
  int max_iterations = 30;
  double convergence_px = 0.05;   // stop when no projected contour point moved more
  int min_matches = 12;           // fewer matched points: kTooFewMatches
  Factorization factorization = Factorization::kKnownShape;
};

struct IcpReport {
  PoseStatus status = PoseStatus::kNotConfigured;
  PlanarPoseSolution solution;  // last solve: both tilt candidates
  int branch = 0;               // candidate closest to the start rotation (continuity)
  int iterations = 0;
  int matched = 0;              // matched contour points in the last iteration
  int usable = 0;               // contour points the caller allowed
  double mean_residual_px = 0.0;  // mean |target - projection| of the matches, final pose
  double final_gate_px = 0.0;
  double observability = 0.0;   // point_to_line_observability() of the final matches
  bool converged = false;
};

class PalmIcp {
 public:
  // Samples the contour and sizes every buffer (allocates). Throws
  // std::invalid_argument on a bad polygon, image size or parameters.
  void configure(const HandModel& model, int image_width, int image_height, const PalmIcpParams& params);
  bool configured() const noexcept { return configured_; }

  // Runs ICP from `start`. `usable` (may be null: all usable) holds one flag per
  // contour point, non-zero = may be matched. No allocation. On failure the
  // report's solution holds two copies of `start`.
  PoseStatus run(const kernels::EdgeMaps& edges, const Pose& start, const uint8_t* usable,
                 IcpReport& report) noexcept;

  const PalmContour& contour() const noexcept { return contour_; }
  const PalmIcpParams& params() const noexcept { return params_; }
  // Correspondences of the last iteration of run(): per contour point the image
  // target and its weight (0 = unmatched). For kPointToLine and
  // kFactorizationFoot the target is the foot of the edge pixel on the
  // projected normal; for kFactorization the edge pixel itself.
  const Eigen::Vector2d* targets() const noexcept { return targets_.data(); }
  const double* weights() const noexcept { return weights_.data(); }

 private:
  // Matches every usable contour point at `pose`; returns the match count and
  // the mean and standard deviation of the match distances.
  int match(const kernels::EdgeMaps& edges, const Pose& pose, const uint8_t* usable, double gate, double& mean,
            double& stddev) noexcept;

  PalmIcpParams params_;
  PalmContour contour_;
  int width_ = 0, height_ = 0;
  bool configured_ = false;
  std::vector<Eigen::Vector2d> targets_;
  std::vector<Eigen::Vector2d> image_normals_;  // projected contour normal at each match
  std::vector<double> weights_;
  std::vector<double> distances_;
};

// Usable flags for the contour from a label raster of the current full-hand
// estimate drawn with `pose` (HandRasterizer labels: 0 background, 1 palm,
// 2+ patch). A contour point is usable when, `probe_px` image pixels inside it
// along the projected normal, the raster shows palm, and outside it, from
// `probe_px` to `clearance_px`, only background: a finger next to the outline
// (index/little finger side, finger roots) or over it (curled fingers, the
// thumb) hides the palm's edge there, and a finger edge a few pixels outside
// the outline is what ICP would latch onto when the start is that far off.
// Points whose probes leave the raster are unusable. No allocation.
void contour_usability_from_labels(const PalmContour& contour, const kernels::DepthRaster& labels,
                                   const RasterWindow& window, const Pose& pose, double probe_px,
                                   double clearance_px, uint8_t* usable) noexcept;

}  // namespace handcap
