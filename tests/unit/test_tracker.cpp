// The divide-and-conquer tracker (engine/tracker/hand_tracker, paper section 5)
// and the automatic initialisation (engine/tracker/auto_init) on short
// synthetic sequences (engine/synth, paper section 6.1) run through the
// product's edge stage: accuracy from the true initial state, thread-count
// determinism, the open hand found at an unknown place / turn / scale, and
// blank frames reported as non-ok rows with tracking recovering after them.
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <vector>

#include <gtest/gtest.h>

#include "engine/eval/accuracy.hpp"
#include "engine/io/pose_csv.hpp"
#include "engine/model/kinematics.hpp"
#include "engine/pose/planar_pose.hpp"
#include "engine/space/configuration_space.hpp"
#include "engine/synth/synth.hpp"
#include "engine/tracker/auto_init.hpp"
#include "engine/tracker/hand_tracker.hpp"
#include "platform/sinks/result_writer.hpp"
#include "engine/tracker/track_input.hpp"
#include "engine/tracker/track_loop.hpp"
#include "kernels/random/counter_rng.hpp"
#include "tests/support/test_support.hpp"
#include "tests/unit/test_filter_fixtures.hpp"

using namespace handcap;

namespace {

constexpr int kW = 640, kH = 480;

double joint_error(const JointAngles& a, const JointAngles& b) {
  double e = 0.0;
  for (int k = 0; k < kJoints; ++k) e += std::fabs(a[k] - b[k]);
  return e / kJoints;
}

double keypoint_error(const HandModel& m, const FrameResult& r, const PoseRecord& truth) {
  const auto t = project_keypoints(m, truth.pose, truth.joints);
  double e = 0.0;
  for (int k = 0; k < kKeypoints; ++k) e += (r.keypoints[k] - t[k]).norm();
  return e / kKeypoints;
}

synth::MotionOptions motion(int frames, uint64_t seed, double speed) {
  synth::MotionOptions mo;
  mo.frames = frames;
  mo.seed = seed;
  mo.width = kW;
  mo.height = kH;
  mo.speed = speed;  // > 1: the fingers start moving within the first frames
  return mo;
}

struct Track {
  std::vector<FrameResult> results;
  std::vector<PoseRecord> rows;  // as PoseRecords, for evaluate_accuracy
};

Track track_sequence(const HandModel& model, const std::vector<PoseRecord>& truth, int threads) {
  // The edge stage exactly as `handcap track` configures it.
  test::RenderedFrames frames(model, kW, kH, synth::RenderOptions{}, edge_params_for(TrackOptions{}));
  HandTracker tracker;
  tracker.configure(model, space::default_space(), kW, kH, TrackerParams{}, threads);
  tracker.reset(truth[0].pose, truth[0].joints);
  Track t;
  for (size_t f = 0; f < truth.size(); ++f) {
    frames.render(truth[f], 1000 + f);
    FrameResult r;
    tracker.track(frames.maps(), f, r);
    t.results.push_back(r);
    PoseRecord rec;
    rec.frame = static_cast<int>(f);
    rec.pose = r.pose;
    rec.joints = r.joints;
    rec.status = status_text(r.status);
    t.rows.push_back(rec);
  }
  return t;
}

}  // namespace

TEST(HandTracker, TracksASyntheticSequenceFromTheTrueInitialState) {
  const HandModel& model = default_hand_model();
  const std::vector<PoseRecord> truth = synth::make_motion(model, motion(20, 3, 2.0));
  // The sequence moves the fingers (not a rigid open hand all along).
  ASSERT_GT(joint_error(truth.front().joints, truth.back().joints), 5.0);
  const Track t = track_sequence(model, truth, 2);
  double worst_kp = 0.0;
  for (size_t f = 0; f < truth.size(); ++f) {
    EXPECT_EQ(t.results[f].status, TrackStatus::kOk) << "frame " << f;
    EXPECT_EQ(t.results[f].frame, f);
    EXPECT_GT(t.results[f].score, 0.9) << "frame " << f;  // measured: docs/tuning.md
    worst_kp = std::max(worst_kp, keypoint_error(model, t.results[f], truth[f]));
  }
  const AccuracyReport acc = evaluate_accuracy(model, truth, t.rows);
  EXPECT_EQ(acc.frames, 20);
  EXPECT_EQ(acc.not_ok, 0);
  std::printf("joints %.2f deg, keypoints %.2f px (worst frame %.2f), tx %.2f, ty %.2f px, psi %.2f, 3-D rotation %.2f deg\n",
              acc.joints_mean, acc.keypoints, worst_kp, acc.tx, acc.ty, acc.psi, acc.rotation3d);
  // The accuracy is one trajectory of a chaotic search, not a property of
  // the code (the aarch64 build parts ways from x86-64 in the last bit), so
  // the bounds leave a wide margin over the measured figures: docs/tuning.md,
  // "Figures the unit tests are checked against".
  EXPECT_LT(acc.joints_mean, 5.5);
  EXPECT_LT(acc.keypoints, 2.5);
  EXPECT_LT(worst_kp, 10.0);
  EXPECT_LT(acc.tx, 1.0);
  EXPECT_LT(acc.ty, 1.0);
  EXPECT_LT(acc.psi, 1.0);
  EXPECT_LT(acc.rotation3d, 5.0);
}

