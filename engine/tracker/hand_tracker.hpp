// The hand motion tracker: the divide-and-conquer loop of paper section 5.
//
// Per frame, starting from a prediction of the global pose:
//   (1) pose determination from the palm contour (ICP + factorization,
//       section 3) plus the fingertip points found by the finger estimate;
//   (2) finger articulation by sequential Monte Carlo given that pose
//       (section 4), then the fingertips are found again;
// iterated a fixed number of times (bounded latency). Beyond the paper: in
// the first pass the other tilt branch of the palm gets an articulation of
// its own and the better-scoring branch is kept, and a later pass is kept
// only if it raises the likelihood (TrackerParams). The steps are exposed
// one by one so the streaming pipeline can run them as stages (palm pose ->
// particle weighting -> resampling), and `track()` runs them in order.
//
// Lifecycle: configure() allocates everything (throws on bad input); reset()
// starts from a known hand state (the paper's manual initialisation, or the
// automatic one of engine/tracker/auto_init.hpp); the per-frame calls are
// noexcept and allocation-free.
#pragma once

#include <array>
#include <cstdint>
#include <memory>

#include <tbb/task_arena.h>

#include "engine/calibration/keypoint_calibration.hpp"
#include "engine/filter/articulation_filter.hpp"
#include "engine/filter/hand_likelihood.hpp"
#include "engine/filter/joint_refiner.hpp"
#include "engine/io/pose_csv.hpp"
#include "engine/pose/palm_pose_estimator.hpp"
#include "engine/space/configuration_space.hpp"
#include "engine/tracker/image_observer.hpp"
#include "engine/tracker/auto_init.hpp"
#include "engine/tracker/keypoint_fit.hpp"
#include "kernels/edges/edge_maps.hpp"

namespace handcap {

struct TrackerParams {
  PalmPoseParams pose;
  LikelihoodParams likelihood;
  FilterParams filter;
  JointRefineParams refine;
  int iterations = 2;             // divide-and-conquer passes per frame (>= 1)
  // A pass after the first is kept only if it raises the full-hand likelihood
  // (eq. 8) over the best pass so far; else the frame keeps that pass's pose
  // and joints (how often the later pass wins: docs/tuning.md, "Both tilt
  // branches refined, and a later pass kept only if it scores higher").
  bool keep_better_pass = true;
  // Section 5 iterates "until the change is small": after a pass, the next
  // one is run only if a fingertip found again in the image lies more than
  // this far (px) from the estimate's projected tip, i.e. only if the
  // fingertips as extra points would move the palm pose. No tip found: no
  // extra point, nothing new for the pose step, so no further pass either.
  // Negative: always `iterations` passes. How many frames take the second
  // pass at the default, and its accuracy: docs/tuning.md, "Until the change
  // is small".
  double converged_tip_px = 3.0;
  bool reweight_later_passes = false;  // passes after the first: re-weight the particles (else refine only)
  double velocity_damping = 0.7;  // constant-velocity prediction of the global pose (0: none)
  double joint_velocity = 0.0;    // constant-velocity prediction of the joint angles (0: none; measured: it amplifies noise)
  double lost_iou = 0.45;         // silhouette IoU below this: the frame is marked lost
  AutoInitParams auto_init;
  SceneParams scene;  // the edge stage in real scenes (image_observer.hpp)
  // The edge stage on a clean background (kernels/edges/edge_extractor.hpp,
  // docs/edges.md); read by the edge stage, not by the tracker itself.
  kernels::EdgeParams edges;
  // Loss handling (beyond the paper): after this many lost / hand-less frames
  // in a row the tracker searches again, first from the last good state
  // re-placed on the silhouette, then for an open hand (0: never).
  int search_after_lost = 3;
  bool branch_by_likelihood = true;  // tilt ambiguity: compare both branches with the full-hand likelihood
  double branch_margin = 0.0;     // nats the other branch must win by
  // Beyond the paper: after the first pass's refinement the other tilt branch
  // gets a refinement of its own, and the branch whose refined hand scores
  // higher is kept (fingers fitted to one branch make that branch win the
  // plain comparison above). Off when the branches are closer than
  // branch_refine_min_deg (they then project almost alike) or when
  // branch_by_likelihood is off.
  bool branch_by_refinement = true;
  double branch_refine_min_deg = 5.0;
  int branch_refined_starts = 1;  // refined starts of the other branch's refinement (JointRefineParams::refined_starts)
  // With keypoints (set_keypoints, kFull): after this many frames whose
  // keypoints are all confident, the model is fitted to the user's hand
  // (engine/calibration/keypoint_calibration.hpp) and tracking goes on with
  // it. 0 (the default): the configured model throughout
  // (docs/keypoints.md, "Measured", gives the reason).
  int calibrate_frames = 0;
  // With keypoints (kFull), the keypoints written out are the posterior of
  // two estimates of each point: the model's projection and the network's
  // observation, weighted by their variances, k = m + g (o - m) with
  // g = v / (v + sigma_o^2). v is the model's own disagreement with the
  // observations, a running mean of |o - m|^2 (weight
  // keypoint_fusion_rate per frame): where the cardboard model follows the
  // hand, the output keeps the model's steadiness; where it cannot (a thumb
  // the model's kinematics do not reach), the observation. sigma_o is the
  // network's noise (px). fuse_keypoints false: the model's projection alone.
  bool fuse_keypoints = true;
  double keypoint_noise_px = 3.0;
  double keypoint_fusion_rate = 0.2;
};

enum class TrackStatus : uint8_t {
  kOk,
  kNoHand,       // the frame shows no silhouette
  kLost,         // the estimate does not explain the silhouette (likelihood collapse)
  kPoseFailed,   // the palm pose could not be determined; pose held
  kBadFrame,     // the frame could not be read; estimate held
  kSearching,    // automatic initialisation has not found the hand yet
};

const char* status_text(TrackStatus s) noexcept;

struct FrameResult {
  uint64_t frame = 0;
  Pose pose;
  JointAngles joints{};
  std::array<Eigen::Vector2d, kKeypoints> keypoints = zero_vectors<Eigen::Vector2d, kKeypoints>();
  double score = 0.0;          // silhouette IoU of the estimate, in [0, 1]
  double log_likelihood = 0.0; // of the final estimate (eq. 8)
  double ess = 0.0;            // effective sample size of the last weighting
  TrackStatus status = TrackStatus::kOk;
  int iterations = 0;
  PoseResult palm;             // last pose determination
};

class HandTracker {
 public:
  HandTracker();
  ~HandTracker();
  HandTracker(const HandTracker&) = delete;
  HandTracker& operator=(const HandTracker&) = delete;

