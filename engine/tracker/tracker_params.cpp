#include "engine/tracker/tracker_params.hpp"

#include <charconv>
#include <cmath>
#include <functional>

#include <fmt/format.h>

#include "platform/errors.hpp"

namespace handcap {

namespace {

struct Entry {
  const char* name;
  const char* help;
  double lo, hi;
  std::function<double&(TrackerParams&)> ref;  // for double fields
  std::function<void(TrackerParams&, double)> set;  // for other types
  std::function<double(const TrackerParams&)> get;
};

template <class T>
Entry field(const char* name, const char* help, double lo, double hi, T TrackerParams::*group, double T::*member) {
  return {name, help, lo, hi, [group, member](TrackerParams& p) -> double& { return (p.*group).*member; }, {}, {}};
}

Entry int_field(const char* name, const char* help, double lo, double hi, std::function<int&(TrackerParams&)> ref) {
  return {name, help, lo, hi, {}, [ref](TrackerParams& p, double v) { ref(p) = static_cast<int>(std::lround(v)); },
          [ref](const TrackerParams& p) { return static_cast<double>(ref(const_cast<TrackerParams&>(p))); }};
}

Entry float_field(const char* name, const char* help, double lo, double hi, std::function<float&(TrackerParams&)> ref) {
  return {name, help, lo, hi, {}, [ref](TrackerParams& p, double v) { ref(p) = static_cast<float>(v); },
          [ref](const TrackerParams& p) { return static_cast<double>(ref(const_cast<TrackerParams&>(p))); }};
}

Entry bool_field(const char* name, const char* help, std::function<bool&(TrackerParams&)> ref) {
  return {name, help, 0, 1, {}, [ref](TrackerParams& p, double v) { ref(p) = v != 0; },
          [ref](const TrackerParams& p) { return ref(const_cast<TrackerParams&>(p)) ? 1.0 : 0.0; }};
}

const std::vector<Entry>& entries() {
  static const std::vector<Entry> e = {
      field("sigma_s", "eq. 4: spread of s along the manifold", 1e-4, 10, &TrackerParams::filter, &FilterParams::sigma_s),
      field("walk", "eq. 6: random walk, in PCA standard deviations", 0, 10, &TrackerParams::filter, &FilterParams::walk_scale),
      field("basis_radius", "s within this of a basis state: sample every manifold from it", 0, 0.5, &TrackerParams::filter,
            &FilterParams::basis_radius),
      field("prior_fraction", "share of samples from the previous posterior", 0, 1, &TrackerParams::filter,
            &FilterParams::prior_fraction),
      field("dynamics", "tracking prior spread, in PCA standard deviations", 1e-4, 10, &TrackerParams::filter,
            &FilterParams::dynamics_scale),
      field("resample_ess", "resample below this ESS fraction", 0, 1, &TrackerParams::filter, &FilterParams::resample_ess),
      field("random_scale", "random search spread, in PCA standard deviations", 1e-4, 10, &TrackerParams::filter,
            &FilterParams::random_search_scale),
      int_field("particles", "samples per frame", 1, 100000, [](TrackerParams& p) -> int& { return p.filter.particles; }),
      {"factorised", "1: the manifold method samples each finger along its own segment (0: the paper's whole-hand manifolds)",
       0, 1, {}, [](TrackerParams& p, double v) { p.filter.factorised = v != 0; },
       [](const TrackerParams& p) { return p.filter.factorised ? 1.0 : 0.0; }},
      int_field("sweeps", "factorised sampling: sweeps over the fingers per step", 1, 8,
                [](TrackerParams& p) -> int& { return p.filter.sweeps; }),
      field("sweep_shrink", "factorised sampling: spreads of each further sweep, times this", 1e-3, 1, &TrackerParams::filter,
            &FilterParams::sweep_shrink),
      field("finger_sigma_s", "factorised sampling, eq. 4: spread of a finger's curl fraction", 1e-4, 10,
            &TrackerParams::filter, &FilterParams::finger_sigma_s),
      field("finger_walk", "factorised sampling, eq. 6: walk of a flexion joint, deg", 1e-3, 100, &TrackerParams::filter,
            &FilterParams::finger_walk_deg),
      field("finger_walk_abd", "factorised sampling, eq. 6: walk of an abduction, deg", 1e-3, 100, &TrackerParams::filter,
            &FilterParams::finger_walk_abd_deg),
      field("finger_dynamics", "factorised sampling: tracking prior spread of a flexion joint, deg", 1e-3, 100,
            &TrackerParams::filter, &FilterParams::finger_dynamics_deg),
      int_field("curled_at_limits", "factorised sampling: curled ends at the flexion limits (0: the space's, 1: fingers, 2: and thumb)", 0, 2,
                [](TrackerParams& p) -> int& { return p.filter.curled_at_limits; }),
      bool_field("hook_state", "factorised sampling: 1 adds the hooked finger as a third state per finger",
                 [](TrackerParams& p) -> bool& { return p.filter.hook_state; }),
      field("finger_prior_fraction", "factorised sampling: share of a finger's samples from the tracking prior", 0, 1,
            &TrackerParams::filter, &FilterParams::finger_prior_fraction),
      field("finger_tube", "factorised sampling: f's width about a finger's segment, deg (0: off)", 0, 1000,
            &TrackerParams::filter, &FilterParams::finger_tube_deg),
      field("finger_dynamics_abd", "factorised sampling: tracking prior spread of an abduction, deg", 1e-3, 100,
            &TrackerParams::filter, &FilterParams::finger_dynamics_abd_deg),
      int_field("iterations", "divide-and-conquer passes per frame", 1, 8, [](TrackerParams& p) -> int& { return p.iterations; }),
      int_field("refined_starts", "refinement: the best N start postures are each searched from", 1, 16,
                [](TrackerParams& p) -> int& { return p.refine.refined_starts; }),
      {"refine_step", "refinement: first pattern size, deg (then halved each level)", 0.05, 45, {},
       [](TrackerParams& p, double v) {
         for (double& step : p.refine.steps_deg) {
           step = v;
           v *= 0.5;
         }
       },
       [](const TrackerParams& p) { return p.refine.steps_deg[0]; }},
      int_field("refine_sweeps", "refinement: sweeps over the joints per pattern size while one improves", 1, 16,
                [](TrackerParams& p) -> int& { return p.refine.sweeps_per_step; }),
      int_field("points_per_lateral", "likelihood sample points per patch lateral", 1, 16,
                [](TrackerParams& p) -> int& { return p.likelihood.points_per_lateral; }),
      int_field("points_per_tip", "likelihood sample points per fingertip edge", 0, 8,
                [](TrackerParams& p) -> int& { return p.likelihood.points_per_tip; }),
      int_field("points_per_joint", "likelihood sample points per joint line (PIP, DIP)", 0, 8,
                [](TrackerParams& p) -> int& { return p.likelihood.points_per_joint; }),
      int_field("raster_scale", "occlusion map resolution divisor", 1, 8, [](TrackerParams& p) -> int& { return p.likelihood.raster_scale; }),
      int_field("search_half_length", "edge search length each side of a point, px", 1, 32,
                [](TrackerParams& p) -> int& { return p.likelihood.edge.half_length; }),
      float_field("sigma_e", "edge localisation sigma, px", 0.1, 20,
                  [](TrackerParams& p) -> float& { return p.likelihood.edge.sigma_e; }),
      float_field("clutter_gain", "C of the edge factor, 1/(sqrt(2 pi) sigma_e q lambda)", 0, 1e6,
                  [](TrackerParams& p) -> float& { return p.likelihood.edge.clutter_gain; }),
      field("sigma_area", "area term sigma as a fraction of the image area", 1e-4, 10, &TrackerParams::likelihood,
            &LikelihoodParams::sigma_area_frac),
      field("overlap_weight", "silhouette mismatch, nats per low-res pixel", 0, 100, &TrackerParams::likelihood,
            &LikelihoodParams::overlap_weight),
      field("point_cost", "nats each visible sample point costs", 0, 100, &TrackerParams::likelihood,
            &LikelihoodParams::point_cost),
      {"length_weighted_points", "1: sample points weigh their segment's foreshortening (0: each weighs 1, the paper)", 0, 1,
       {}, [](TrackerParams& p, double v) { p.likelihood.length_weighted_points = v != 0; },
       [](const TrackerParams& p) { return p.likelihood.length_weighted_points ? 1.0 : 0.0; }},
      field("coupling_sigma", "DIP-PIP coupling prior of the refinement, deg (0: off)", 0, 1000, &TrackerParams::refine,
            &JointRefineParams::coupling_sigma_deg),
      field("dip_pip_ratio", "DIP = ratio * PIP: the refinement's coupling prior and the factorised sampler's constraint", 0, 2, &TrackerParams::refine,
            &JointRefineParams::dip_pip_ratio),
      field("abd_sigma_min", "abduction prior sigma of a fully curled finger, deg (refinement and factorised sampler)", 0.1, 1000, &TrackerParams::refine,
            &JointRefineParams::abduction_sigma_min_deg),
      field("abd_sigma_range", "abduction prior sigma added for an extended finger, deg (0: off; refinement and factorised sampler)", 0, 1000,
            &TrackerParams::refine, &JointRefineParams::abduction_sigma_range_deg),
      field("hyperextension_sigma", "MCP hyperextension prior of the refinement and the factorised sampler, deg (0: off)", 0, 1000,
            &TrackerParams::refine, &JointRefineParams::hyperextension_sigma_deg),
      field("smooth_sigma", "temporal prior of the refinement, deg per frame (0: off)", 0, 1000, &TrackerParams::refine,
            &JointRefineParams::smooth_sigma_deg),
      field("temperature", "likelihood tempering for the weights", 1e-3, 1e6, &TrackerParams::likelihood,
            &LikelihoodParams::temperature),
      {"velocity_damping", "constant-velocity prediction of the pose", 0, 1.5,
       [](TrackerParams& p) -> double& { return p.velocity_damping; }, {}, {}},
      {"branch_margin", "nats by which the other tilt branch must win", -1e6, 1e6,
       [](TrackerParams& p) -> double& { return p.branch_margin; }, {}, {}},
      bool_field("branch_by_likelihood", "1: resolve the tilt ambiguity by the full-hand likelihood",
                 [](TrackerParams& p) -> bool& { return p.branch_by_likelihood; }),
      bool_field("branch_by_refinement", "1: the other tilt branch gets its own refinement after the first pass",
                 [](TrackerParams& p) -> bool& { return p.branch_by_refinement; }),
      {"branch_refine_min_deg", "tilt branches closer than this (deg) are not refined both", 0, 180,
       [](TrackerParams& p) -> double& { return p.branch_refine_min_deg; }, {}, {}},
      {"branch_refined_starts", "refined starts of the other tilt branch's refinement", 1, 16, {},
       [](TrackerParams& p, double v) { p.branch_refined_starts = static_cast<int>(v); },
       [](const TrackerParams& p) { return static_cast<double>(p.branch_refined_starts); }},
      bool_field("keep_better_pass", "1: a later pass is kept only if it raises the likelihood",
                 [](TrackerParams& p) -> bool& { return p.keep_better_pass; }),
      {"converged_tip_px", "another pass only while a fingertip found again is farther than this (px) from the estimate's; -1: always all passes", -1, 1000, {},
       [](TrackerParams& p, double v) { p.converged_tip_px = v; },
       [](const TrackerParams& p) { return p.converged_tip_px; }},
      {"joint_velocity", "constant-velocity prediction of the joint angles", 0, 1.5,
       [](TrackerParams& p) -> double& { return p.joint_velocity; }, {}, {}},
      {"lost_iou", "silhouette IoU below which a frame is lost", 0, 1, [](TrackerParams& p) -> double& { return p.lost_iou; },
       {}, {}},
      field("keypoint_weight", "learned keypoints: nats per keypoint of the Cauchy term (0: off)", 0, 1e4,
            &TrackerParams::likelihood, &LikelihoodParams::keypoint_weight),
      field("keypoint_sigma", "learned keypoints: Cauchy scale of the keypoint term, px", 0.1, 1000,
            &TrackerParams::likelihood, &LikelihoodParams::keypoint_sigma_px),
      {"calibrate_frames", "learned keypoints: confident frames before the model is fitted to the user (0: never)", 0,
       calibration::KeypointCalibration::kCapacity, {},
       [](TrackerParams& p, double v) { p.calibrate_frames = static_cast<int>(v); },
       [](const TrackerParams& p) { return static_cast<double>(p.calibrate_frames); }},
      {"fuse_keypoints", "learned keypoints: 1 writes the model's keypoints fused with the observed ones, 0 the model's", 0,
       1, {}, [](TrackerParams& p, double v) { p.fuse_keypoints = v != 0; },
       [](const TrackerParams& p) { return p.fuse_keypoints ? 1.0 : 0.0; }},
      {"keypoint_noise", "learned keypoints: the network's noise in the fusion, px", 0.01, 1000,
       [](TrackerParams& p) -> double& { return p.keypoint_noise_px; }, {}, {}},
      field("image_weight", "weight of the image terms (edges, area, overlap) beside the keypoints; 0: keypoints and priors only", 0, 10,
            &TrackerParams::likelihood, &LikelihoodParams::image_weight),
      bool_field("colour_silhouette", "real scenes: 1 takes the silhouette from the hand-colour model where the keypoints put the hand, 0 the clean-background one",
                 [](TrackerParams& p) -> bool& { return p.scene.colour_silhouette; }),
      float_field("colour_learn_rate", "real scenes: weight of a frame in the hand-colour histograms", 0.001, 1,
                  [](TrackerParams& p) -> float& { return p.scene.colour.learn_rate; }),
      float_field("colour_prior", "real scenes: P(hand) of a pixel of the hand's box", 0.01, 0.99,
                  [](TrackerParams& p) -> float& { return p.scene.colour.prior; }),
      {"colour_learn_presence", "real scenes: hand presence a frame needs to teach the colour model", 0, 1,
       [](TrackerParams& p) -> double& { return p.scene.learn_min_presence; }, {}, {}},
      float_field("scene_edge_quantile", "real scenes: Canny's high threshold, this quantile of the hand box's gradient magnitudes", 0.05, 0.995,
                  [](TrackerParams& p) -> float& { return p.scene.edge_quantile; }),
      float_field("scene_edge_low_ratio", "real scenes: Canny's low threshold as a share of the high one", 0.05, 1,
                  [](TrackerParams& p) -> float& { return p.scene.edge_low_ratio; }),
      int_field("colour_edge_contrast", "real scenes: edges kept where P(hand) spans this much (of 255) around them; 0: all", 0, 255,
                [](TrackerParams& p) -> int& { return p.scene.colour_edge_contrast; }),
      int_field("border_band", "edge stage: px of the frame border sampled for the background (clean background)", 1, 64,
                [](TrackerParams& p) -> int& { return p.edges.border_band; }),
      int_field("min_contrast", "edge stage: smallest silhouette threshold, grey levels", 1, 254,
                [](TrackerParams& p) -> int& { return p.edges.min_contrast; }),
      float_field("silhouette_sigmas", "edge stage: silhouette threshold in noise sigmas", 0.1, 100,
                  [](TrackerParams& p) -> float& { return p.edges.silhouette_sigmas; }),
      float_field("contrast_fraction", "edge stage: silhouette threshold as a share of the median foreground contrast", 0, 0.99,
                  [](TrackerParams& p) -> float& { return p.edges.contrast_fraction; }),
      int_field("roi_margin", "edge stage: px around the silhouette box", 2, 256,
                [](TrackerParams& p) -> int& { return p.edges.roi_margin; }),
      float_field("edge_low_sigmas", "edge stage: Canny low threshold in gradient-noise sigmas", 0.1, 100,
                  [](TrackerParams& p) -> float& { return p.edges.edge_low_sigmas; }),
      float_field("edge_high_sigmas", "edge stage: Canny high threshold in gradient-noise sigmas (at least the low one)", 0.1, 100,
                  [](TrackerParams& p) -> float& { return p.edges.edge_high_sigmas; }),
      int_field("edge_low_min", "edge stage: floor of Canny's low threshold (|gx| + |gy|)", 0, 2040,
                [](TrackerParams& p) -> int& { return p.edges.edge_low_min; }),
      int_field("edge_high_min", "edge stage: floor of Canny's high threshold (at least the low one)", 0, 2040,
                [](TrackerParams& p) -> int& { return p.edges.edge_high_min; }),
      {"init_min_iou", "automatic start: IoU with the silhouette the open hand needs", 0, 1,
       [](TrackerParams& p) -> double& { return p.auto_init.min_iou; }, {}, {}},
      {"reacquire_iou", "after a loss: IoU the last good posture needs to be tried again", 0, 1,
       [](TrackerParams& p) -> double& { return p.auto_init.reacquire_iou; }, {}, {}},
      {"accept_iou", "a search succeeds when the tracked estimate explains the silhouette this well", 0, 1,
       [](TrackerParams& p) -> double& { return p.auto_init.accept_iou; }, {}, {}},
      {"keypoint_fusion_rate", "learned keypoints: weight of a frame in the model's running disagreement", 0.001, 1,
       [](TrackerParams& p) -> double& { return p.keypoint_fusion_rate; }, {}, {}},
  };
  return e;
}

}  // namespace

bool set_tracker_param(TrackerParams& params, std::string_view name, double value, std::string* why) {
  for (const auto& e : entries()) {
    if (name != e.name) continue;
    if (!(value >= e.lo && value <= e.hi)) {
      if (why) *why = fmt::format("out of range [{:g}, {:g}]", e.lo, e.hi);
      return false;
    }
    if (e.ref)
      e.ref(params) = value;
    else
      e.set(params, value);
    return true;
  }
  if (why) *why = "unknown parameter";
  return false;
}

namespace {

// Parses "NAME=VALUE" into `params`: "" when it applies, else
// "NAME=VALUE: what is wrong" (`params` then unchanged).
std::string assign_tracker_param(TrackerParams& params, const std::string& assignment) {
  const auto eq = assignment.find('=');
  if (eq == std::string::npos) return assignment + ": expected NAME=VALUE";
  const std::string name = assignment.substr(0, eq);
  const std::string text = assignment.substr(eq + 1);
  double v = 0;
  const auto [p, ec] = std::from_chars(text.data(), text.data() + text.size(), v);
  if (ec != std::errc() || p != text.data() + text.size()) return assignment + ": not a number";
  std::string why;
  if (!set_tracker_param(params, name, v, &why)) return assignment + ": " + why;
  return {};
}

}  // namespace

std::string tracker_param_error(const std::string& assignment) {
  TrackerParams scratch;  // the ranges do not depend on the other values
  return assign_tracker_param(scratch, assignment);
}

void apply_tracker_param(TrackerParams& params, const std::string& assignment) {
  const std::string why = assign_tracker_param(params, assignment);
  if (!why.empty()) throw InputError("--param " + why);
}

std::vector<TrackerParamInfo> list_tracker_params(const TrackerParams& params) {
  std::vector<TrackerParamInfo> out;
  for (const auto& e : entries()) {
    TrackerParams copy = params;
    out.push_back({e.name, e.help, e.ref ? e.ref(copy) : e.get(params)});
  }
  return out;
}

}  // namespace handcap