TEST(HandTracker, SameResultsForOneAndTwoThreads) {
  const HandModel& model = default_hand_model();
  const std::vector<PoseRecord> truth = synth::make_motion(model, motion(5, 8, 2.0));
  const Track a = track_sequence(model, truth, 1), b = track_sequence(model, truth, 2);
  for (size_t f = 0; f < truth.size(); ++f) {
    EXPECT_EQ(a.results[f].joints, b.results[f].joints) << f;
    EXPECT_EQ(a.results[f].pose.R, b.results[f].pose.R) << f;
    EXPECT_EQ(a.results[f].pose.tx, b.results[f].pose.tx) << f;
    EXPECT_EQ(a.results[f].pose.ty, b.results[f].pose.ty) << f;
    EXPECT_EQ(a.results[f].pose.s, b.results[f].pose.s) << f;
    EXPECT_EQ(a.results[f].log_likelihood, b.results[f].log_likelihood) << f;
    EXPECT_EQ(a.results[f].ess, b.results[f].ess) << f;
  }
}

TEST(HandFinder, FindsAnOpenHandAtAnUnknownPlaceTurnAndScale) {
  const HandModel& model = default_hand_model();
  test::RenderedFrames frames(model, kW, kH);
  HandLikelihood like;
  like.configure(model, kW, kH, LikelihoodParams{}, 1);
  HandFinder finder;
  finder.configure(model, synth::open_posture(), AutoInitParams{});
  kernels::CounterRng rng(99);
  double worst_px = 0, worst_deg = 0, worst_scale = 0;
  for (int trial = 0; trial < 6; ++trial) {
    // Anywhere the hand fits, any turn (fingers up, sideways or down), a range of sizes.
    const double s = 0.9 + 0.6 * rng.uniform();
    const double psi = -180.0 + 360.0 * rng.uniform();
    // One draw per statement: the evaluation order of function arguments is
    // unspecified (GCC: right to left on x86-64, left to right on aarch64).
    // ty before tx, the order the x86-64 build has always used.
    const double ty = 170 + 140 * rng.uniform();
    const double tx = 220 + 200 * rng.uniform();
    const Pose truth = test::frontal_pose(tx, ty, s, psi);
    ASSERT_EQ(frames.render(test::record(truth, synth::open_posture()), 500 + trial), kernels::EdgeStatus::kOk);
    like.prepare_frame(frames.maps());
    FoundHand found;
    EXPECT_TRUE(finder.find_open_hand(frames.maps(), like, 0, found)) << "trial " << trial << " iou " << found.iou;
    const double dpx = std::hypot(found.pose.tx - truth.tx, found.pose.ty - truth.ty);
    const double ddeg = rotation_angle_between_deg(found.pose.R, truth.R);
    const double dscale = std::fabs(found.pose.s / truth.s - 1.0);
    worst_px = std::max(worst_px, dpx);
    worst_deg = std::max(worst_deg, ddeg);
    worst_scale = std::max(worst_scale, dscale);
    EXPECT_GT(found.iou, 0.93);  // measured: docs/tuning.md
  }
  // Worst-case bounds (measured: docs/tuning.md).
  EXPECT_LT(worst_px, 2.0);
  EXPECT_LT(worst_deg, 1.5);
  EXPECT_LT(worst_scale, 0.015);
  // No hand: nothing found.
  frames.render(test::record(test::frontal_pose(320, 240, 1.2), synth::open_posture()), 7, true);
  like.prepare_frame(frames.maps());
  FoundHand none;
  EXPECT_FALSE(finder.find_open_hand(frames.maps(), like, 0, none));
}

