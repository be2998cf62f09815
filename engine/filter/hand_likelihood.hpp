// Observation model of the articulation filter (paper section 4.2):
//
//   log p(Z | X) = log p^a + sum_k log p^e_k                         (eq. 8)
//
// - p^e_k: K sample points on the laterals of the finger patches, each
//   searched along its image normal for edge pixels with Poisson clutter and
//   Gaussian localisation (kernels/likelihood/edge_search.hpp); a point hidden
//   by a nearer patch (the occlusion map, here a painter's-order label raster
//   of the hypothesis) is skipped.
// - p^a = exp(-(A_I - A_M)^2 / (2 sigma_a^2)): image silhouette area against
//   the projected model's area.
// Beyond the paper (both can be switched off, see LikelihoodParams):
// - sample points on each fingertip's end edge, which pin the finger's
//   projected length (flexion of a finger pointing at the camera), and on
//   the joint lines between patches (where shading changes), which tell
//   apart postures with the same projected length;
// - a silhouette overlap term -w_o * |A_I xor A_M| that compares the shapes,
//   not only the areas.
#pragma once

#include <array>
#include <cstdint>
#include <vector>

#include "engine/filter/keypoint_observation.hpp"
#include "engine/model/kinematics.hpp"
#include "engine/model/pose.hpp"
#include "kernels/edges/edge_maps.hpp"
#include "kernels/likelihood/edge_search.hpp"
#include "kernels/raster/label_raster.hpp"

namespace handcap {

struct LikelihoodParams {
  kernels::EdgeSearchParams edge{10, 2.0f, 20.0f};
  int points_per_lateral = 4;     // K = 15 patches * 2 laterals * this (+ tips)
  int points_per_tip = 2;         // 0 disables the fingertip end-edge points
  int points_per_joint = 2;       // points on each patch's far end at a joint (PIP, DIP lines); 0: off
  // Occlusion map / silhouette at 1/scale of the image. 4 (with
  // overlap_weight 1.6) tracks about as accurately on the synthetic sequences
  // for a quarter of the raster work, but its silhouette quantisation lets
  // 4-15 degree finger errors score higher than the truth (docs/tuning.md).
  int raster_scale = 2;
  double sigma_area_frac = 0.15;  // sigma_a as a fraction of the image silhouette area
  double overlap_weight = 0.4;    // nats per mismatched low-resolution pixel (0: paper only): 0.1 per image pixel
  double temperature = 1.0;       // log-likelihoods are divided by this for weighting
  // Weight of the image terms (edges, area, overlap: eq. 8) in the total;
  // 0 leaves the learned keypoints and the priors alone (the ablation of
  // docs/real.md), 1 is the paper's likelihood (with the keypoints beside).
  double image_weight = 1.0;
  // Cost in nats of each visible sample point: -log q, q the probability that
  // the edge of a visible point goes undetected. The paper's factor
  // 1 + C sum(...) is the likelihood ratio divided by q; with hidden points
  // skipped, dropping the q makes hiding a finger's points a free way to
  // avoid unmatched ones, and a hypothesis that folds a finger out of sight
  // is then not penalised for the edges it fails to explain (q = 0.37 here;
  // with length-weighted points a point costs w times this).
  double point_cost = 1.0;
  // Beyond the paper: each sample point of a segment weighs the segment's
  // foreshortening, w = (projected length) / (s * 3-D length), so the edge
  // term measures edge evidence per image length of visible contour instead
  // of per point. With a fixed count per patch (the paper's K), a finger
  // flexed towards the camera packs three foreshortened patches' points onto
  // the same image strip that a hooked finger covers with one patch, and the
  // point count alone then wins: the hook-versus-MCP confusion measured on
  // the synthetic sequences. false: every visible point weighs 1 (the paper).
  bool length_weighted_points = true;
  // Beyond the paper: learned keypoints as extra points (set_keypoints()).
  // Each observed keypoint k adds  -w_k * keypoint_weight * log(1 + d_k^2 / sigma^2),
  // a Cauchy error on the image distance d_k between the hypothesis' keypoint
  // and the observed one (sigma = keypoint_sigma_px): a few pixels cost
  // little, a far keypoint costs about log(d^2) and no more, so one wrong
  // keypoint does not dominate. 0: off.
  double keypoint_weight = 3.0;
  double keypoint_sigma_px = 6.0;
};

struct LikelihoodTerms {
  double edge = 0.0;     // sum_k log p^e_k
  double area = 0.0;     // log p^a
  double overlap = 0.0;  // silhouette overlap term (extension)
  double keypoints = 0.0;  // learned keypoints term (extension; 0 without keypoints)
  double total = 0.0;
  int visible_points = 0;
  double visible_weight = 0.0;  // sum of the visible points' weights (= visible_points when unweighted)
  int model_area = 0;    // low-resolution pixels
  int overlap_area = 0;  // model pixels inside the image silhouette
};

inline constexpr uint32_t kAllFingers = 0x1f;

class HandLikelihood {
 public:
  // Allocates every buffer: `slots` independent scratch sets (one per thread).
  void configure(const HandModel& model, int width, int height, const LikelihoodParams& params, int slots);

