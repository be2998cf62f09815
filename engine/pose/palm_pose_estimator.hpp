// Global hand pose from the palm (paper section 3) with extra points (section
// 5): the facade the tracker calls once or twice per frame.
//
//   1. ICP on the palm contour against the frame's edges (palm_icp.hpp), from
//      the tracker's prediction, with per-point usable flags (given, or derived
//      from a label raster of the current full-hand estimate);
//   2. the planar solution has two tilt candidates (planar_pose.hpp). With
//      extra points (fingertips found by the finger tracker: 3-D points of the
//      hand frame, off the palm plane in general, and their image positions)
//      both are refined on palm matches + extra points (pose_refine.hpp) and
//      the one with the lower cost is kept; without them, or when the extra
//      points cannot tell the branches apart (e.g. fingers in the palm plane),
//      the candidate closest to the prediction's rotation is kept (continuity).
//      A refinement may leave its branch for the other one (off-plane points
//      far off pull it through the frontal pose); that branch is then
//      represented by the mirror of the pose that took its place, so
//      `alternative` is always the other tilt branch.
//
// Lifecycle: configure() (allocates, may throw) then estimate() per call
// (noexcept, no allocation, status codes). Not thread-safe: one estimator per
// tracking thread.
#pragma once

#include <cstdint>
#include <vector>

#include <Eigen/Core>

#include "engine/model/hand_model.hpp"
#include "engine/model/hand_raster.hpp"
#include "engine/model/pose.hpp"
#include "engine/pose/palm_icp.hpp"
#include "engine/pose/planar_pose.hpp"
#include "engine/pose/pose_refine.hpp"
#include "kernels/edges/edge_maps.hpp"
#include "kernels/raster/depth_raster.hpp"

namespace handcap {

// A correspondence beyond the palm contour (paper section 5).
struct ExtraPoint {
  Eigen::Vector3d model = Eigen::Vector3d::Zero();  // hand frame, mm (e.g. a fingertip p_3)
  Eigen::Vector2d image = Eigen::Vector2d::Zero();  // px, where the finger tracker found it
  double weight = 1.0;                              // relative confidence; <= 0 ignores the point
};

struct PalmPoseParams {
  PalmIcpParams icp;
  RefineParams refine;
  // Weight of one extra point relative to one matched contour point, times
  // ExtraPoint::weight. A fingertip is a stronger cue than one contour sample.
  double extra_weight = 4.0;
  // The extra points decide the branch only if the worse branch's extra-point
  // cost exceeds the better one's by this factor and by `ambiguity_min_px2`;
  // otherwise continuity decides (they carry no tilt information when the
  // fingers lie in the palm plane).
  double ambiguity_ratio = 1.5;
  double ambiguity_min_px2 = 4.0;
  int max_extra_points = 16;        // capacity of the extra-point buffers
  double usability_probe_px = 3.0;       // see contour_usability_from_labels()
  // Contour points with a finger patch within this distance outside are not
  // matched (see contour_usability_from_labels): about the prediction error
  // the ICP must absorb (docs/pose.md, "The gates and their defaults").
  double usability_clearance_px = 15.0;
};

enum class BranchChoice : uint8_t {
  kContinuity,   // candidate closest to the prediction's rotation
  kExtraPoints,  // lower refined cost with the extra points
};

struct PoseResult {
  PoseStatus status = PoseStatus::kNotConfigured;
  Pose pose;         // the chosen estimate (the prediction when status != kOk)
  Pose alternative;  // the other tilt branch (same palm image without extra points, or when its
                     // refinement left the branch: the mirror of `pose`)
  int branch = 0;    // index of `pose` among the planar candidates (planar_pose.hpp order)
  BranchChoice choice = BranchChoice::kContinuity;
  int matched = 0;   // matched contour points (last ICP iteration)
  int usable = 0;    // contour points allowed by the flags
  int extra_used = 0;
  double mean_residual_px = 0.0;   // mean palm match residual at the ICP pose
  // How well the matched outline alone fixes the pose (IcpReport): near 0 the
  // palm can stretch along its visible edges and only extra points (or the
  // prediction, via damping) hold it. Typical values: docs/pose.md, Figures.
  double observability = 0.0;
  double extra_rms_px = 0.0;       // RMS reprojection error of the extra points at `pose`
  double alternative_extra_rms_px = 0.0;
  int iterations = 0;              // ICP iterations
  bool converged = false;          // ICP stopped on the motion threshold, not the cap
};

class PalmPoseEstimator {
 public:
  // Sizes every buffer (allocates). Throws std::invalid_argument on a bad model,
  // image size or parameters.
  void configure(const HandModel& model, int image_width, int image_height, const PalmPoseParams& params = {});

  // One estimate. `usable`: one flag per contour point (contour().size()), or
  // null for all. `extra`: n_extra points (may be null when n_extra == 0;
  // n_extra > params.max_extra_points gives kBadInput). Borrowed for the call.
  PoseStatus estimate(const kernels::EdgeMaps& edges, const Pose& prediction, const uint8_t* usable,
                      const ExtraPoint* extra, int n_extra, PoseResult& out) noexcept;

  // Same, with the usable flags derived from `labels`, a label raster of the
  // current full-hand estimate drawn with `prediction` through `window`.
  PoseStatus estimate(const kernels::EdgeMaps& edges, const Pose& prediction, const kernels::DepthRaster& labels,
                      const RasterWindow& window, const ExtraPoint* extra, int n_extra, PoseResult& out) noexcept;

  // Usable flags for `pose` from a label raster, into `out` (contour().size()).
  void compute_usability(const kernels::DepthRaster& labels, const RasterWindow& window, const Pose& pose,
                         uint8_t* out) const noexcept;

  const PalmContour& contour() const noexcept { return icp_.contour(); }
  const PalmPoseParams& params() const noexcept { return params_; }
  bool configured() const noexcept { return icp_.configured(); }

 private:
  PalmPoseParams params_;
  PalmIcp icp_;
  IcpReport icp_report_;
  std::vector<uint8_t> usable_;           // flags derived from a label raster
  // Refinement buffers: contour points (z = 0) then extra points.
  std::vector<Eigen::Vector3d> model3_;
  std::vector<Eigen::Vector2d> image2_;
  std::vector<double> weight_;
};

}  // namespace handcap