TEST(HandTracker, AutomaticInitialisationStartsTracking) {
  // No initial state: the tracker searches, finds the open hand on the first
  // frame and tracks from there.
  const HandModel& model = default_hand_model();
  synth::MotionOptions mo = motion(6, 21, 1.0);
  mo.random_start = true;
  mo.rigid = true;
  const std::vector<PoseRecord> truth = synth::make_motion(model, mo);
  test::RenderedFrames frames(model, kW, kH, synth::RenderOptions{}, edge_params_for(TrackOptions{}));
  HandTracker tracker;
  tracker.configure(model, space::default_space(), kW, kH, TrackerParams{}, 2);
  tracker.start_searching();
  EXPECT_FALSE(tracker.initialised());
  for (size_t f = 0; f < truth.size(); ++f) {
    frames.render(truth[f], 2000 + f);
    FrameResult r;
    tracker.track(frames.maps(), f, r);
    const double kp = keypoint_error(model, r, truth[f]);
    EXPECT_EQ(r.status, TrackStatus::kOk) << "frame " << f;
    EXPECT_LT(kp, 2.0) << "frame " << f;  // measured: docs/tuning.md
  }
  EXPECT_TRUE(tracker.initialised());
}

TEST(HandTracker, BlankFramesGiveNoHandRowsAndTrackingRecovers) {
  // End to end through the sequence folder (`handcap synth --blank 5:4`), the
  // sequential track loop and the result writer: the rows of the blanked
  // frames are not ok and hold the last estimate: no_hand, until the gap
  // reaches search_after_lost frames and the tracker searches again
  // (re-acquisition of the last good posture; a frame without a hand while
  // searching says "searching"); the rows after the gap are ok and accurate.
  const HandModel& model = default_hand_model();
  constexpr int kFrames = 14, kFirstBlank = 5, kBlank = 4;
  ASSERT_GE(kBlank, TrackerParams{}.search_after_lost);
  test::TempDir dir;
  synth::SynthOptions so;
  so.motion = motion(kFrames, 7, 1.5);
  so.blank = {{kFirstBlank, kBlank}};
  synth::write_sequence(dir.path(), model, so);
  TrackInput in = open_track_input(dir.path(), "", "");
  ASSERT_TRUE(in.init.has_value());
  ResultWriter writer;
  const std::string csv = dir.file("track.csv");
  writer.open(csv, "", in.model, in.info.width, in.info.height, 30.0);
  TrackOptions opt;
  opt.threads = 2;
  const TrackSummary sum = track_sequential(in, space::default_space(), opt, writer);
  ASSERT_TRUE(writer.close());
  EXPECT_EQ(sum.frames, kFrames);
  const int search_after = TrackerParams{}.search_after_lost;
  EXPECT_EQ(sum.no_hand, search_after);
  EXPECT_EQ(sum.searching, kBlank - search_after);
  EXPECT_EQ(sum.ok, kFrames - kBlank);
  const std::vector<PoseRecord> rows = read_pose_csv(csv);
  const std::vector<PoseRecord> truth = read_pose_csv(in.truth_path);
  ASSERT_EQ(rows.size(), static_cast<size_t>(kFrames));
  ASSERT_EQ(truth.size(), static_cast<size_t>(kFrames));
  double worst_kp = 0.0, worst_joints = 0.0;
  for (int f = 0; f < kFrames; ++f) {
    const PoseRecord& r = rows[f];
    EXPECT_EQ(r.frame, f);
    const bool blank = f >= kFirstBlank && f < kFirstBlank + kBlank;
    const bool searching = blank && f >= kFirstBlank + search_after;
    EXPECT_EQ(r.status, !blank ? "ok" : searching ? "searching" : "no_hand") << "frame " << f;
    if (blank) {
      // Held: the estimate of the last frame before the gap, score 0.
      EXPECT_EQ(r.pose.tx, rows[kFirstBlank - 1].pose.tx);
      EXPECT_EQ(r.pose.ty, rows[kFirstBlank - 1].pose.ty);
      EXPECT_EQ(r.joints, rows[kFirstBlank - 1].joints);
      EXPECT_EQ(r.score, 0.0);
      continue;
    }
    FrameResult fr;
    fr.keypoints = project_keypoints(model, r.pose, r.joints);
    const double kp = keypoint_error(model, fr, truth[f]), je = joint_error(r.joints, truth[f].joints);
    EXPECT_GT(r.score, 0.8) << "frame " << f;
    worst_kp = std::max(worst_kp, kp);
    worst_joints = std::max(worst_joints, je);
  }
  // The hand moved during the gap: the held estimate is off on the first frame after it.
  FrameResult held;
  held.keypoints = project_keypoints(model, rows[kFirstBlank].pose, rows[kFirstBlank].joints);
  const double held_kp = keypoint_error(model, held, truth[kFirstBlank + kBlank]);
  // (Measured: docs/tuning.md.)
  EXPECT_GT(held_kp, 3.0);
  EXPECT_LT(worst_kp, 2.5);
  EXPECT_LT(worst_joints, 8.0);
}

