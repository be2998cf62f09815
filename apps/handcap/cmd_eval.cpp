// handcap eval: accuracy of a tracked sequence against ground truth
// (formats.md section 5; the paper's six figures first), with Figure 4 style
// plots and Figure 3 style overlays.
#include <cstdio>
#include <filesystem>

#include <spdlog/spdlog.h>

#include "apps/handcap/command.hpp"
#include "engine/eval/accuracy.hpp"
#include "engine/eval/plots.hpp"
#include "engine/io/hand_json.hpp"
#include "engine/io/pose_csv.hpp"
#include "engine/io/sequence_json.hpp"

namespace handcap::app {
namespace {

struct EvalArgs {
  std::string truth, estimate, hand, plots, sequence;
  bool json = false;
  int overlays = 4;
};

int run_eval(const EvalArgs& a) {
  const auto truth = read_pose_csv(a.truth);
  const auto est = read_pose_csv(a.estimate);
  const HandModel model = a.hand.empty() ? default_hand_model() : read_hand_json(a.hand);
  const AccuracyReport report = evaluate_accuracy(model, truth, est);
  std::fputs(a.json ? accuracy_json(report).c_str() : accuracy_table(report).c_str(), stdout);
  if (!a.plots.empty()) {
    auto files = write_figure4(a.plots, truth, est);
    // Overlays need the frames: the given sequence, or the one truth.csv sits in.
    std::string seq_dir = a.sequence;
    if (seq_dir.empty()) {
      const auto dir = std::filesystem::path(a.truth).parent_path();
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
    "eval", "Accuracy of an estimate against ground truth (the paper's table), plots and overlays",
    [](CLI::App& sub) -> RunFn {
      auto a = std::make_shared<EvalArgs>();
      sub.add_option("TRUTH", a->truth, "Ground-truth pose CSV")->required();
      sub.add_option("EST", a->estimate, "Estimated pose CSV")->required();
      sub.add_option("--hand", a->hand, "hand.json for the keypoints (default: built-in model)");
      sub.add_flag("--json", a->json, "Print one JSON object instead of the table");
      sub.add_option("--plots", a->plots, "Folder for Figure 4 plots and Figure 3 overlays (PNG)");
      sub.add_option("--sequence", a->sequence, "Sequence folder for the overlays (default: TRUTH's folder)");
      sub.add_option("--overlays", a->overlays, "Number of overlay frames")->capture_default_str()->check(CLI::Range(1, 100));
      return [a] { return run_eval(*a); };
    },
    40);

}  // namespace
}  // namespace handcap::app
