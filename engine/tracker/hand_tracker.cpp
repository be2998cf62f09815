#include "engine/tracker/hand_tracker.hpp"

#include <algorithm>
#include <cmath>
#include <span>

#include <Eigen/Geometry>

#include "engine/model/kinematics.hpp"
#include "engine/synth/postures.hpp"

namespace handcap {

namespace {
constexpr int kUsabilityScale = 2;          // label raster for the ICP usable flags, 1/2 resolution
constexpr int kMinSilhouettePixels = 200;   // fewer: the frame shows no hand
}  // namespace

const char* status_text(TrackStatus s) noexcept {
  switch (s) {
    case TrackStatus::kOk: return "ok";
    case TrackStatus::kNoHand: return "no_hand";
    case TrackStatus::kLost: return "lost";
    case TrackStatus::kPoseFailed: return "pose_failed";
    case TrackStatus::kBadFrame: return "bad_frame";
    case TrackStatus::kSearching: return "searching";
  }
  return "?";
}

HandTracker::HandTracker() = default;
HandTracker::~HandTracker() = default;

void HandTracker::configure(const HandModel& model, const space::ConfigurationSpace& space, int width, int height,
                            const TrackerParams& params, int threads) {
  model_ = model;
  space_ = &space;
  params_ = params;
  params_.iterations = std::clamp(params_.iterations, 1, 8);
  width_ = width;
  height_ = height;
  threads_ = std::max(1, threads);
  arena_ = std::make_unique<tbb::task_arena>(threads_);
  arena_->initialize();
  configure_components();
  usability_raster_.configure((width + kUsabilityScale - 1) / kUsabilityScale,
                              (height + kUsabilityScale - 1) / kUsabilityScale, false);
  calibration_.reset(model_);
  calibrated_ = params_.calibrate_frames <= 0;
  initialised_ = false;
  have_good_ = false;
  lost_run_ = 0;
}

void HandTracker::configure_components() {
  likelihood_.configure(model_, width_, height_, params_.likelihood, threads_);
  // One set of section 2's anatomical constraints: the factorised sampler
  // holds the refinement's (JointRefineParams).
  FilterParams filter = params_.filter;
  filter.dip_pip_ratio = params_.refine.dip_pip_ratio;
  filter.abduction_sigma_min_deg = params_.refine.abduction_sigma_min_deg;
  filter.abduction_sigma_range_deg = params_.refine.abduction_sigma_range_deg;
  filter.hyperextension_sigma_deg = params_.refine.hyperextension_sigma_deg;
  filter_.configure(*space_, model_, filter, &likelihood_, arena_.get());
  refiner_.configure(model_, &likelihood_, arena_.get(), params_.refine);
  palm_.configure(model_, width_, height_, params_.pose);
  rasterizer_.configure(model_);
  const JointAngles& open = synth::open_posture();
  finder_.configure(model_, is_left_hand(model_) ? mirrored_joints(open) : open, params_.auto_init);
}

void HandTracker::adopt_model(const HandModel& model) {
  model_ = model;
  configure_components();
  joints_ = clamp_to_limits(model_, joints_);
  filter_.reset(joints_);
  prev_joints_ = joints_;
}

void HandTracker::reset(const Pose& pose, const JointAngles& joints) noexcept {
  pose_ = prev_pose_ = prediction_ = pose;
  joints_ = prev_joints_ = clamp_to_limits(model_, joints);
  filter_.reset(joints_);
  have_velocity_ = false;
  initialised_ = true;
  n_extra_ = 0;
  lost_run_ = 0;
  have_keypoint_variance_ = false;
}

void HandTracker::start_searching() noexcept {
  initialised_ = false;
  have_good_ = false;
  lost_run_ = 0;
}

void HandTracker::begin_frame(const kernels::EdgeMaps& maps, uint64_t frame) noexcept {
  frame_ = frame;
  pass_ = 0;
  n_extra_ = 0;
  pose_ok_ = true;
  have_best_ = false;
  filter_status_ = FilterStatus::kOk;
  frame_has_hand_ = maps.silhouette_area >= kMinSilhouettePixels;
  // With keypoints the network decides whether the frame shows a hand.
  if (keypoint_use_ == KeypointUse::kFull) frame_has_hand_ = keypoints_->hand;
  likelihood_.prepare_frame(maps);
  likelihood_.set_keypoints(keypoints_full() ? keypoints_ : nullptr);
  start_pose_ = pose_;
  // Constant-velocity prediction of the articulation too: fingers moving
  // between postures keep moving (the proposal and the refinement start there).
  start_joints_ = joints_;
  if (have_velocity_ && params_.joint_velocity > 0) {
    for (int j = 0; j < kJoints; ++j) start_joints_[j] += params_.joint_velocity * (joints_[j] - prev_joints_[j]);
    start_joints_ = clamp_to_limits(model_, start_joints_);
    filter_.set_refined(start_joints_);
  }
  prev_joints_ = joints_;
  // Constant-velocity prediction of the global pose, damped.
  prediction_ = pose_;
  if (have_velocity_ && params_.velocity_damping > 0) {
    const double k = params_.velocity_damping;
    prediction_.tx += k * (pose_.tx - prev_pose_.tx);
    prediction_.ty += k * (pose_.ty - prev_pose_.ty);
    prediction_.s *= std::pow(pose_.s / prev_pose_.s, k);
    const Eigen::AngleAxisd step(pose_.R * prev_pose_.R.transpose());
    prediction_.R = Eigen::AngleAxisd(k * step.angle(), step.axis()).toRotationMatrix() * pose_.R;
  }
}

void HandTracker::pose_step(const kernels::EdgeMaps& maps) noexcept {
  have_other_branch_ = false;
  if (!frame_has_hand_) return;
  if (given_poses_) {
    // Rows are in frame order; find this frame's (binary search, no allocation).
    const auto it = std::lower_bound(given_poses_->begin(), given_poses_->end(), frame_,
                                     [](const PoseRecord& r, uint64_t f) { return static_cast<uint64_t>(r.frame) < f; });
    if (it != given_poses_->end() && static_cast<uint64_t>(it->frame) == frame_) {
      pose_ = prediction_ = it->pose;
      pose_ok_ = true;
      return;
    }
  }
  if (keypoints_full()) {
    // The palm's keypoints are its point correspondences (section 3.1).
    KeypointPose kp;
    if (pose_from_keypoints(model_, *keypoints_, kp) == PoseStatus::kOk) {
      pose_ = kp.pose;
      pose_ok_ = true;
      // The keypoints' own articulation is a start of the refinement (in
      // place of the previous frame's, which the filter's particles carry).
      if (pass_ == 0) start_joints_ = joints_from_keypoints(model_, kp, *keypoints_);
      if (params_.branch_by_likelihood) {
        other_branch_ = kp.alternative;
        if (likelihood_.evaluate(other_branch_, joints_, 0).total >
            likelihood_.evaluate(pose_, joints_, 0).total + params_.branch_margin)
          std::swap(pose_, other_branch_);
        have_other_branch_ = true;
      }
      prediction_ = pose_;
      return;
    }
  }
  // Palm contour points next to or under a finger of the current estimate have
  // no palm edge in the image (section 5): flags from a label raster.
  forward_kinematics(model_, joints_, geometry_);
  RasterWindow window;
  window.scale = kUsabilityScale;
  usability_raster_.clear();
  rasterizer_.draw(model_, geometry_, prediction_, window, usability_raster_);
  const PoseStatus st =
      palm_.estimate(maps, prediction_, usability_raster_, window, extra_.data(), n_extra_, palm_result_);
  pose_ok_ = st == PoseStatus::kOk;
  pose_ = pose_ok_ ? palm_result_.pose : prediction_;
  if (pose_ok_ && params_.branch_by_likelihood) {
    // The palm alone cannot tell the two tilt branches apart (a plane under
    // scaled orthography, Appendix); the fingers and the twisted thumb can:
    // keep the branch whose whole-hand likelihood is higher.
    const double a = likelihood_.evaluate(pose_, joints_, 0).total;
    const double b = likelihood_.evaluate(palm_result_.alternative, joints_, 0).total;
    other_branch_ = palm_result_.alternative;
    if (b > a + params_.branch_margin) std::swap(pose_, other_branch_);
    have_other_branch_ = true;
  }
  prediction_ = pose_;  // the next pass starts here
}

void HandTracker::weighting_step() noexcept {
  if (!frame_has_hand_) return;
  if (pass_ == 0)
    filter_.propose_and_weigh(pose_, frame_, 0);
  else if (params_.reweight_later_passes)
    filter_.reweight(pose_);
}

bool HandTracker::resampling_step() noexcept {
  bool converged = false;
  if (frame_has_hand_) {
    if (pass_ == 0) filter_status_ = filter_.estimate_and_resample(frame_, 0);
    if (filter_status_ == FilterStatus::kOk) {
      // The first pass starts from the filter's estimate with every start
      // posture; later passes polish the previous pass's result for the new
      // pose with the finest pattern size alone (docs/tuning.md, "Finer
      // refinement steps").
      if (pass_ == 0) {
        joints_ = filter_.estimate().joints;
        const bool check_branch = params_.branch_by_refinement && other_branch_differs();
        // The other tilt branch is refined from the same filter estimate, in
        // the same parallel loop (docs/tuning.md, "Both tilt branches
        // refined": over 20 synthetic seeds the 3-D rotation error falls
        // from 2.78 to about 1.1 deg).
        JointAngles other = joints_;
        const std::array<RefineJob, 2> jobs = {
            RefineJob{&pose_, &joints_, true, 0, 0},
            RefineJob{&other_branch_, &other, true, 0, params_.branch_refined_starts}};
        refiner_.refine_batch(std::span<const RefineJob>(jobs.data(), check_branch ? 2 : 1), &start_joints_);
        if (check_branch || params_.keep_better_pass) {
          // One evaluation of the refined hand serves the branch comparison,
          // the best-pass record and the frame's score (finish_frame).
          LikelihoodTerms terms = likelihood_.evaluate(pose_, joints_, 0);
          if (check_branch) terms = keep_better_branch(other, terms);
          record_best(terms);
        }
      } else {
        refiner_.refine(pose_, joints_, &start_joints_, false, 1);
        if (params_.keep_better_pass) {
          // The pose with the fingertips as extra points can be worse than the
          // palm's alone (a tip found on the wrong edge); the pass must earn its place.
          const LikelihoodTerms terms = likelihood_.evaluate(pose_, joints_, 0);
          if (have_best_ && terms.total < best_terms_.total) {
            pose_ = best_pose_;
            joints_ = best_joints_;
            pose_ok_ = best_pose_ok_;
            prediction_ = pose_;
          } else {
            record_best(terms);
          }
        }
      }
      filter_.set_refined(joints_);
    }
    // The tips are only needed by a pass that follows; with keypoints the
    // pose does not depend on them, so there is no further pass.
    if (keypoints_full()) {
      converged = true;
    } else if (pass_ + 1 < params_.iterations) {
      const double tip_gap = collect_extra_points();
      converged = params_.converged_tip_px >= 0 && tip_gap <= params_.converged_tip_px;
    }
  }
  ++pass_;
  return frame_has_hand_ && pass_ < params_.iterations && !converged;
}

void HandTracker::record_best(const LikelihoodTerms& terms) noexcept {
  if (!params_.keep_better_pass) return;
  best_pose_ = pose_;
  best_joints_ = joints_;
  best_pose_ok_ = pose_ok_;
  best_terms_ = terms;
  have_best_ = true;
}

bool HandTracker::other_branch_differs() const noexcept {
  return have_other_branch_ && rotation_angle_between_deg(pose_.R, other_branch_.R) > params_.branch_refine_min_deg;
}

LikelihoodTerms HandTracker::keep_better_branch(const JointAngles& other, const LikelihoodTerms& kept) noexcept {
  const LikelihoodTerms alt = likelihood_.evaluate(other_branch_, other, 0);
  if (!(alt.total > kept.total + params_.branch_margin)) return kept;
  std::swap(pose_, other_branch_);
  joints_ = other;
  prediction_ = pose_;  // the next pass starts on the branch kept
  return alt;
}

double HandTracker::collect_extra_points() noexcept {
  // Fingertips found again (section 5): 3-D tip of the estimate, image position
  // at the tip edge found in the frame.
  std::array<Eigen::Vector2d, kFingers> tips;
  std::array<bool, kFingers> found{};
  likelihood_.find_fingertips(pose_, joints_, 0, tips, found);
  forward_kinematics(model_, joints_, geometry_);
  n_extra_ = 0;
  double gap = 0.0;
  for (int f = 0; f < kFingers; ++f) {
    if (!found[f]) continue;
    extra_[n_extra_].model = geometry_.keypoints[4 + 4 * f];
    extra_[n_extra_].image = tips[f];
    extra_[n_extra_].weight = 1.0;
    gap = std::max(gap, (tips[f] - project(pose_, extra_[n_extra_].model)).norm());
    ++n_extra_;
  }
  return gap;
}

LikelihoodTerms HandTracker::final_terms() noexcept {
  // The last comparison of passes evaluated this very hand already (bit-equal
  // pose and joints); otherwise evaluate it.
  if (have_best_ && pose_.R == best_pose_.R && pose_.tx == best_pose_.tx && pose_.ty == best_pose_.ty &&
      pose_.s == best_pose_.s && joints_ == best_joints_)
    return best_terms_;
  return likelihood_.evaluate(pose_, joints_, 0);
}

void HandTracker::finish_frame(FrameResult& out) noexcept {
  out.frame = frame_;
  out.iterations = pass_;
  out.palm = palm_result_;
  if (!frame_has_hand_) {
    hold_frame(frame_, TrackStatus::kNoHand, out);
    return;
  }
  if (!pose_ok_) {
    // No pose this frame: hold the last one and stop extrapolating, so a
    // failure cannot run away with the velocity.
    pose_ = start_pose_;
    have_velocity_ = false;
  } else {
    have_velocity_ = true;
    prev_pose_ = start_pose_;  // the previous frame's pose, for the next prediction
  }
  out.pose = pose_;
  out.joints = joints_;
  out.keypoints = project_keypoints(model_, pose_, joints_);
  if (keypoints_full() && params_.fuse_keypoints) fuse_keypoints(out.keypoints);
  const LikelihoodTerms t = final_terms();
  out.log_likelihood = t.total;
  out.score = likelihood_.silhouette_iou(t);
  out.ess = filter_.estimate().ess;
  if (!pose_ok_)
    out.status = TrackStatus::kPoseFailed;
  else if (filter_status_ != FilterStatus::kOk || (!keypoints_full() && out.score < params_.lost_iou))
    out.status = TrackStatus::kLost;
  else
    out.status = TrackStatus::kOk;
}

void HandTracker::fuse_keypoints(std::array<Eigen::Vector2d, kKeypoints>& keypoints) noexcept {
  const double rate = std::clamp(params_.keypoint_fusion_rate, 0.0, 1.0);
  const double noise = params_.keypoint_noise_px * params_.keypoint_noise_px;
  for (int k = 0; k < kKeypoints; ++k) {
    const auto i = static_cast<size_t>(k);
    if (!(keypoints_->weight[i] > 0)) continue;
    const Eigen::Vector2d residual = keypoints_->uv[i] - keypoints[i];
    double& v = keypoint_variance_[i];
    v = have_keypoint_variance_ ? (1 - rate) * v + rate * residual.squaredNorm() : residual.squaredNorm();
    const double gain = v + noise > 0 ? v / (v + noise) : 1.0;
    keypoints[i] += gain * residual;
  }
  have_keypoint_variance_ = true;
}

void HandTracker::hold_frame(uint64_t frame, TrackStatus status, FrameResult& out) noexcept {
  out.frame = frame;
  out.pose = pose_;
  out.joints = joints_;
  out.keypoints = project_keypoints(model_, pose_, joints_);
  out.score = 0.0;
  out.status = status;
  have_velocity_ = false;
}

void HandTracker::run_passes(const kernels::EdgeMaps& maps, uint64_t frame, FrameResult& out) noexcept {
  begin_frame(maps, frame);
  do {
    pose_step(maps);
    weighting_step();
  } while (resampling_step());
  finish_frame(out);
}

TrackStatus HandTracker::search(const kernels::EdgeMaps& maps, uint64_t frame, FrameResult& out) noexcept {
  likelihood_.prepare_frame(maps);
  if (maps.silhouette_area >= kMinSilhouettePixels) {
    // Candidate postures placed on the silhouette: the open hand (the
    // automatic initialisation) and, after a loss, the last good posture; the
    // best fit seeds a full divide-and-conquer pass, accepted when its
    // estimate explains the silhouette.
    FoundHand best;
    const JointAngles* best_joints = nullptr;
    FoundHand found;
    finder_.find_open_hand(maps, likelihood_, 0, found);
    best = found;
    best_joints = &finder_.open_joints();
    if (have_good_) {
      finder_.fit(maps, last_good_joints_, likelihood_, 0, found);
      if (found.iou > best.iou) {
        best = found;
        best_joints = &last_good_joints_;
      }
    }
    const bool open_hand = best_joints == &finder_.open_joints() && best.iou >= params_.auto_init.min_iou;
    if (open_hand || (have_good_ && best.iou >= params_.auto_init.reacquire_iou)) {
      const JointAngles joints = *best_joints;
      reset(best.pose, joints);
      run_passes(maps, frame, out);
      if (out.status == TrackStatus::kOk && out.score >= params_.auto_init.accept_iou) {
        last_good_pose_ = out.pose;
        last_good_joints_ = out.joints;
        have_good_ = true;
        return out.status;
      }
      initialised_ = false;
    }
  }
  hold_frame(frame, TrackStatus::kSearching, out);
  return out.status;
}

bool HandTracker::start_from_keypoints() noexcept {
  KeypointPose kp;
  if (pose_from_keypoints(model_, *keypoints_, kp) != PoseStatus::kOk) return false;
  reset(kp.pose, joints_from_keypoints(model_, kp, *keypoints_));
  return true;
}

bool HandTracker::start_frame(const kernels::EdgeMaps& maps, uint64_t frame, FrameResult& out) noexcept {
  if (!initialised_ && keypoint_use_ != KeypointUse::kOff) {
    if (!keypoints_->hand || !start_from_keypoints()) {
      hold_frame(frame, TrackStatus::kNoHand, out);
      return false;
    }
  } else if (!initialised_) {
    search(maps, frame, out);
    return false;
  }
  begin_frame(maps, frame);
  return true;
}

void HandTracker::end_frame(FrameResult& out) noexcept {
  finish_frame(out);
  if (!calibrated_ && keypoints_full() && out.status == TrackStatus::kOk && calibration_.add(*keypoints_) &&
      calibration_.frames() >= params_.calibrate_frames) {
    calibrated_ = true;
    // Allocates once; an allocation failure here ends the process (noexcept),
    // as one in configure() would end the start-up.
    adopt_model(calibration_.fit());
  }
  if (out.status == TrackStatus::kOk) {
    lost_run_ = 0;
    last_good_pose_ = out.pose;
    last_good_joints_ = out.joints;
    have_good_ = true;
  } else if (++lost_run_ >= params_.search_after_lost && params_.search_after_lost > 0) {
    initialised_ = false;  // the next frame searches
  }
}

TrackStatus HandTracker::track(const kernels::EdgeMaps& maps, uint64_t frame, FrameResult& out) noexcept {
  if (start_frame(maps, frame, out)) {
    do {
      pose_step(maps);
      weighting_step();
    } while (resampling_step());
    end_frame(out);
  }
  return out.status;
}

}  // namespace handcap