namespace {
// The other tilt branch of `p` (the palm projects exactly as before).
Pose other_tilt_branch(const Pose& p) {
  Pose m = p;
  m.R = mirrored_tilt(p.R);
  return m;
}

struct BranchRun {
  double start_error = 0.0;   // deg, after the frames tracked on the wrong branch
  double final_error = 0.0;   // deg, mean over the last frames
};

// Tracks `settle` frames from truth[first] started on the wrong tilt branch
// with the branch comparisons off (the fingers get fitted to that branch),
// then restarts from that state with `params` and tracks up to first + count;
// the mean rotation error of the last `last` frames.
BranchRun track_from_the_wrong_branch(const HandModel& model, const std::vector<PoseRecord>& truth, int first,
                                      int settle, int count, int last, const TrackerParams& params) {
  test::RenderedFrames frames(model, kW, kH, synth::RenderOptions{}, edge_params_for(TrackOptions{}));
  TrackerParams stuck = params;
  stuck.branch_by_likelihood = false;  // the branch nearest the prediction is kept
  HandTracker tracker;
  tracker.configure(model, space::default_space(), kW, kH, stuck, 2);
  tracker.reset(other_tilt_branch(truth[first].pose), truth[first].joints);
  int f = first;
  FrameResult r;
  for (; f < first + settle; ++f) {
    frames.render(truth[f], 3000 + f);
    tracker.track(frames.maps(), f, r);
  }
  BranchRun run;
  run.start_error = rotation_angle_between_deg(r.pose.R, truth[f - 1].pose.R);
  tracker.configure(model, space::default_space(), kW, kH, params, 2);
  tracker.reset(r.pose, r.joints);
  double sum = 0.0;
  for (; f < first + count; ++f) {
    frames.render(truth[f], 3000 + f);
    tracker.track(frames.maps(), f, r);
    if (f >= first + count - last) sum += rotation_angle_between_deg(r.pose.R, truth[f].pose.R);
  }
  run.final_error = sum / last;
  return run;
}
}  // namespace

TEST(HandTracker, StartedOnTheWrongTiltBranchTheRefinedComparisonFindsTheTrueOne) {
  // Seed 1 of `handcap synth`: the palm tilted in depth while the ring and
  // little fingers curl. The tracker is put on the mirrored tilt (the
  // Appendix's other solution) and left there a few frames, so that the
  // fingers are fitted to it. The plain comparison of the two branches at the
  // current joints then keeps the wrong one; refining the other branch's
  // fingers too before comparing finds the true one.
  const HandModel& model = default_hand_model();
  const std::vector<PoseRecord> truth = synth::make_motion(model, motion(200, 1, 1.0));
  // Frames 80-82 on the wrong branch, then 83-89; the error of the last three.
  constexpr int kFirst = 80, kSettle = 3, kCount = 10, kLast = 3;
  TrackerParams refined, plain;
  plain.branch_by_refinement = false;
  const BranchRun with = track_from_the_wrong_branch(model, truth, kFirst, kSettle, kCount, kLast, refined);
  const BranchRun without = track_from_the_wrong_branch(model, truth, kFirst, kSettle, kCount, kLast, plain);
  std::printf("wrong branch: %.1f deg off; last frames: refined comparison %.2f deg, plain %.2f deg\n",
              with.start_error, with.final_error, without.final_error);
  // (Measured: docs/tuning.md.)
  ASSERT_GT(with.start_error, 10.0);
  EXPECT_LT(with.final_error, 4.0);
  EXPECT_GT(without.final_error, 10.0);
}