  // Per frame, before any evaluate(): copies the frame's edge map into the
  // padded search map and downsamples the silhouette. No allocation.
  void prepare_frame(const kernels::EdgeMaps& maps) noexcept;
  // The frame's learned keypoints (copied; null or no hand: no keypoint term).
  // Call after prepare_frame(), before any evaluate(). No allocation.
  void set_keypoints(const KeypointObservation* kp) noexcept;

  // log p(Z | X) of one hypothesis (pose, joints in degrees of this model).
  // Only the sample points of fingers in `finger_mask` contribute edge terms,
  // and only their keypoints (with the palm's) keypoint terms.
  // Thread-safe across distinct `slot`s; no allocation.
  LikelihoodTerms evaluate(const Pose& pose, const JointAngles& joints, int slot,
                           uint32_t finger_mask = kAllFingers) noexcept;

  // Per-finger evaluation for the refinement, where one finger moves and the
  // rest of the hand stays: begin_finger() rasterises the palm and the other
  // fingers once (`joints` gives their angles); evaluate_finger() then draws
  // only `finger`'s three patches against that and returns exactly what
  // evaluate(pose, joints', slot, 1 << finger) returns for any joints' that
  // differ from `joints` in that finger only (same painter's order, same
  // pixels, same sample points), at a fraction of the cost. No allocation.
  // evaluate() or find_fingertips() on the same slot ends the begin_finger() state.
  void begin_finger(const Pose& pose, const JointAngles& joints, int finger, int slot) noexcept;
  LikelihoodTerms evaluate_finger(const Pose& pose, const JointAngles& joints, int slot) noexcept;

  // Fingertip image positions "found again" after articulation (paper section 5):
  // the projected tip of each finger moved along the distal patch to the
  // strongest edge within the search length. found[f] is false when no edge
  // supports it or the tip is hidden.
  void find_fingertips(const Pose& pose, const JointAngles& joints, int slot,
                       std::array<Eigen::Vector2d, kFingers>& tips, std::array<bool, kFingers>& found) noexcept;

  const LikelihoodParams& params() const noexcept { return params_; }
  int image_area() const noexcept { return image_area_; }
  // Intersection over union of an evaluated hand's silhouette and the
  // frame's (low-resolution pixels; 0 when both are empty).
  double silhouette_iou(const LikelihoodTerms& t) const noexcept {
    const int uni = image_area_ + t.model_area - t.overlap_area;
    return uni > 0 ? static_cast<double>(t.overlap_area) / uni : 0.0;
  }
  int slots() const noexcept { return static_cast<int>(scratch_.size()); }
  const kernels::LabelRaster& raster(int slot) const noexcept { return scratch_[slot].raster; }

 private:
  struct Scratch {
    HandGeometry geometry;
    kernels::LabelRaster raster;
    kernels::EdgeSearchPoints points;
    std::vector<float> xs, ys;  // one polygon's raster vertices
    std::array<std::array<Eigen::Vector2d, 4>, kPatches> quads;  // image corners
    // begin_finger(): the rest of the hand in `raster`, its counts, and the
    // painter's key and rank of every primitive by label; the moving
    // finger's own patches go into `own`.
    kernels::LabelRaster own;
    int finger = -1;
    int rest_area = 0, rest_overlap = 0;
    std::array<double, 256> key_of_label{};
    std::array<int, 256> prim_of_label{};
  };
  // Primitive a (key ka) is painted after (over) primitive b in rasterize().
  static bool painted_over(double ka, int a, double kb, int b) noexcept { return ka < kb || (ka == kb && a > b); }
  template <class LabelAt>
  void add_finger_points(Scratch& s, int finger, double pose_scale, LabelAt&& label_at) noexcept;
  void rasterize(const Pose& pose, Scratch& s) noexcept;
  // The keypoint term of the palm's keypoints and those of the fingers in `mask`.
  double keypoint_term(const Pose& pose, const HandGeometry& g, uint32_t mask) const noexcept;
  // Runs the edge-search kernel over s.points and fills t's edge terms.
  void finish_edge_terms(Scratch& s, LikelihoodTerms& t) const noexcept;
  template <class LabelAt>
  void add_segment_points(Scratch& s, const Eigen::Vector2d& a, const Eigen::Vector2d& b,
                          const Eigen::Vector2d& inward, uint8_t label, int count, double full_length_px,
                          LabelAt&& label_at) noexcept;

  HandModel model_;
  LikelihoodParams params_;
  int width_ = 0, height_ = 0;
  int low_w_ = 0, low_h_ = 0;
  std::vector<Eigen::Vector3d> palm3_;
  std::vector<float> taps_;
  kernels::PaddedEdgeMapBuffer edge_map_;
  std::vector<uint8_t> low_silhouette_;
  kernels::PixelBox edge_box_, low_box_;
  int image_area_ = 0;  // low-resolution pixels
  std::vector<Scratch> scratch_;
  bool have_keypoints_ = false;
  std::array<Eigen::Vector2d, kKeypoints> kp_uv_ = zero_vectors<Eigen::Vector2d, kKeypoints>();
  std::array<double, kKeypoints> kp_weight_{};
};

}  // namespace handcap
