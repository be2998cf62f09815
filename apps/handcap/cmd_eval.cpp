// handcap eval: accuracy of a tracked sequence against ground truth
// (formats.md section 5; the paper's six figures first), with Figure 4 style
// plots and Figure 3 style overlays; or, with --labels, of 2-D keypoints
// against human labels (formats.md section 6); or, with --steadiness, how
// steady one estimate's joint angles are (engine/eval/steadiness.hpp).
#include <cstdio>
#include <filesystem>

#include <spdlog/spdlog.h>

#include "apps/handcap/command.hpp"
#include "engine/eval/accuracy.hpp"
#include "engine/eval/keypoint_accuracy.hpp"
#include "engine/eval/plots.hpp"
#include "engine/eval/steadiness.hpp"
#include "engine/io/hand_json.hpp"
#include "engine/io/pose_csv.hpp"
#include "engine/io/sequence_json.hpp"

namespace handcap::app {
namespace {

struct EvalArgs {
  std::vector<std::string> files;  // TRUTH EST, or EST alone with --labels
  std::string labels, hand, plots, sequence;
  bool json = false;
  bool steadiness = false;
  int overlays = 4;
};

int run_label_eval(const EvalArgs& a) {
  if (a.files.size() != 1) throw CLI::ValidationError("EST", "with --labels give one estimate (file or folder)");
  const auto labels = read_keypoint_csv(a.labels);
  const auto est = read_keypoint_estimate(a.files[0]);
  const KeypointScore score = score_keypoints(labels, est);
  std::fputs(a.json ? keypoint_score_json(score).c_str() : keypoint_score_table(score).c_str(), stdout);
  return 0;
}

int run_eval(const EvalArgs& a) {
  if (a.steadiness) {
    if (a.files.size() != 1) throw CLI::ValidationError("EST", "with --steadiness give one pose CSV");
    const JointSteadiness s = joint_steadiness(read_pose_csv(a.files[0]));
    std::fputs(a.json ? joint_steadiness_json(s).c_str() : joint_steadiness_table(s).c_str(), stdout);
    return 0;
  }
  if (!a.labels.empty()) return run_label_eval(a);
  if (a.files.size() != 2) throw CLI::ValidationError("TRUTH EST", "give the ground truth and the estimate");
  const auto truth = read_pose_csv(a.files[0]);
  const auto est = read_pose_csv(a.files[1]);
  const HandModel model = a.hand.empty() ? default_hand_model() : read_hand_json(a.hand);
  const AccuracyReport report = evaluate_accuracy(model, truth, est);
  std::fputs(a.json ? accuracy_json(report).c_str() : accuracy_table(report).c_str(), stdout);
  if (!a.plots.empty()) {
    auto files = write_figure4(a.plots, truth, est);
    // Overlays need the frames: the given sequence, or the one truth.csv sits in.
    std::string seq_dir = a.sequence;
    if (seq_dir.empty()) {
      const auto dir = std::filesystem::path(a.files[0]).parent_path();
      if (std::filesystem::exists(dir / "sequence.json")) seq_dir = dir.string();
    }
    if (!seq_dir.empty()) {
      const auto more = write_figure3(a.plots, read_sequence_json(seq_dir), model, est, a.overlays);
      files.insert(files.end(), more.begin(), more.end());
    } else {
      spdlog::warn("no sequence folder for the Figure 3 overlays (give --sequence)");
    }
    spdlog::info("wrote {} pictures to {}", files.size(), a.plots);
  }
  return 0;
}

const RegisterCommand reg(
    "eval", "Accuracy of an estimate against ground truth (the paper's table), plots and overlays; or against 2-D labels",
    [](CLI::App& sub) -> RunFn {
      auto a = std::make_shared<EvalArgs>();
      sub.footer("Forms: handcap eval TRUTH EST [--hand H] [--plots DIR]   (pose CSVs, formats.md section 5)\n"
                 "       handcap eval --labels LABELS EST                 (2-D keypoints, formats.md section 6)");
      sub.add_option("FILES", a->files,
                     "TRUTH EST: ground-truth and estimated pose CSV. With --labels only EST: a pose CSV (its tracked "
                     "rows), a frame,kp,u,v file, or a folder of stills' estimates NNNNNN.csv (image NNNNNN, frame 0 "
                     "each)")
          ->required()->expected(1, 2);
      auto* labels = sub.add_option("--labels", a->labels,
                                    "Score 2-D keypoints against this frame,kp,u,v label file: per-keypoint and mean "
                                    "error, PCK@10 and @20 px, points and frames not predicted");
      auto* hand = sub.add_option("--hand", a->hand, "hand.json for the keypoints (default: built-in model)");
      sub.add_flag("--json", a->json, "Print one JSON object instead of the table");
      auto* steady = sub.add_flag("--steadiness", a->steadiness,
                                  "EST alone: how steady its joint angles are frame to frame (mean step and "
                                  "second difference over consecutive tracked rows)");
      auto* plots = sub.add_option("--plots", a->plots, "Folder for Figure 4 plots and Figure 3 overlays (PNG)");
      auto* seq = sub.add_option("--sequence", a->sequence, "Sequence folder for the overlays (default: TRUTH's folder)");
      auto* overlays = sub.add_option("--overlays", a->overlays, "Number of overlay frames")->capture_default_str()->check(CLI::Range(1, 100));
      for (auto* o : {hand, plots, seq, overlays}) labels->excludes(o);
      for (auto* o : {hand, plots, seq, overlays, labels}) steady->excludes(o);
      return [a] { return run_eval(*a); };
    },
    40);

}  // namespace
}  // namespace handcap::app