TEST(HandTracker, ALaterPassIsKeptOnlyWhenItRaisesTheLikelihood) {
  // One frame from the same state with one pass and with two: the first pass
  // is the same computation, so with keep_better_pass the two-pass result
  // scores at least as high. Without it, the second pass (the pose with the
  // fingertips as extra points) lowers the likelihood on some frames
  // (measured: docs/tuning.md).
  const HandModel& model = default_hand_model();
  const std::vector<PoseRecord> truth = synth::make_motion(model, motion(200, 1, 1.0));
  test::RenderedFrames frames(model, kW, kH, synth::RenderOptions{}, edge_params_for(TrackOptions{}));
  auto score = [&](int frame, int iterations, bool keep_better) {
    TrackerParams p;
    p.iterations = iterations;
    p.keep_better_pass = keep_better;
    p.converged_tip_px = -1.0;  // the second pass on every frame
    HandTracker tracker;
    tracker.configure(model, space::default_space(), kW, kH, p, 2);
    tracker.reset(truth[frame - 1].pose, truth[frame - 1].joints);
    FrameResult r;
    tracker.track(frames.maps(), frame, r);
    EXPECT_EQ(r.status, TrackStatus::kOk);
    return r.log_likelihood;
  };
  int lowered_without = 0, lowered_with = 0;
  for (int frame = 60; frame < 100; frame += 4) {
    frames.render(truth[frame], 4000 + frame);
    const double one = score(frame, 1, true);
    if (score(frame, 2, false) < one) ++lowered_without;
    if (score(frame, 2, true) < one) ++lowered_with;
  }
  std::printf("frames where the second pass lowered the likelihood: %d of 10 without the check, %d with\n",
              lowered_without, lowered_with);
  EXPECT_GT(lowered_without, 0);
  EXPECT_EQ(lowered_with, 0);
}

TEST(HandTracker, TheFrameScoreIsTheLikelihoodOfTheHandReturned) {
  // The score and log-likelihood of a frame come from the evaluation its last
  // pass comparison already made when that hand is the one returned (no
  // second evaluation); whichever path, they must be those of the result.
  const HandModel& model = default_hand_model();
  const std::vector<PoseRecord> truth = synth::make_motion(model, motion(200, 1, 1.0));
  test::RenderedFrames frames(model, kW, kH, synth::RenderOptions{}, edge_params_for(TrackOptions{}));
  struct Setting {
    int iterations;
    bool keep_better;
  };
  for (const Setting set : {Setting{1, true}, Setting{2, true}, Setting{2, false}}) {
    TrackerParams p;
    p.iterations = set.iterations;
    p.keep_better_pass = set.keep_better;
    HandTracker tracker;
    tracker.configure(model, space::default_space(), kW, kH, p, 2);
    tracker.reset(truth[59].pose, truth[59].joints);
    for (int frame = 60; frame < 68; ++frame) {
      frames.render(truth[frame], 5000 + frame);
      FrameResult r;
      tracker.track(frames.maps(), frame, r);
      ASSERT_EQ(r.status, TrackStatus::kOk) << frame;
      const LikelihoodTerms t = tracker.likelihood().evaluate(r.pose, r.joints, 0);
      EXPECT_EQ(r.log_likelihood, t.total) << set.iterations << " passes, frame " << frame;
      EXPECT_EQ(r.score, tracker.likelihood().silhouette_iou(t)) << set.iterations << " passes, frame " << frame;
      EXPECT_GT(r.score, 0.9);
    }
  }
}

