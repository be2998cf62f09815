// Calibration of the cardboard hand model (docs/formats.md section 2) to one
// user's open hand seen in several frames (beyond the paper, which takes the
// model's dimensions as given; section 2). docs/calibration.md has the whole
// method and its figures.
//
// Unknowns, all relative to a start model M0 (the built-in one by default):
// - the overall size g (log factor on every length of the model);
// - the palm's width and length (log factors on the palm polygon, the wrist
//   and the finger bases, along x and y of the hand frame);
// - per finger: its length (log factor on its three segments), the positions
//   of its two inner joints (mm moved from one segment to the next, so the
//   tip stays put), the log factors of its three segment widths;
// - the user's open posture, shared by all frames: the five abductions and
//   the thumb's CMC flexion (nuisance: not written to hand.json);
// - per frame the global pose (tx, ty, s, R).
// Every frame's data term is the sub-pixel disagreement between the model's
// silhouette and the frame's (engine/calibration/silhouette_cost.hpp); the
// shape is fitted to all frames jointly by an adaptive coordinate search,
// alternating with a coordinate search of each frame's pose. A weak prior
// pulls the shape toward M0 so that parameters the silhouette cannot see
// (the thumb's metacarpal over the palm) stay at the start model's values.
//
// Scale. Under scaled orthography a model k times larger seen at s / k gives
// the same image: the absolute size is fixed only by a frame whose s is
// known. The frame given with a known pose (the init CSV) has its s held,
// which fixes the model's size in millimetres. Without one (automatic
// initialisation) the first frame's s is held at the value the automatic
// initialisation finds for M0 and the result is rescaled at the end so that
// its open-hand silhouette (facing the camera, M0's open posture) has M0's
// area: the fitted shape is exact, its size is the start model's.
#pragma once

#include <array>
#include <cstdint>
#include <functional>
#include <string>
#include <vector>

#include "engine/calibration/silhouette_cost.hpp"
#include "engine/filter/hand_likelihood.hpp"
#include "engine/io/pose_csv.hpp"
#include "engine/model/hand_model.hpp"
#include "engine/tracker/auto_init.hpp"
#include "kernels/edges/edge_maps.hpp"

namespace handcap::calibration {

struct CalibrationParams {
  int subrows = 6;                  // scanlines per pixel row of the coverage
  int box_margin_px = 3;            // around the silhouette box
  int border_px = 2;                // frames whose silhouette comes this close to the image border are refused
  bool fit_palm = true;
  bool fit_lengths = true;
  bool fit_widths = true;
  bool fit_posture = true;          // abductions and thumb CMC flexion, shared by all frames
  int max_sweeps = 40;              // sweeps over the shape parameters
  // Initial and final coordinate-search steps of the shape.
  double log_step = 0.03, min_log_step = 0.0015;      // log factors
  double shift_step_mm = 1.5, min_shift_step_mm = 0.06;
  double angle_step_deg = 2.0, min_angle_step_deg = 0.1;
  // ... and of the per-frame poses.
  double pose_px_step = 1.0, min_pose_px_step = 0.05;
  double pose_log_scale_step = 0.01, min_pose_log_scale_step = 0.0005;
  double pose_roll_step_deg = 1.0, min_pose_roll_step_deg = 0.05;
  double pose_tilt_step_deg = 2.0, min_pose_tilt_step_deg = 0.2;
  bool fit_tilt = true;             // out-of-plane rotation per frame
  // Prior: pixels of disagreement per frame that a deviation of prior_sigma
  // from M0 costs (log factors: 0.1, joint shifts: 4 mm, angles: 10 degrees).
  double prior_weight = 0.5;
  double min_iou = 0.85;            // frames explained worse after the fit are dropped and the fit redone
  AutoInitParams auto_init;
};

enum class FrameVerdict : uint8_t { kAccepted, kNoSilhouette, kTouchesBorder, kHandNotFound };
const char* to_string(FrameVerdict v) noexcept;

struct CalibratedFrame {
  long long index = 0;
  Pose pose;
  double iou = 0.0;  // of the fitted model
  bool scale_held = false;
};

struct CalibrationResult {
  HandModel model;
  JointAngles posture{};                 // fitted open posture (of `model`)
  std::vector<CalibratedFrame> frames;   // frames used, in order added
  std::vector<long long> dropped;        // frames dropped for a poor fit
  bool scale_from_pose = false;          // true: absolute size from a known s; false: M0's size
  double size_factor = 1.0;              // overall size relative to M0 (exp g, after any rescaling)
  double palm_width_factor = 1.0;        // palm width / M0's, palm length / M0's
  double palm_length_factor = 1.0;
  double iou_mean = 0.0, iou_min = 0.0;
  double disagreement_px = 0.0;          // mean per frame
  long long evaluations = 0;             // frame cost evaluations
  int sweeps = 0;
  double seconds = 0.0;
};

struct CalibrationProgress {
  int sweep = 0, max_sweeps = 0;
  double iou_mean = 0.0;
  double disagreement_px = 0.0;
};

class HandCalibrator {
 public:
  // `start` is M0; width x height the frames' size. Allocates.
  void configure(const HandModel& start, int width, int height, const CalibrationParams& params);