  // `space` is borrowed (must outlive the tracker); the model is copied.
  // threads: concurrency of the weighting arena (>= 1).
  void configure(const HandModel& model, const space::ConfigurationSpace& space, int width, int height,
                 const TrackerParams& params, int threads);
  // Starts from a known hand state (init.csv).
  void reset(const Pose& pose, const JointAngles& joints) noexcept;
  // Starts without one: frames are searched for an open hand (auto_init.hpp).
  void start_searching() noexcept;
  bool initialised() const noexcept { return initialised_; }

  // The whole per-frame loop, with the search while not initialised and the
  // loss handling. No allocation.
  TrackStatus track(const kernels::EdgeMaps& maps, uint64_t frame, FrameResult& out) noexcept;

  // The same loop as stages (the pipeline calls them in this order):
  //   if (start_frame(maps, f, out)) { do { pose_step(maps); weighting_step(); } while (resampling_step());
  //                                    end_frame(out); }
  // start_frame returns false when the frame was handled whole (searching, or
  // a re-initialisation that ran its own passes): `out` is then final.
  bool start_frame(const kernels::EdgeMaps& maps, uint64_t frame, FrameResult& out) noexcept;
  void pose_step(const kernels::EdgeMaps& maps) noexcept;                     // (1) of the current pass
  void weighting_step() noexcept;                                             // (2) propose + weigh
  bool resampling_step() noexcept;   // estimate, resample, refine, tips; true: another pass follows
  void end_frame(FrameResult& out) noexcept;
  // A frame that could not be processed: the estimate is held.
  void hold_frame(uint64_t frame, TrackStatus status, FrameResult& out) noexcept;

  // Learned keypoints of the next frame (engine/filter/keypoint_observation.hpp),
  // borrowed until that frame's end_frame()/track() returns; null: none.
  // kFull: a frame whose observation says "no hand" is kNoHand; otherwise the
  // palm pose comes from the keypoints (factorization + Appendix), the
  // likelihood gains the keypoint term, and an uninitialised or lost tracker
  // starts again from them in the same frame. kInit: only the start and the
  // restart come from them; tracking uses the image terms alone.
  void set_keypoints(const KeypointObservation* kp, KeypointUse use) noexcept {
    keypoints_ = kp;
    keypoint_use_ = kp ? use : KeypointUse::kOff;
  }

  // Global poses given from outside (e.g. a marker system, or ground truth to
  // evaluate the articulation alone, issue 5): the pose step then uses the
  // record of the current frame instead of the palm ICP. Borrowed; null: off.
  void set_given_poses(const std::vector<PoseRecord>* poses) noexcept { given_poses_ = poses; }