TEST(HandTracker, AnotherPassRunsOnlyWhileAFoundTipIsOffTheEstimate) {
  // Section 5 iterates until the change is small: TrackerParams::
  // converged_tip_px. With a tolerance nothing exceeds, every frame stops
  // after its first pass, exactly as with one pass; with -1 every frame runs
  // both; with 2 px some frames need the second pass and some do not.
  const HandModel& model = default_hand_model();
  const std::vector<PoseRecord> truth = synth::make_motion(model, motion(200, 1, 1.0));
  test::RenderedFrames frames(model, kW, kH, synth::RenderOptions{}, edge_params_for(TrackOptions{}));
  auto run = [&](int iterations, double tolerance) {
    TrackerParams p;
    p.iterations = iterations;
    p.converged_tip_px = tolerance;
    HandTracker tracker;
    tracker.configure(model, space::default_space(), kW, kH, p, 2);
    tracker.reset(truth[99].pose, truth[99].joints);
    std::vector<FrameResult> out;
    for (int frame = 100; frame < 112; ++frame) {
      frames.render(truth[frame], 6000 + frame);
      FrameResult r;
      tracker.track(frames.maps(), frame, r);
      out.push_back(r);
    }
    return out;
  };
  auto passes = [](const std::vector<FrameResult>& rs, int n) {
    return std::count_if(rs.begin(), rs.end(), [n](const FrameResult& r) { return r.iterations == n; });
  };
  const auto one = run(1, -1.0), never = run(2, 1e6), always = run(2, -1.0), tolerant = run(2, 2.0);
  EXPECT_EQ(passes(never, 1), 12);
  EXPECT_EQ(passes(always, 2), 12);
  for (size_t i = 0; i < one.size(); ++i) {
    EXPECT_EQ(never[i].joints, one[i].joints) << i;
    EXPECT_EQ(never[i].pose.R, one[i].pose.R) << i;
    EXPECT_EQ(never[i].log_likelihood, one[i].log_likelihood) << i;
  }
  std::printf("second passes with a 2 px tolerance: %ld of 12 frames\n", static_cast<long>(passes(tolerant, 2)));
  EXPECT_GT(passes(tolerant, 2), 0);
  EXPECT_GT(passes(tolerant, 1), 0);
}

// Keypoints as observations (HandTracker::set_keypoints, kFull): with the
// true keypoints of a synthetic sequence (and their depths, world points from
// the truth), the tracker starts by itself from the first frame's keypoints
// - no initial state given, no open hand needed - and follows the sequence;
// a frame whose observation has no hand is a no_hand row; the fused output
// keypoints stay on the observed ones.
TEST(HandTracker, StartsAndTracksFromKeypointObservations) {
  const HandModel& model = default_hand_model();
  const std::vector<PoseRecord> truth = synth::make_motion(model, motion(12, 5, 2.0));
  test::RenderedFrames frames(model, kW, kH, synth::RenderOptions{}, edge_params_for(TrackOptions{}));
  HandTracker tracker;
  tracker.configure(model, space::default_space(), kW, kH, TrackerParams{}, 2);
  tracker.start_searching();
  std::vector<PoseRecord> rows;
  for (size_t f = 0; f < truth.size(); ++f) {
    frames.render(truth[f], 2000 + f);
    const HandGeometry g = forward_kinematics(model, truth[f].joints);
    KeypointObservation kp;
    kp.hand = f != 6;  // the network misses the hand once
    kp.world_valid = true;
    for (int k = 0; k < kKeypoints; ++k) {
      kp.uv[k] = project(truth[f].pose, g.keypoints[k]);
      kp.depth[k] = truth[f].pose.s * depth(truth[f].pose, g.keypoints[k]);
      kp.world[k] = truth[f].pose.R * g.keypoints[k];
      kp.weight[k] = 1.0;
    }
    tracker.set_keypoints(&kp, KeypointUse::kFull);
    FrameResult r;
    tracker.track(frames.maps(), f, r);
    if (f == 6) {
      EXPECT_EQ(r.status, TrackStatus::kNoHand);
      continue;
    }
    EXPECT_EQ(r.status, TrackStatus::kOk) << "frame " << f;
    for (int k = 0; k < kKeypoints; ++k) EXPECT_LT((r.keypoints[k] - kp.uv[k]).norm(), 3.0) << f << " kp " << k;
    PoseRecord rec;
    rec.frame = static_cast<int>(f);
    rec.pose = r.pose;
    rec.joints = r.joints;
    rows.push_back(rec);
  }
  std::vector<PoseRecord> seen;
  for (const PoseRecord& p : rows) seen.push_back(truth[static_cast<size_t>(p.frame)]);
  const AccuracyReport acc = evaluate_accuracy(model, seen, rows);
  std::printf("from keypoints: joints %.2f deg, keypoints %.2f px, 3-D rotation %.2f deg\n", acc.joints_mean,
              acc.keypoints, acc.rotation3d);
  EXPECT_LT(acc.joints_mean, 6.0);
  EXPECT_LT(acc.keypoints, 2.0);
  EXPECT_LT(acc.rotation3d, 3.0);
}
