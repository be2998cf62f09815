#include "engine/calibration/hand_calibration.hpp"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <stdexcept>

#include <Eigen/Geometry>
#include <tbb/blocked_range.h>
#include <tbb/parallel_for.h>

#include "engine/model/kinematics.hpp"
#include "engine/synth/postures.hpp"

namespace handcap::calibration {

const char* to_string(FrameVerdict v) noexcept {
  switch (v) {
    case FrameVerdict::kAccepted: return "accepted";
    case FrameVerdict::kNoSilhouette: return "no silhouette";
    case FrameVerdict::kTouchesBorder: return "hand touches the image border";
    case FrameVerdict::kHandNotFound: return "no open hand found";
  }
  return "?";
}

namespace {

// Layout of the shape vector theta.
constexpr int kG = 0;
constexpr int kPalmX = 1, kPalmY = 2;
constexpr int kFinger0 = 3;  // 6 per finger: length, joint shift 1, joint shift 2, widths 0..2
constexpr int finger_param(int f, int k) { return kFinger0 + 6 * f + k; }
constexpr int kAbd0 = kFinger0 + 6 * kFingers;
constexpr int kThumbFlex = kAbd0 + kFingers;
static_assert(kThumbFlex + 1 == kThetaSize);

constexpr double kMinLengthFraction = 0.2;  // a segment keeps this much of its start length

// Frame pose search coordinates.
enum PoseAxis : int { kTx, kTy, kLogS, kRoll, kTiltX, kTiltY, kPoseAxes };

Pose moved(const Pose& p, int axis, double v) {
  Pose q = p;
  switch (axis) {
    case kTx: q.tx += v; break;
    case kTy: q.ty += v; break;
    case kLogS: q.s *= std::exp(v); break;
    case kRoll: q.R = Eigen::AngleAxisd(v * kRadPerDeg, Eigen::Vector3d::UnitZ()).toRotationMatrix() * p.R; break;
    case kTiltX: q.R = Eigen::AngleAxisd(v * kRadPerDeg, Eigen::Vector3d::UnitX()).toRotationMatrix() * p.R; break;
    case kTiltY: q.R = Eigen::AngleAxisd(v * kRadPerDeg, Eigen::Vector3d::UnitY()).toRotationMatrix() * p.R; break;
    default: break;
  }
  return q;
}

}  // namespace

void HandCalibrator::configure(const HandModel& start, int width, int height, const CalibrationParams& params) {
  start_ = start;
  width_ = width;
  height_ = height;
  params_ = params;
  const JointAngles& open = synth::open_posture();
  start_posture_ = clamp_to_limits(start_, is_left_hand(start_) ? mirrored_joints(open) : open);
  have_posture_ = false;
  likelihood_.configure(start_, width, height, LikelihoodParams{}, 1);
  finder_.configure(start_, start_posture_, params_.auto_init);
  cost_.configure(static_cast<int>(start_.palm_polygon.size()), params_.subrows);
  frames_.clear();
  evaluations_ = 0;
}

FrameVerdict HandCalibrator::add_frame(const kernels::EdgeMaps& maps, long long index, const PoseRecord* known) {
  if (maps.silhouette_area <= 0 || maps.silhouette_box.empty()) return FrameVerdict::kNoSilhouette;
  const kernels::PixelBox& sb = maps.silhouette_box;
  const int b = params_.border_px;
  if (sb.x0 < b || sb.y0 < b || sb.x1 > maps.width - 1 - b || sb.y1 > maps.height - 1 - b)
    return FrameVerdict::kTouchesBorder;
  Frame f;
  f.index = index;
  if (known) {
    f.pose = known->pose;
    bool held = false;
    for (const auto& o : frames_) held = held || o.scale_held;
    f.scale_held = !held;
    if (!have_posture_) {
      start_posture_ = clamp_to_limits(start_, known->joints);
      have_posture_ = true;
    }
  } else {
    likelihood_.prepare_frame(maps);
    FoundHand found;
    finder_.fit(maps, start_posture_, likelihood_, 0, found);
    if (found.iou < 0.6) return FrameVerdict::kHandNotFound;
    f.pose = found.pose;
  }
  const int m = params_.box_margin_px;
  const kernels::PixelBox box{std::max(0, sb.x0 - m), std::max(0, sb.y0 - m), std::min(maps.width - 1, sb.x1 + m),
                              std::min(maps.height - 1, sb.y1 + m)};
  f.target.assign(maps.silhouette.data(), maps.width, box);
  f.evaluator.configure(static_cast<int>(start_.palm_polygon.size()), params_.subrows);
  frames_.push_back(std::move(f));
  return FrameVerdict::kAccepted;
}

template <typename Fn>
void HandCalibrator::for_each_frame(const Fn& fn) {
  tbb::parallel_for(tbb::blocked_range<size_t>(0, frames_.size(), 1), [&](const tbb::blocked_range<size_t>& r) {
    for (size_t i = r.begin(); i < r.end(); ++i) fn(i);
  });
}

void HandCalibrator::build_params() {
  desc_.assign(kThetaSize, Param{Param::kLog, params_.log_step, params_.min_log_step, 0.1, true});
  desc_[kG].prior = false;
  auto off = [&](int i) { desc_[i].step = desc_[i].min_step = 0.0; };
  if (!params_.fit_palm) off(kPalmX), off(kPalmY);
  for (int f = 0; f < kFingers; ++f) {
    for (int k : {1, 2}) {
      Param& p = desc_[finger_param(f, k)];
      p = {Param::kShift, params_.shift_step_mm, params_.min_shift_step_mm, 4.0, true};
    }
    if (!params_.fit_lengths)
      for (int k : {0, 1, 2}) off(finger_param(f, k));
    if (!params_.fit_widths)
      for (int k : {3, 4, 5}) off(finger_param(f, k));
  }
  for (int i = kAbd0; i <= kThumbFlex; ++i) {
    desc_[i] = {Param::kAngle, params_.angle_step_deg, params_.min_angle_step_deg, 10.0, true};
    if (!params_.fit_posture) off(i);
  }
}

void HandCalibrator::apply(const std::vector<double>& theta, HandModel& model, JointAngles& posture,
                           double& g) const {
  g = theta[kG];
  model = start_;
  const double fx = std::exp(g + theta[kPalmX]), fy = std::exp(g + theta[kPalmY]);
  for (auto& p : model.palm_polygon) p = {p.x() * fx, p.y() * fy};
  model.wrist = {model.wrist.x() * fx, model.wrist.y() * fy};
  for (int f = 0; f < kFingers; ++f) {
    FingerModel& fm = model.fingers[static_cast<size_t>(f)];
    const FingerModel& f0 = start_.fingers[static_cast<size_t>(f)];
    fm.base = {f0.base.x() * fx, f0.base.y() * fy};
    const double t = std::exp(g + theta[finger_param(f, 0)]);
    const double d1 = theta[finger_param(f, 1)], d2 = theta[finger_param(f, 2)];
    const std::array<double, 3> l = {f0.lengths[0] + d1, f0.lengths[1] - d1 + d2, f0.lengths[2] - d2};
    for (int k = 0; k < 3; ++k) {
      fm.lengths[static_cast<size_t>(k)] = t * std::max(kMinLengthFraction * f0.lengths[static_cast<size_t>(k)], l[static_cast<size_t>(k)]);
      fm.widths[static_cast<size_t>(k)] = f0.widths[static_cast<size_t>(k)] * std::exp(g + theta[finger_param(f, 3 + k)]);
    }
  }
  posture = start_posture_;
  for (int f = 0; f < kFingers; ++f) posture[joint_index(f, kAbd)] += theta[kAbd0 + f];
  posture[joint_index(kThumb, kFlex1)] += theta[kThumbFlex];
}

double HandCalibrator::frame_cost(Frame& f, const HandModel& model, const HandGeometry& geom, double g,
                                  const Pose& pose, double* iou) {
  Pose p = pose;
  if (!f.scale_held) p.s = pose.s * std::exp(-g);
  ++f.evaluations;
  const CoverageTerms t = f.evaluator.evaluate(model, geom, p, f.target);
  if (iou) *iou = t.iou;
  return t.disagreement;
}

double HandCalibrator::prior_cost(const std::vector<double>& theta) const {
  double sum = 0.0;
  for (int i = 0; i < kThetaSize; ++i) {
    if (!desc_[i].prior) continue;
    const double z = theta[i] / desc_[i].sigma;
    sum += z * z;
  }
  return params_.prior_weight * static_cast<double>(frames_.size()) * sum;
}

double HandCalibrator::shape_cost(const std::vector<double>& theta, bool store) {
  HandModel model;
  JointAngles posture;
  double g = 0;
  apply(theta, model, posture, g);
  const HandGeometry geom = forward_kinematics(model, posture);
  costs_.resize(frames_.size());
  for_each_frame([&](size_t i) {
    Frame& f = frames_[i];
    double iou = 0;
    costs_[i] = frame_cost(f, model, geom, g, f.pose, store ? &iou : nullptr);
    if (store) {
      f.cost = costs_[i];
      f.iou = iou;
    }
  });
  double sum = prior_cost(theta);
  for (const double c : costs_) sum += c;  // in frame order: the same sum on any thread count
  return sum;
}

void HandCalibrator::refine_pose(Frame& f, const HandModel& model, const HandGeometry& geom, double g,
                                 double scale_of_steps) {
  const std::array<double, kPoseAxes> min_step = {params_.min_pose_px_step,        params_.min_pose_px_step,
                                                  params_.min_pose_log_scale_step, params_.min_pose_roll_step_deg,
                                                  params_.min_pose_tilt_step_deg,  params_.min_pose_tilt_step_deg};
  std::array<double, kPoseAxes> step = {params_.pose_px_step,        params_.pose_px_step,
                                        params_.pose_log_scale_step, params_.pose_roll_step_deg,
                                        params_.pose_tilt_step_deg,  params_.pose_tilt_step_deg};
  std::array<bool, kPoseAxes> on{};
  on.fill(true);
  on[kLogS] = !f.scale_held;
  on[kTiltX] = on[kTiltY] = params_.fit_tilt;
  for (int a = 0; a < kPoseAxes; ++a) step[a] = std::max(min_step[a], step[a] * scale_of_steps);
  double best = frame_cost(f, model, geom, g, f.pose);
  for (int sweep = 0; sweep < 60; ++sweep) {
    bool active = false;
    for (int a = 0; a < kPoseAxes; ++a) {
      if (!on[a]) continue;
      if (step[a] < min_step[a]) continue;
      active = true;
      bool improved = false;
      for (const double sign : {1.0, -1.0}) {
        const Pose q = moved(f.pose, a, sign * step[a]);
        const double c = frame_cost(f, model, geom, g, q);
        if (c < best - 1e-9) {
          best = c;
          f.pose = q;
          improved = true;
          break;
        }
      }
      step[a] *= improved ? 1.5 : 0.5;
    }
    if (!active) break;
  }
  f.cost = best;
}

void HandCalibrator::refine_poses(const std::vector<double>& theta, double scale_of_steps) {
  HandModel model;
  JointAngles posture;
  double g = 0;
  apply(theta, model, posture, g);
  const HandGeometry geom = forward_kinematics(model, posture);
  for_each_frame([&](size_t i) { refine_pose(frames_[i], model, geom, g, scale_of_steps); });
}

double HandCalibrator::size_normalisation(const HandModel& model, const JointAngles& posture) {
  // Open-hand silhouette area (facing the camera) of a model, in mm^2.
  auto area = [&](const HandModel& m) {
    Pose p;
    p.R = palm_facing_rotation();
    p.s = 4.0;
    SilhouetteTarget empty;
    empty.assign(nullptr, 0, kernels::PixelBox{});
    return cost_.evaluate(m, forward_kinematics(m, posture), p, empty).model_area / (p.s * p.s);
  };
  const double a0 = area(start_), a1 = area(model);
  if (!(a0 > 0) || !(a1 > 0)) return 1.0;
  return std::sqrt(a0 / a1);
}

CalibrationResult HandCalibrator::solve(const std::function<void(const CalibrationProgress&)>& progress) {
  if (frames_.empty()) throw std::runtime_error("calibration: no usable frame");
  const auto t0 = std::chrono::steady_clock::now();
  CalibrationResult res;
  bool held = false;
  for (const auto& f : frames_) held = held || f.scale_held;
  res.scale_from_pose = held;
  if (!held) frames_.front().scale_held = true;
  build_params();
  std::vector<double> theta(kThetaSize, 0.0);
  std::vector<double> step(kThetaSize);
  for (int i = 0; i < kThetaSize; ++i) step[i] = desc_[i].step;

  // The frames' poses at the start model, then shape and poses in turn.
  refine_poses(theta, 1.0);
  for (int attempt = 0; attempt < 2; ++attempt) {
    double best = shape_cost(theta, true);
    int sweep = 0;
    for (; sweep < params_.max_sweeps; ++sweep) {
      bool active = false;
      for (int i = 0; i < kThetaSize; ++i) {
        if (desc_[i].min_step <= 0.0 || step[i] < desc_[i].min_step) continue;
        active = true;
        bool improved = false;
        for (const double sign : {1.0, -1.0}) {
          std::vector<double> t = theta;
          t[i] += sign * step[i];
          const double c = shape_cost(t, false);
          if (c < best - 1e-9 * std::max(1.0, best)) {
            best = c;
            theta = std::move(t);
            improved = true;
            break;
          }
        }
        step[i] = improved ? std::min(step[i] * 1.5, 2.0 * desc_[i].step) : step[i] * 0.5;
      }
      // The poses follow the shape with steps that shrink as the shape settles.
      double rel = 0.0;
      for (int i = 0; i < kThetaSize; ++i)
        if (desc_[i].step > 0) rel = std::max(rel, step[i] / desc_[i].step);
      refine_poses(theta, std::clamp(rel, 0.1, 1.0));
      best = shape_cost(theta, true);
      if (progress) {
        CalibrationProgress p;
        p.sweep = sweep + 1;
        p.max_sweeps = params_.max_sweeps;
        p.disagreement_px = 0;
        for (const auto& f : frames_) {
          p.iou_mean += f.iou / static_cast<double>(frames_.size());
          p.disagreement_px += f.cost / static_cast<double>(frames_.size());
        }
        progress(p);
      }
      if (!active) break;
    }
    res.sweeps += sweep + 1;
    // Frames the fitted hand explains poorly (not the open hand, a bad start)
    // are dropped and the fit repeated once from where it is.
    std::vector<Frame> kept;
    for (auto& f : frames_) {
      if (f.iou >= params_.min_iou || f.scale_held)
        kept.push_back(std::move(f));
      else {
        res.dropped.push_back(f.index);
        evaluations_ += f.evaluations;
      }
    }
    const bool changed = kept.size() != frames_.size();
    frames_ = std::move(kept);
    if (!changed) break;
    for (int i = 0; i < kThetaSize; ++i) step[i] = std::max(desc_[i].min_step * 4.0, 0.25 * desc_[i].step);
    refine_poses(theta, 0.25);
  }
  shape_cost(theta, true);

  double g = 0;
  apply(theta, res.model, res.posture, g);
  res.model.name = start_.name.empty() ? "calibrated" : start_.name + "-calibrated";
  double k = 1.0;  // final rescaling when the size is not known
  if (!res.scale_from_pose) {
    k = size_normalisation(res.model, res.posture);
    res.model = scaled(res.model, k);
  }
  res.size_factor = std::exp(g) * k;
  res.palm_width_factor = std::exp(g + theta[kPalmX]) * k;
  res.palm_length_factor = std::exp(g + theta[kPalmY]) * k;
  res.iou_min = 1.0;
  for (const auto& f : frames_) {
    CalibratedFrame cf;
    cf.index = f.index;
    cf.pose = f.pose;
    if (!f.scale_held) cf.pose.s = f.pose.s * std::exp(-g);
    cf.pose.s /= k;
    cf.iou = f.iou;
    cf.scale_held = f.scale_held;
    res.frames.push_back(cf);
    res.iou_mean += f.iou / static_cast<double>(frames_.size());
    res.iou_min = std::min(res.iou_min, f.iou);
    res.disagreement_px += f.cost / static_cast<double>(frames_.size());
  }
  res.evaluations = evaluations_;
  for (const auto& f : frames_) res.evaluations += f.evaluations;
  res.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  return res;
}

}  // namespace handcap::calibration