  // Adds one frame (its edge maps from kernels::EdgeExtractor). `known`: the
  // frame's pose and posture when known (an init CSV row); the first known
  // frame holds the scale and gives the starting posture. Without it the
  // pose comes from the automatic initialisation (HandFinder).
  FrameVerdict add_frame(const kernels::EdgeMaps& maps, long long index, const PoseRecord* known = nullptr);
  int frame_count() const noexcept { return static_cast<int>(frames_.size()); }

  // Fits the model to the frames added. Throws std::runtime_error when no frame was added.
  CalibrationResult solve(const std::function<void(const CalibrationProgress&)>& progress = {});

  // The model of a shape vector (exposed for tests).
  const HandModel& start_model() const noexcept { return start_; }

 private:
  struct Frame {
    long long index = 0;
    SilhouetteTarget target;
    Pose pose;                // R, tx, ty, and s: held, or of the model at size g = 0 (s_used = s * exp(-g))
    bool scale_held = false;
    double cost = 0.0;        // at the current shape
    double iou = 0.0;
    SilhouetteCost evaluator;  // own scratch: frames are evaluated in parallel
    long long evaluations = 0;
  };
  struct Param {
    enum Kind : uint8_t { kLog, kShift, kAngle } kind;
    double step = 0.0, min_step = 0.0, sigma = 1.0;
    bool prior = true;
  };

  template <typename Fn>
  void for_each_frame(const Fn& fn);  // fn(i) for every frame, in parallel
  void build_params();
  void apply(const std::vector<double>& theta, HandModel& model, JointAngles& posture, double& g) const;
  double frame_cost(Frame& f, const HandModel& model, const HandGeometry& geom, double g, const Pose& pose,
                    double* iou = nullptr);
  double shape_cost(const std::vector<double>& theta, bool store);
  double prior_cost(const std::vector<double>& theta) const;
  void refine_pose(Frame& f, const HandModel& model, const HandGeometry& geom, double g, double scale_of_steps);
  void refine_poses(const std::vector<double>& theta, double scale_of_steps);
  double size_normalisation(const HandModel& model, const JointAngles& posture);  // factor to M0's area

  HandModel start_;
  JointAngles start_posture_{};
  bool have_posture_ = false;
  int width_ = 0, height_ = 0;
  CalibrationParams params_;
  HandFinder finder_;
  HandLikelihood likelihood_;
  SilhouetteCost cost_;
  std::vector<Frame> frames_;
  std::vector<Param> desc_;
  std::vector<double> costs_;
  long long evaluations_ = 0;
};

// Indices of the shape vector (tests and reports).
inline constexpr int kThetaSize = 1 + 2 + kFingers * 6 + kFingers + 1;

}  // namespace handcap::calibration