  const HandModel& model() const noexcept { return model_; }
  const TrackerParams& params() const noexcept { return params_; }
  const Pose& pose() const noexcept { return pose_; }
  const JointAngles& joints() const noexcept { return joints_; }
  HandLikelihood& likelihood() noexcept { return likelihood_; }
  tbb::task_arena& arena() noexcept { return *arena_; }

 private:
  // Sizes every component for model_ (configure(); adopt_model()).
  void configure_components();
  // Tracking goes on with `model` (a calibration of the user's hand): the
  // components are configured again (allocates, once), pose and joints kept.
  void adopt_model(const HandModel& model);
  void begin_frame(const kernels::EdgeMaps& maps, uint64_t frame) noexcept;  // prepare + predict
  void finish_frame(FrameResult& out) noexcept;
  // The fingertips of the current estimate found again in the frame, as
  // extra points for the next pass's pose step. Returns the largest distance
  // (px) between a found tip and the estimate's projected tip (0: none found).
  double collect_extra_points() noexcept;
  // True when the pose step left another tilt branch more than
  // branch_refine_min_deg from the pose kept.
  bool other_branch_differs() const noexcept;
  // After the first pass's refinement of both branches: keeps the other tilt
  // branch with its refined joints `other` if it scores higher than `kept`,
  // the likelihood of the current pose and joints
  // (TrackerParams::branch_by_refinement). Returns the terms of the hand kept.
  LikelihoodTerms keep_better_branch(const JointAngles& other, const LikelihoodTerms& kept) noexcept;
  void run_passes(const kernels::EdgeMaps& maps, uint64_t frame, FrameResult& out) noexcept;
  TrackStatus search(const kernels::EdgeMaps& maps, uint64_t frame, FrameResult& out) noexcept;
  // The likelihood terms of the current pose and joints (the frame's result).
  LikelihoodTerms final_terms() noexcept;
  // Records the current hand, whose terms are `terms`, as the frame's best
  // pass (TrackerParams::keep_better_pass; no-op when that is off).
  void record_best(const LikelihoodTerms& terms) noexcept;

  HandModel model_;
  const space::ConfigurationSpace* space_ = nullptr;
  int width_ = 0, height_ = 0, threads_ = 1;
  calibration::KeypointCalibration calibration_;
  bool calibrated_ = false;
  TrackerParams params_;
  std::unique_ptr<tbb::task_arena> arena_;
  HandLikelihood likelihood_;
  ArticulationFilter filter_;
  JointRefiner refiner_;
  PalmPoseEstimator palm_;
  HandRasterizer rasterizer_;
  kernels::DepthRaster usability_raster_;
  HandGeometry geometry_;

  bool initialised_ = false;
  bool have_velocity_ = false;
  Pose pose_, prev_pose_, start_pose_, prediction_;
  JointAngles joints_{}, start_joints_{}, prev_joints_{};
  uint64_t frame_ = 0;
  int pass_ = 0;
  bool frame_has_hand_ = false;
  bool pose_ok_ = true;
  FilterStatus filter_status_ = FilterStatus::kOk;
  std::array<ExtraPoint, kFingers> extra_{};
  int n_extra_ = 0;
  PoseResult palm_result_;
  // The tilt branch the pose step did not keep (valid while have_other_branch_:
  // this pass's pose came from the palm, not from a given pose or a failure).
  Pose other_branch_;
  bool have_other_branch_ = false;
  // The best pass of this frame so far (TrackerParams::keep_better_pass).
  Pose best_pose_;
  JointAngles best_joints_{};
  bool best_pose_ok_ = true;
  LikelihoodTerms best_terms_;
  bool have_best_ = false;  // best_* hold a pass of this frame
  HandFinder finder_;
  int lost_run_ = 0;
  bool have_good_ = false;
  Pose last_good_pose_;
  JointAngles last_good_joints_{};
  const std::vector<PoseRecord>* given_poses_ = nullptr;
  const KeypointObservation* keypoints_ = nullptr;
  std::array<double, kKeypoints> keypoint_variance_{};  // px^2, see TrackerParams::fuse_keypoints
  bool have_keypoint_variance_ = false;
  KeypointUse keypoint_use_ = KeypointUse::kOff;
  bool keypoints_full() const noexcept {
    return keypoint_use_ == KeypointUse::kFull && keypoints_ != nullptr && keypoints_->hand;
  }
  // The model's projected keypoints combined with the observed ones
  // (TrackerParams::fuse_keypoints).
  void fuse_keypoints(std::array<Eigen::Vector2d, kKeypoints>& keypoints) noexcept;
  // Starts from the frame's keypoints (keypoint_fit.hpp); false when they give no pose.
  bool start_from_keypoints() noexcept;
};

}  // namespace handcap
