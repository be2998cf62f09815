// Local refinement of the articulation in the full joint space (beyond the
// paper). The configuration space keeps the correlations of natural motion
// but not every posture lies in it (its 7-D PCA of glove data drops a few
// percent of the variance, and a user's postures differ from the glove
// subjects'); after the Monte Carlo step each finger's four joint angles are
// polished against the same likelihood (eq. 8) restricted to that finger's
// sample points (the silhouette terms stay global):
//   1. multi-start: the finger as the filter estimated it, as it was in the
//      previous frame, and in the per-finger versions of the basis postures
//      (extended, curled; plus hooked and half-curled), each scored;
//   2. a pattern search (coordinate steps, coarse to fine) from each of the
//      `refined_starts` best, the best result kept (docs/tuning.md: a start
//      that scores lower may lead to the better optimum).
// Fingers are refined independently from the same starting hand (Jacobi
// style), in parallel, so the result does not depend on the thread count.
#pragma once

#include <array>
#include <span>

#include <tbb/task_arena.h>

#include "engine/filter/hand_likelihood.hpp"

namespace handcap {

// One refinement of a batch (JointRefiner::refine_batch): the arguments of
// refine(). `pose` is borrowed; `joints` is improved in place.
struct RefineJob {
  const Pose* pose = nullptr;
  JointAngles* joints = nullptr;
  bool multi_start = true;
  int fine_levels = 0;
  int searched_starts = 0;
};

struct JointRefineParams {
  bool enabled = true;
  bool multi_start = true;
  // How many of the best-scoring starts each get the pattern search (1: the
  // best start only).
  int refined_starts = 3;
  // Pattern sizes, coarse to fine. The starts (and the filter) place the
  // finger; the search polishes it: with one sweep per size a joint moves at
  // most 3 + 1.5 + 0.75 deg from its start. Coarser sizes let it slide into
  // another posture's basin (docs/tuning.md, "Finer refinement steps":
  // 8-4-2-1 deg gave 3.46 deg mean joint error over seeds 1-20, 3-1.5-0.75
  // gives 3.11 with a quarter fewer evaluations).
  std::array<double, 3> steps_deg = {3.0, 1.5, 0.75};
  int sweeps_per_step = 1;
  bool abduction = true;  // also refine abduction
  // Temporal prior: -(j - j_prev)^2 / (2 sigma^2) per joint, against the
  // previous frame's result. Flexion near full extension changes the image
  // only to second order (1 - cos), so without it those joints wander.
  // Anatomical coupling (paper section 2: "DIP tied to PIP"): a prior
  // -(DIP - ratio PIP)^2 / (2 sigma^2) per finger (not the thumb).
  // From one view only the finger's projected length and its joint lines are
  // seen, so the split between PIP and DIP is otherwise weakly determined.
  double dip_pip_ratio = 2.0 / 3.0;
  double coupling_sigma_deg = 3.0;  // 0: off
  // Anatomy: the MCP's collateral ligaments tighten in flexion, so a curled
  // finger cannot spread (and its abduction is then barely visible). Prior
  // -abd^2 / (2 sigma^2) with sigma = min + range * max(0, cos flex1)^2
  // (not the thumb). range 0: off.
  double abduction_sigma_min_deg = 2.5;
  double abduction_sigma_range_deg = 30.0;
  double smooth_sigma_deg = 0.0;  // 0: off (measured: it slows real posture changes)
  // MCP hyperextension prior (not the thumb): -flex1^2 / (2 sigma^2) for
  // flex1 < 0. A frontal finger flexed by +a or -a at the MCP projects to the
  // same length under scaled orthography, so near full extension the image
  // cannot tell the sign; the real glove recordings the configuration space
  // is learned from (engine/data/PROVENANCE.md) hold 1.6-3.8 % of MCP
  // samples below 0 degrees, per finger (West & Hogan data). 0: off.
  double hyperextension_sigma_deg = 4.0;
};

class JointRefiner {
 public:
  // `likelihood` and `arena` are borrowed (arena may be null: sequential).
  void configure(const HandModel& model, HandLikelihood* likelihood, tbb::task_arena* arena,
                 const JointRefineParams& params);
  // Improves `joints` in place for the given pose (clamped to the model's
  // limits). `previous` (may be null) is another start, e.g. the last frame's
  // result. `steps` limits the pattern search to its last `fine_levels` sizes
  // (0: all). `searched_starts` > 0 overrides JointRefineParams::refined_starts.
  // Returns the number of likelihood evaluations. No allocation.
  int refine(const Pose& pose, JointAngles& joints, const JointAngles* previous = nullptr, bool multi_start = true,
             int fine_levels = 0, int searched_starts = 0) noexcept;
  // Independent refinements (e.g. of the two tilt branches) in one parallel
  // loop over every (job, finger) pair: the same results as refine() called
  // on each job in turn, with the fingers of all jobs balanced over the
  // arena's threads. Jobs beyond kMaxJobs are ignored. Returns the
  // evaluations of all. No allocation.
  static constexpr int kMaxJobs = 2;
  int refine_batch(std::span<const RefineJob> jobs, const JointAngles* previous) noexcept;

 private:
  int refine_finger(const Pose& pose, const JointAngles& start, const JointAngles* previous, int finger, int slot,
                    bool multi_start, int first_level, int searched_starts,
                    std::array<double, kJointsPerFinger>& out) noexcept;
  const HandModel* model_ = nullptr;
  HandLikelihood* likelihood_ = nullptr;
  tbb::task_arena* arena_ = nullptr;
  JointRefineParams params_;
  bool left_ = false;
};

}  // namespace handcap
