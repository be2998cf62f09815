#include "engine/filter/joint_refiner.hpp"

#include <algorithm>
#include <cmath>
#include <limits>
#include <span>
#include <utility>

#include <tbb/parallel_for.h>

#include "platform/terminal/signals.hpp"

namespace handcap {

namespace {

// Per-finger start postures (right hand, degrees: flex1, flex2, flex3; the
// abduction is kept from the start): extended, curled, hooked, half-curled,
// and three between them (MCP and PIP three-quarter and quarter curled, PIP
// half curled alone) for the transitions between postures.
struct FingerStart {
  double flex1, flex2, flex3;
};
constexpr std::array<FingerStart, 7> kFingerStarts = {
    {{0, 0, 0}, {80, 95, 63}, {0, 90, 60}, {40, 50, 33}, {60, 75, 50}, {20, 25, 17}, {0, 45, 30}}};
constexpr std::array<FingerStart, 4> kThumbStarts = {{{0, 0, 0}, {40, 40, 35}, {0, 45, 55}, {20, 20, 20}}};
constexpr double kThumbStartAbduction = 10.0;  // the second abduction tried with each thumb start
// Starts scored per finger: the estimate, the previous frame, and the start
// postures (each thumb start twice, at its own and at kThumbStartAbduction).
constexpr size_t kMaxStarts = 2 + std::max(kFingerStarts.size(), 2 * kThumbStarts.size());

}  // namespace

void JointRefiner::configure(const HandModel& model, HandLikelihood* likelihood, tbb::task_arena* arena,
                             const JointRefineParams& params) {
  model_ = &model;
  likelihood_ = likelihood;
  arena_ = arena;
  params_ = params;
  left_ = is_left_hand(model);
}

int JointRefiner::refine_finger(const Pose& pose, const JointAngles& start, const JointAngles* previous, int finger,
                                int slot, bool multi_start, int first_level, int searched_starts,
                                std::array<double, kJointsPerFinger>& out) noexcept {
  JointAngles j = start;
  const auto& lim = model_->fingers[finger].limits;
  const double inv2s2 =
      (previous && params_.smooth_sigma_deg > 0) ? 0.5 / (params_.smooth_sigma_deg * params_.smooth_sigma_deg) : 0.0;
  const double inv2c2 =
      params_.coupling_sigma_deg > 0 ? 0.5 / (params_.coupling_sigma_deg * params_.coupling_sigma_deg) : 0.0;
  // Objective: this finger's likelihood plus the coupling and temporal priors.
  auto objective = [&](const JointAngles& cand) {
    double prior = 0.0;
    if (finger != kThumb && params_.abduction_sigma_range_deg > 0) {
      const double c = std::max(0.0, std::cos(cand[joint_index(finger, kFlex1)] * kRadPerDeg));
      const double sigma = params_.abduction_sigma_min_deg + params_.abduction_sigma_range_deg * c * c;
      const double a = cand[joint_index(finger, kAbd)];
      prior -= a * a / (2.0 * sigma * sigma);
    }
    if (finger != kThumb && params_.hyperextension_sigma_deg > 0) {
      const double h = std::min(0.0, cand[joint_index(finger, kFlex1)]) / params_.hyperextension_sigma_deg;
      prior -= 0.5 * h * h;
    }
    if (inv2c2 > 0 && finger != kThumb) {
      const double d = cand[joint_index(finger, kFlex3)] - params_.dip_pip_ratio * cand[joint_index(finger, kFlex2)];
      prior -= d * d * inv2c2;
    }
    if (inv2s2 > 0)
      for (int s = 0; s < kJointsPerFinger; ++s) {
        const double d = cand[joint_index(finger, s)] - (*previous)[joint_index(finger, s)];
        prior -= d * d * inv2s2;
      }
    return likelihood_->evaluate_finger(pose, cand, slot).total + prior;
  };
  // Every candidate below differs from `start` in this finger only: the rest
  // of the hand is rasterised once (identical to evaluate(pose, cand, slot, 1 << finger)).
  likelihood_->begin_finger(pose, j, finger, slot);
  int evals = 1;
  double best = objective(j);
  // Evaluates one candidate; true (and `best` raised) when it beats the best so far.
  auto improves = [&](const JointAngles& cand) {
    const double l = objective(cand);
    ++evals;
    if (!(l > best)) return false;
    best = l;
    return true;
  };
  auto set_finger = [&](JointAngles& dst, double f1, double abd, double f2, double f3) {
    dst[joint_index(finger, kFlex1)] = std::clamp(f1, lim[kFlex1].lo, lim[kFlex1].hi);
    dst[joint_index(finger, kAbd)] = std::clamp(abd, lim[kAbd].lo, lim[kAbd].hi);
    dst[joint_index(finger, kFlex2)] = std::clamp(f2, lim[kFlex2].lo, lim[kFlex2].hi);
    dst[joint_index(finger, kFlex3)] = std::clamp(f3, lim[kFlex3].lo, lim[kFlex3].hi);
  };
  // Pattern search (coordinate steps, coarse to fine) from `x`, whose
  // objective is `best` on entry; both improved in place.
  auto pattern_search = [&](JointAngles& x) {
    for (size_t level = static_cast<size_t>(first_level); level < params_.steps_deg.size(); ++level) {
      if (platform::stop_signalled()) break;  // SIGINT: keep the best so far, the run ends after this frame
      const double step = params_.steps_deg[level];
      for (int sweep = 0; sweep < params_.sweeps_per_step; ++sweep) {
        bool improved = false;
        for (int slot_j = 0; slot_j < kJointsPerFinger; ++slot_j) {
          if (slot_j == kAbd && !params_.abduction) continue;
          const int k = joint_index(finger, slot_j);
          const double base = x[k];
          double best_value = base;
          for (const double delta : {step, -step}) {
            const double v = std::clamp(base + delta, lim[slot_j].lo, lim[slot_j].hi);
            if (v == base) continue;
            x[k] = v;
            if (improves(x)) {
              best_value = v;
              improved = true;
            }
          }
          x[k] = best_value;
        }
        if (finger == kThumb && params_.abduction) {
          // Diagonal moves of the CMC (flexion, abduction): the two turn the
          // thumb's first segment about nearly the same image direction, so a
          // move along one axis alone often loses where a joint move gains.
          const int kf = joint_index(finger, kFlex1), ka = joint_index(finger, kAbd);
          const double base_f = x[kf], base_a = x[ka];
          double best_f = base_f, best_a = base_a;
          for (const double df : {step, -step})
            for (const double da : {step, -step}) {
              const double vf = std::clamp(base_f + df, lim[kFlex1].lo, lim[kFlex1].hi);
              const double va = std::clamp(base_a + da, lim[kAbd].lo, lim[kAbd].hi);
              if (vf == base_f || va == base_a) continue;
              x[kf] = vf;
              x[ka] = va;
              if (improves(x)) {
                best_f = vf;
                best_a = va;
                improved = true;
              }
            }
          x[kf] = best_f;
          x[ka] = best_a;
        }
        if (!improved) break;
      }
    }
  };
  if (!multi_start) {
    pattern_search(j);
  } else {
    // Every start is scored; the `refined_starts` best are each searched
    // from, and the best result is kept. A start that scores below the
    // current estimate can still lead to a better optimum (the hook of a
    // finger whose PIP is half way there scores below an MCP flexion of the
    // same projected length until the PIP is close).
    struct Start {
      JointAngles x;
      double score;
    };
    std::array<Start, kMaxStarts> cands;
    size_t n = 0;
    auto add = [&](const JointAngles& x) {
      cands[n].x = x;
      cands[n].score = objective(x);
      ++evals;
      ++n;
    };
    cands[n++] = {j, best};
    if (previous) {
      JointAngles c = j;
      set_finger(c, (*previous)[joint_index(finger, kFlex1)], (*previous)[joint_index(finger, kAbd)],
                 (*previous)[joint_index(finger, kFlex2)], (*previous)[joint_index(finger, kFlex3)]);
      add(c);
    }
    const std::span<const FingerStart> starts =
        finger == kThumb ? std::span<const FingerStart>(kThumbStarts) : std::span<const FingerStart>(kFingerStarts);
    for (const auto& s : starts) {
      JointAngles c = j;
      set_finger(c, s.flex1, j[joint_index(finger, kAbd)], s.flex2, s.flex3);
      add(c);
      // The thumb's CMC abduction moves the whole thumb as its flexion does;
      // a wrong abduction kept from the start traps every start (measured:
      // CMC stuck at its flexion limit with the abduction 15 degrees off).
      if (finger == kThumb && j[joint_index(finger, kAbd)] != kThumbStartAbduction) {
        set_finger(c, s.flex1, kThumbStartAbduction, s.flex2, s.flex3);
        add(c);
      }
    }
    // Best first; ties keep the listed order (the estimate first). An
    // insertion sort: at most kMaxStarts (10) entries, and std::stable_sort would
    // allocate its buffer on every call (the hot path allocates nothing).
    for (size_t i = 1; i < n; ++i)
      for (size_t k = i; k > 0 && cands[k].score > cands[k - 1].score; --k) std::swap(cands[k], cands[k - 1]);
    const size_t searched = std::min(n, static_cast<size_t>(std::max(1, searched_starts)));
    double best_overall = -std::numeric_limits<double>::infinity();
    JointAngles best_j = j;
    for (size_t i = 0; i < searched; ++i) {
      JointAngles x = cands[i].x;
      best = cands[i].score;
      pattern_search(x);
      if (best > best_overall) {
        best_overall = best;
        best_j = x;
      }
    }
    best = best_overall;
    j = best_j;
  }
  for (int s = 0; s < kJointsPerFinger; ++s) out[s] = j[joint_index(finger, s)];
  return evals;
}

int JointRefiner::refine(const Pose& pose, JointAngles& joints, const JointAngles* previous, bool multi_start,
                         int fine_levels, int searched_starts) noexcept {
  const RefineJob job{&pose, &joints, multi_start, fine_levels, searched_starts};
  return refine_batch(std::span<const RefineJob>(&job, 1), previous);
}

int JointRefiner::refine_batch(std::span<const RefineJob> jobs, const JointAngles* previous) noexcept {
  if (!params_.enabled || jobs.empty()) return 0;
  const int n_jobs = static_cast<int>(std::min<size_t>(jobs.size(), kMaxJobs));
  const int levels = static_cast<int>(params_.steps_deg.size());
  struct JobState {
    JointAngles start{};
    int first_level = 0;
    bool starts = false;
    int searched = 1;
    std::array<std::array<double, kJointsPerFinger>, kFingers> refined{};
    std::array<int, kFingers> evals{};
  };
  std::array<JobState, kMaxJobs> state;
  for (int i = 0; i < n_jobs; ++i) {
    const RefineJob& job = jobs[static_cast<size_t>(i)];
    JobState& st = state[static_cast<size_t>(i)];
    st.start = clamp_to_limits(*model_, *job.joints);
    st.first_level = job.fine_levels > 0 ? std::max(0, levels - job.fine_levels) : 0;
    st.starts = job.multi_start && params_.multi_start;
    st.searched = job.searched_starts > 0 ? job.searched_starts : params_.refined_starts;
  }
  // Task k: job k / kFingers, finger k % kFingers. Each task reads only its
  // job's start and writes only its own entries, so the result does not
  // depend on which thread (and so which likelihood slot) runs it.
  auto body = [&](int k) {
    const int slot = arena_ ? std::max(0, tbb::this_task_arena::current_thread_index()) : 0;
    const int f = k % kFingers;
    JobState& st = state[static_cast<size_t>(k / kFingers)];
    const RefineJob& job = jobs[static_cast<size_t>(k / kFingers)];
    st.evals[f] = refine_finger(*job.pose, st.start, previous, f, slot, st.starts, st.first_level, st.searched,
                                st.refined[f]);
  };
  const int tasks = n_jobs * kFingers;
  if (arena_) {
    arena_->execute([&] { tbb::parallel_for(0, tasks, body); });
  } else {
    for (int k = 0; k < tasks; ++k) body(k);
  }
  int total = 0;
  for (int i = 0; i < n_jobs; ++i) {
    const JobState& st = state[static_cast<size_t>(i)];
    JointAngles& joints = *jobs[static_cast<size_t>(i)].joints;  // every joint is a finger's: all overwritten
    for (int f = 0; f < kFingers; ++f) {
      for (int sj = 0; sj < kJointsPerFinger; ++sj) joints[joint_index(f, sj)] = st.refined[f][sj];
      total += st.evals[f];
    }
  }
  return total;
}

}  // namespace handcap
