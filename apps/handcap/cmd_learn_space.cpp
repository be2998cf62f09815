// handcap learn-space: learn the configuration space (paper section 2) from
// CyberGlove recordings, write space.json, report how well it describes
// subjects it was not learned from (engine/space/space_report.hpp), and
// optionally draw Figure 2b.
#include <algorithm>
#include <iostream>
#include <memory>
#include <string>
#include <vector>

#include <fmt/format.h>
#include <fmt/ranges.h>
#include <nlohmann/json.hpp>
#include <spdlog/spdlog.h>

#include "apps/handcap/command.hpp"
#include "engine/space/configuration_space.hpp"
#include "engine/space/glove_data.hpp"
#include "engine/space/space_learning.hpp"
#include "engine/space/space_plot.hpp"
#include "engine/space/space_report.hpp"
#include "platform/errors.hpp"
#include "platform/terminal/progress.hpp"

namespace handcap::app {
namespace {

using namespace handcap::space;
using nlohmann::ordered_json;

struct LearnSpaceArgs {
  std::vector<std::string> glove;
  std::string out;
  std::string plot;
  int plot_points = 6000;
  std::vector<std::string> holdout;
  bool cross_validate = false;
  bool include_calibration = false;
  bool json = false;
  std::string neutral = "thumb-abduction";
  LearnOptions learn;
};

NeutralMode parse_neutral(const std::string& s) {
  if (s == "glove") return NeutralMode::kGlove;
  if (s == "thumb-abduction") return NeutralMode::kThumbAndAbduction;
  if (s == "all") return NeutralMode::kAll;
  throw CLI::ValidationError("--neutral", "expected glove, thumb-abduction or all, got \"" + s + "\"");
}

std::string command_line(const LearnSpaceArgs& a) {
  std::string c = "handcap learn-space --glove";
  for (const auto& g : a.glove) c += " " + g;
  c += " --out " + a.out;
  if (a.learn.dim > 0) c += fmt::format(" --dim {}", a.learn.dim);
  else if (a.learn.variance_target != 0.95) c += fmt::format(" --variance {}", a.learn.variance_target);
  if (a.learn.dip_pip_ratio >= 0.0) c += fmt::format(" --dip-pip-ratio {}", a.learn.dip_pip_ratio);
  if (a.learn.basis_weight != LearnOptions{}.basis_weight) c += fmt::format(" --basis-weight {}", a.learn.basis_weight);
  if (a.neutral != "thumb-abduction") c += " --neutral " + a.neutral;
  if (a.include_calibration) c += " --include-calibration";
  for (const auto& h : a.holdout) c += " --holdout-subjects " + h;
  if (!a.plot.empty()) c += " --plot " + a.plot;
  if (a.cross_validate) c += " --cross-validate";
  return c;
}

// Figure 2b: every k-th training sample (deterministic), at most max_points.
void draw_plot(const std::string& path, const ConfigurationSpace& space, const GloveSamples& train, int max_points,
               const HandModel& model) {
  SpacePlotData plot;
  plot.group_names = {"west-hogan samples", "graspdb14 samples"};
  plot.title = fmt::format("Configuration space (dim {}): {} CyberGlove samples, {} basis states, {} manifolds",
                           space.dim(), train.size(), space.basis().size(), space.manifolds().size());
  const size_t step = std::max<size_t>(1, train.size() / static_cast<size_t>(std::max(1, max_points)));
  for (size_t k = 0; k < train.size(); k += step) {
    plot.points.push_back(space.from_joints(apply_anatomical_constraints(train.joints[k], space.dip_pip_ratio(), model)));
    plot.group.push_back(train.subject_dataset[static_cast<size_t>(train.subject[k])] == GloveDataset::kWestHogan ? 0 : 1);
  }
  write_space_plot(path, space, plot);
  spdlog::info("wrote {}", path);
}

// The glove files read with a progress line; no sample at all is the input's fault (exit 3).
PreparedSamples read_samples(const LearnSpaceArgs& a, NeutralMode neutral, const HandModel& model) {
  platform::Progress progress("reading glove files", static_cast<long long>(a.glove.size()));
  GloveReadOptions read;
  read.include_calibration = a.include_calibration;
  PreparedSamples p;
  try {
    // The progress line ends before prepare_samples() logs what it read.
    p = prepare_samples(a.glove, read, neutral, model, [&](int done, int total) {
      progress.update(done);
      if (done == total) progress.finish();
    });
  } catch (const std::invalid_argument& e) {
    throw InputError(e.what());
  }
  progress.finish();
  return p;
}

// Learning refuses samples that span no space (one row, constant data) with
// std::invalid_argument / std::domain_error: the input's fault, exit 3.
LearnedSpace learn_or_input_error(const GloveSamples& train, const LearnOptions& options, const HandModel& model) {
  try {
    return learn_space(train.joints, options, model, "{}");
  } catch (const std::invalid_argument& e) {
    throw InputError(fmt::format("--glove: cannot learn a space from these {} samples: {}", train.size(), e.what()));
  } catch (const std::domain_error& e) {
    throw InputError(fmt::format("--glove: cannot learn a space from these {} samples: {}", train.size(), e.what()));
  }
}

int run_learn_space(const LearnSpaceArgs& a) {
  const NeutralMode neutral = parse_neutral(a.neutral);
  const HandModel& model = default_hand_model();

  // 1. The recordings as clamped model joints (sections 2-4 of docs/configuration-space.md).
  const PreparedSamples prepared = read_samples(a, neutral, model);
  const GloveSamples& all = prepared.all;

  // 2. Training and held-out subjects.
  std::vector<bool> held;
  try {
    held = select_subjects(all, a.holdout);
  } catch (const std::invalid_argument& e) {
    throw CLI::ValidationError("--holdout-subjects", e.what());
  }
  std::vector<bool> train_keep(held.size());
  for (size_t s = 0; s < held.size(); ++s) train_keep[s] = !held[s];
  const GloveSamples train = all.subset(train_keep);
  const GloveSamples test = all.subset(held);
  if (train.size() == 0) throw CLI::ValidationError("--holdout-subjects", "every subject is held out: nothing to learn from");
  spdlog::info("training on {} samples ({} west-hogan, {} graspdb14)", train.size(), train.count(GloveDataset::kWestHogan),
               train.count(GloveDataset::kGraspDb14));

  // 3. Learn; the provenance records what learning decided.
  const LearnedSpace learned = learn_or_input_error(train, a.learn, model);
  const LearnReport& rep = learned.report;
  SpaceDefinition definition = learned.space.definition();
  definition.provenance = space_provenance(a.learn, command_line(a), neutral, prepared, train, held, rep).dump();
  const ConfigurationSpace space(std::move(definition));
  log_learning(rep, a.learn, space);
  ordered_json report = learning_report(prepared, neutral, train, held, rep, a.learn, space);

  // 4. How well it describes samples: its own, the held-out subjects', other folds'.
  const HoldoutReport in_sample = evaluate_space(space, train.joints, model);
  report["training_fit"] = holdout_json(in_sample);
  log_holdout("training samples (in-sample)", in_sample);
  if (test.size() > 0) {
    const HoldoutReport r = evaluate_space(space, test.joints, model);
    report["holdout"] = {{"subjects", subject_names(all, held)}, {"report", holdout_json(r)}};
    log_holdout(fmt::format("held-out {}", fmt::join(subject_names(all, held), ",")), r);
  }
  if (a.cross_validate) {
    platform::Progress progress("cross-validation", 0);
    report["cross_validation"] =
        cross_validate(all, a.learn, rep.dim, model, [&](int done, int) { progress.update(done); });
  }

  // 5. Outputs.
  write_space_json(a.out, space);
  spdlog::info("wrote {} (dim {}, {} basis states)", a.out, space.dim(), space.basis().size());
  if (!a.plot.empty()) draw_plot(a.plot, space, train, a.plot_points, model);
  if (a.json) std::cout << report.dump(2) << "\n";
  return 0;
}

const RegisterCommand reg(
    "learn-space", "Learn the configuration space (PCA, basis states, manifolds) from CyberGlove recordings",
    [](CLI::App& sub) -> RunFn {
      auto a = std::make_shared<LearnSpaceArgs>();
      sub.add_option("--glove", a->glove,
                     "Glove recordings: West & Hogan .csv, GraspDB14 .txt (annotations skipped, calibration streams "
                     "skipped unless --include-calibration)")
          ->required()
          ->check(CLI::ExistingFile);
      sub.add_option("--out", a->out, "space.json to write")->required();
      sub.add_option("--dim", a->learn.dim, "Dimension of the space (0: the fewest axes keeping --variance)")
          ->capture_default_str()
          ->check(CLI::Range(0, kMaxDim));
      sub.add_option("--variance", a->learn.variance_target, "Share of the samples' variance to keep when --dim is 0")
          ->capture_default_str()
          ->check(CLI::Range(0.5, 1.0));
      sub.add_option("--dip-pip-ratio", a->learn.dip_pip_ratio, "DIP = ratio * PIP (default: fitted on the data)")
          ->check(CLI::Range(0.0, 2.0));
      sub.add_option("--basis-weight", a->learn.basis_weight,
                     "Share of the PCA's weight given to the 28 basis postures (0: the samples alone)")
          ->capture_default_str()
          ->check(CLI::Range(0.0, 0.9));
      sub.add_option("--neutral", a->neutral,
                     "Joints measured from each subject's neutral open hand: glove (none), thumb-abduction (the "
                     "thumb and abduction sensors), all")
          ->capture_default_str();
      sub.add_flag("--include-calibration", a->include_calibration, "Also learn from GraspDB14 calibration streams");
      sub.add_option("--holdout-subjects", a->holdout,
                     "Subjects to leave out of learning and test on (e.g. wh-s3, gdb-su04, gdb-*)");
      sub.add_flag("--cross-validate", a->cross_validate,
                   "Also report leave-one-subject-out and cross-dataset errors");
      sub.add_option("--plot", a->plot, "Draw the samples, basis states and manifolds (Figure 2b): FILE.png or FILE.svg")
          ->check(CLI::Validator(
              [](const std::string& path) {
                const auto dot = path.find_last_of('.');
                const std::string ext = dot == std::string::npos ? "" : path.substr(dot);
                return ext == ".png" || ext == ".svg" ? std::string() : "must end in .png or .svg: " + path;
              },
              "FILE.png|FILE.svg"));
      sub.add_option("--plot-points", a->plot_points, "Samples drawn in --plot at most")
          ->capture_default_str()
          ->check(CLI::Range(1, 1000000));
      sub.add_flag("--json", a->json, "Print the report as JSON on stdout");
      return [a] { return run_learn_space(*a); };
    },
    60);

}  // namespace
}  // namespace handcap::app
