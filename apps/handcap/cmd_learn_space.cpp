// handcap learn-space: learn the configuration space (paper section 2) from
// CyberGlove recordings, write space.json, report how well it describes
// subjects it was not learned from, and optionally draw Figure 2b.
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <ctime>
#include <functional>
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

// "gdb-*" matches every subject starting with "gdb-"; anything else is exact.
bool subject_matches(const std::string& pattern, const std::string& name) {
  if (!pattern.empty() && pattern.back() == '*') return name.rfind(pattern.substr(0, pattern.size() - 1), 0) == 0;
  return pattern == name;
}

std::string today_utc() {
  // SOURCE_DATE_EPOCH (reproducible builds convention) fixes the date.
  std::time_t t = std::time(nullptr);
  if (const char* epoch = std::getenv("SOURCE_DATE_EPOCH")) t = static_cast<std::time_t>(std::strtoll(epoch, nullptr, 10));
  std::tm tm{};
  gmtime_r(&t, &tm);
  char buf[16];
  std::strftime(buf, sizeof buf, "%Y-%m-%d", &tm);
  return buf;
}

std::string base_name(const std::string& path) {
  const size_t slash = path.find_last_of('/');
  return slash == std::string::npos ? path : path.substr(slash + 1);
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

ordered_json per_joint_json(const std::array<double, kJoints>& v) {
  ordered_json j;
  for (int k = 0; k < kJoints; ++k) j[std::string(kJointColumns[static_cast<size_t>(k)])] = v[static_cast<size_t>(k)];
  return j;
}

ordered_json holdout_json(const HoldoutReport& r) {
  ordered_json j;
  j["samples"] = r.samples;
  j["reconstruction_mae_deg"] = r.reconstruction_mae;
  j["reconstruction_mae_unconstrained_deg"] = r.reconstruction_mae_unconstrained;
  j["reconstruction_mae_per_joint_deg"] = per_joint_json(r.reconstruction_mae_per_joint);
  j["manifold_distance"] = {{"mean", r.manifold_distance_mean},
                            {"median", r.manifold_distance_median},
                            {"p90", r.manifold_distance_p90},
                            {"per_joint_if_spread_evenly_deg", r.manifold_distance_per_joint}};
  j["manifold_joint_mae_deg"] = r.manifold_joint_mae;
  j["manifold_joint_mae_per_joint_deg"] = per_joint_json(r.manifold_joint_mae_per_joint);
  j["nearest_basis_distance_mean"] = r.basis_distance_mean;
  return j;
}

void log_holdout(const std::string& label, const HoldoutReport& r) {
  spdlog::info("{}: {} samples; reconstruction MAE {:.2f} deg (vs glove {:.2f}); nearest manifold {:.1f} / {:.1f} / {:.1f} "
               "(mean / median / p90, space units = deg over 20 joints), joints {:.2f} deg MAE; nearest basis state {:.1f}",
               label, r.samples, r.reconstruction_mae, r.reconstruction_mae_unconstrained, r.manifold_distance_mean,
               r.manifold_distance_median, r.manifold_distance_p90, r.manifold_joint_mae, r.basis_distance_mean);
}

std::vector<bool> subjects_of(const GloveSamples& s, const std::function<bool(size_t)>& pick) {
  std::vector<bool> keep(s.subjects.size());
  for (size_t k = 0; k < keep.size(); ++k) keep[k] = pick(k);
  return keep;
}

std::vector<std::string> names_of(const GloveSamples& s, const std::vector<bool>& keep) {
  std::vector<std::string> out;
  for (size_t k = 0; k < keep.size(); ++k)
    if (keep[k]) out.push_back(s.subjects[k]);
  return out;
}

// The recordings as clamped model joints, with what it took to get there.
struct PreparedSamples {
  std::vector<GloveFileSummary> files;
  GloveSamples all;
  std::vector<JointAngles> neutrals;       // per subject, subtracted
  std::array<double, kJoints> clamped_fraction{};
  size_t clamped = 0;
  ordered_json percentiles_before_clamp;   // how the glove's range meets the model's limits
};

PreparedSamples prepare_samples(const LearnSpaceArgs& a, NeutralMode neutral, const HandModel& model) {
  PreparedSamples p;
  {
    platform::Progress progress("reading glove files", static_cast<long long>(a.glove.size()));
    GloveReadOptions ro;
    ro.include_calibration = a.include_calibration;
    p.all = read_glove_files(a.glove, ro, &p.files, [&](int done, int) { progress.update(done); });
  }
  for (const auto& f : p.files)
    spdlog::info("{}: {}, {}", f.path, file_kind_name(f.kind),
                 f.used ? fmt::format("{} samples", f.samples) : "skipped: " + f.note);
  if (p.all.size() == 0) throw InputError("no glove samples in the given files");

  p.neutrals = reference_to_neutral(p.all, neutral);
  std::vector<double> v(p.all.size());
  for (int j = 0; j < kJoints; ++j) {
    for (size_t k = 0; k < p.all.size(); ++k) v[k] = p.all.joints[k][static_cast<size_t>(j)];
    std::sort(v.begin(), v.end());
    ordered_json pj;
    for (const double q : {0.01, 0.05, 0.5, 0.95, 0.99})
      pj[fmt::format("p{}", std::lround(q * 100))] = v[static_cast<size_t>(q * static_cast<double>(v.size() - 1))];
    p.percentiles_before_clamp[std::string(kJointColumns[static_cast<size_t>(j)])] = pj;
  }
  std::array<size_t, kJoints> per_joint{};
  p.clamped = clamp_to_model_limits(p.all, model, &per_joint);
  for (size_t j = 0; j < per_joint.size(); ++j)
    p.clamped_fraction[j] = static_cast<double>(per_joint[j]) / static_cast<double>(p.all.size());
  spdlog::info("{} samples of {} subjects; neutral reference: {}; {} of {} values clamped to the joint limits ({:.1f}%)",
               p.all.size(), p.all.subjects.size(), neutral_mode_name(neutral), p.clamped, p.all.size() * kJoints,
               100.0 * static_cast<double>(p.clamped) / static_cast<double>(p.all.size() * kJoints));
  return p;
}

// Subjects named by --holdout-subjects; a usage error names an unknown one.
std::vector<bool> held_out_subjects(const GloveSamples& all, const std::vector<std::string>& patterns) {
  std::vector<bool> held(all.subjects.size(), false);
  for (const auto& pattern : patterns) {
    bool any = false;
    for (size_t s = 0; s < all.subjects.size(); ++s)
      if (subject_matches(pattern, all.subjects[s])) held[s] = any = true;
    if (!any) {
      std::string known;
      for (const auto& n : all.subjects) known += (known.empty() ? "" : ", ") + n;
      throw CLI::ValidationError("--holdout-subjects", "no subject \"" + pattern + "\" (subjects: " + known + ")");
    }
  }
  return held;
}

// The provenance object stored in space.json: sources, counts, decisions, command.
nlohmann::json make_provenance(const LearnSpaceArgs& a, NeutralMode neutral, const PreparedSamples& prepared,
                               const GloveSamples& train, const std::vector<bool>& held, const LearnReport& rep) {
  nlohmann::json wh = {{"name", "West & Hogan reach-to-grasp (7 subjects x 5 objects, every 5th sample)"},
                       {"reference", "A. M. West Jr. and N. Hogan, \"Kinematic hand synergies differ between reach-and-grasp "
                                     "and functional object manipulation\""},
                       {"doi", "10.5281/zenodo.14532969"},
                       {"repository", "github.com/michaelwestjr/wire-harnessing-experiment-data (SourceData/)"}};
  nlohmann::json gdb = {{"name", "GraspDB14 grasp recordings (excerpts)"},
                        {"repository", "github.com/ltaquet/CyberGloveDataProcessing (visualizeSeg/)"}};
  for (auto* src : {&wh, &gdb}) {
    (*src)["files"] = nlohmann::json::array();
    (*src)["subjects"] = nlohmann::json::array();
  }
  nlohmann::json excluded = nlohmann::json::array();
  for (const auto& f : prepared.files) {
    if (f.used) (f.kind == GloveFileKind::kWestHogan ? wh : gdb)["files"].push_back(base_name(f.path));
    else excluded.push_back({{"file", base_name(f.path)}, {"reason", f.note}});
  }
  for (size_t s = 0; s < train.subjects.size(); ++s)
    if (!held[s]) (train.subject_dataset[s] == GloveDataset::kWestHogan ? wh : gdb)["subjects"].push_back(train.subjects[s]);
  wh["samples"] = train.count(GloveDataset::kWestHogan);
  gdb["samples"] = train.count(GloveDataset::kGraspDb14);

  nlohmann::json prov;
  prov["sources"] = nlohmann::json::array();
  if (!wh["files"].empty()) prov["sources"].push_back(wh);
  if (!gdb["files"].empty()) prov["sources"].push_back(gdb);
  prov["excluded_files"] = excluded;
  prov["samples"] = train.size();
  prov["held_out_subjects"] = names_of(prepared.all, held);
  prov["date"] = today_utc();
  prov["command"] = command_line(a);
  prov["mapping"] = "glove columns -> joints, neutral reference, constraints: docs/configuration-space.md";
  prov["neutral_reference"] = neutral_mode_name(neutral);
  prov["joint_limits"] = "default hand model (docs/formats.md section 2)";
  prov["licence"] = "the sources state no licence; only values derived from them are shipped, not the recordings";
  prov["dip_pip_ratio"] = a.learn.dip_pip_ratio < 0.0 ? "fitted on the samples (least squares through the origin)" : "given";
  prov["dimension"] = a.learn.dim > 0 ? "given"
                                      : fmt::format("the fewest axes keeping >= {:.0f}% of the samples' variance",
                                                    100.0 * a.learn.variance_target);
  prov["pca"] = fmt::format("covariance of the constrained samples, with the basis postures given {:.0f}% of the weight",
                            100.0 * a.learn.basis_weight);
  prov["basis"] = "per finger, extended / curled = per-joint medians of the 5% least / most flexed samples; "
                  "left out: ring extended between a curled middle and a curled little finger";
  nlohmann::json left_out = nlohmann::json::array();
  for (int m = 0; m < kBasisCombinations; ++m)
    if (combination_excluded(static_cast<uint8_t>(m)))
      left_out.push_back({{"name", basis_name(static_cast<uint8_t>(m))},
                          {"mask", m},
                          {"samples_nearest", rep.nearest_combination[static_cast<size_t>(m)]}});
  prov["left_out_combinations"] = left_out;
  return prov;
}

// How well the space holds the basis configurations it is built from.
ordered_json basis_reconstruction(const ConfigurationSpace& space) {
  double mean_sum = 0.0, worst_all = 0.0;
  std::string worst_where;
  ordered_json out = ordered_json::array();
  for (const BasisState& b : space.basis()) {
    const JointAngles back = space.to_joints(b.x);
    double sum = 0.0, worst = 0.0;
    size_t worst_joint = 0;
    for (size_t j = 0; j < back.size(); ++j) {
      const double e = std::abs(back[j] - b.joints[j]);
      sum += e;
      if (e > worst) worst = e, worst_joint = j;
    }
    mean_sum += sum / kJoints;
    if (worst > worst_all) worst_all = worst, worst_where = b.name + " " + std::string(kJointColumns[worst_joint]);
    out.push_back({{"name", b.name}, {"mae_deg", sum / kJoints}, {"worst_deg", worst},
                   {"worst_joint", std::string(kJointColumns[worst_joint])}});
  }
  spdlog::info("basis states reconstructed from the space: mean error {:.1f} deg (average over states), worst {:.1f} deg ({})",
               mean_sum / static_cast<double>(space.basis().size()), worst_all, worst_where);
  return out;
}

void log_learning(const LearnReport& rep, const LearnOptions& options, const ConfigurationSpace& space) {
  spdlog::info("DIP/PIP ratio fitted {:.3f} (index {:.3f}, middle {:.3f}, ring {:.3f}, little {:.3f}; rms residual "
               "{:.1f} deg), used {:.3f}",
               rep.dip_pip.ratio, rep.dip_pip.per_finger[0], rep.dip_pip.per_finger[1], rep.dip_pip.per_finger[2],
               rep.dip_pip.per_finger[3], rep.dip_pip.rms_residual_deg, rep.dip_pip_ratio);
  std::string kept, kept_used;
  for (size_t k = 0; k < 10; ++k) {
    kept += fmt::format(" {}:{:.1f}%", k + 1, 100.0 * rep.data_pca.kept[k]);
    kept_used += fmt::format(" {}:{:.1f}%", k + 1, 100.0 * rep.data_kept_by_axes[k]);
  }
  spdlog::info("variance kept by 1..10 components (PCA of the samples):{}", kept);
  if (options.basis_weight > 0.0)
    spdlog::info("samples' variance kept by 1..10 axes of the PCA with the basis postures (weight {}):{}",
                 options.basis_weight, kept_used);
  spdlog::info("dimension {} keeps {:.1f}% of the samples' variance", rep.dim, 100.0 * space.variance_kept());
  for (size_t f = 0; f < static_cast<size_t>(kFingers); ++f) {
    const auto& e = rep.states.extended[f];
    const auto& c = rep.states.curled[f];
    spdlog::info("{:>6} extended [{:6.1f} {:6.1f} {:6.1f} {:6.1f}]  curled [{:6.1f} {:6.1f} {:6.1f} {:6.1f}]", kFingerNames[f],
                 e[0], e[1], e[2], e[3], c[0], c[1], c[2], c[3]);
  }
  std::string left_out;
  for (int m = 0; m < kBasisCombinations; ++m)
    if (combination_excluded(static_cast<uint8_t>(m)))
      left_out += fmt::format(" {} ({} nearest, {} close)", basis_name(static_cast<uint8_t>(m)),
                              rep.nearest_combination[static_cast<size_t>(m)], rep.close_to_combination[static_cast<size_t>(m)]);
  spdlog::info("{} basis states, {} manifolds; left out:{}", space.basis().size(), space.manifolds().size(), left_out);
}

// What was read and learned, for --json (and the documentation's figures).
ordered_json learning_report(const PreparedSamples& p, NeutralMode neutral, const GloveSamples& train,
                             const std::vector<bool>& held, const LearnReport& rep, const LearnOptions& options,
                             const ConfigurationSpace& space) {
  ordered_json report;
  report["files"] = ordered_json::array();
  for (const auto& f : p.files)
    report["files"].push_back({{"path", f.path}, {"kind", file_kind_name(f.kind)}, {"samples", f.samples},
                               {"used", f.used}, {"note", f.note}});
  report["samples"] = {{"total", p.all.size()},
                       {"west-hogan", p.all.count(GloveDataset::kWestHogan)},
                       {"graspdb14", p.all.count(GloveDataset::kGraspDb14)}};
  ordered_json per_subject, neutral_json;
  for (size_t s = 0; s < p.all.subjects.size(); ++s) {
    per_subject[p.all.subjects[s]] = std::count(p.all.subject.begin(), p.all.subject.end(), static_cast<int>(s));
    ordered_json n = ordered_json::object();
    for (size_t j = 0; j < static_cast<size_t>(kJoints); ++j)
      if (p.neutrals[s][j] != 0.0) n[std::string(kJointColumns[j])] = p.neutrals[s][j];
    neutral_json[p.all.subjects[s]] = n;
  }
  report["samples"]["per_subject"] = per_subject;
  report["neutral_reference"] = {{"mode", neutral_mode_name(neutral)}, {"subtracted_deg", neutral_json}};
  report["clamped_values"] = p.clamped;
  report["clamped_fraction"] = static_cast<double>(p.clamped) / static_cast<double>(p.all.size() * kJoints);
  report["clamped_fraction_per_joint"] = per_joint_json(p.clamped_fraction);
  report["joint_percentiles_before_clamp_deg"] = p.percentiles_before_clamp;
  std::vector<bool> trained(held.size());
  for (size_t s = 0; s < held.size(); ++s) trained[s] = !held[s];
  report["training"] = {{"subjects", names_of(p.all, trained)}, {"samples", train.size()}};

  ordered_json dip = {{"fitted", rep.dip_pip.ratio},
                      {"used", rep.dip_pip_ratio},
                      {"per_finger",
                       {{"index", rep.dip_pip.per_finger[0]},
                        {"middle", rep.dip_pip.per_finger[1]},
                        {"ring", rep.dip_pip.per_finger[2]},
                        {"little", rep.dip_pip.per_finger[3]}}},
                      {"rms_residual_deg", rep.dip_pip.rms_residual_deg}};
  for (const GloveDataset ds : {GloveDataset::kWestHogan, GloveDataset::kGraspDb14}) {
    const GloveSamples part = train.subset(subjects_of(train, [&](size_t s) { return train.subject_dataset[s] == ds; }));
    if (part.size() == 0) continue;
    const DipPipFit fit = fit_dip_pip_ratio(part.joints);
    dip["per_dataset"][std::string(dataset_name(ds))] = {{"ratio", fit.ratio}, {"rms_residual_deg", fit.rms_residual_deg}};
    spdlog::info("DIP/PIP ratio on {} alone: {:.3f}", dataset_name(ds), fit.ratio);
  }
  report["dip_pip"] = dip;
  report["variance_by_components"] = rep.data_pca.kept;  // PCA of the samples alone
  report["variances_deg2"] = std::vector<double>(rep.data_pca.variances.data(), rep.data_pca.variances.data() + kJoints);
  report["basis_weight"] = options.basis_weight;
  report["samples_variance_kept_by_axes_used"] = rep.data_kept_by_axes;
  report["dim"] = rep.dim;
  report["variance_kept"] = space.variance_kept();
  report["basis_reconstruction"] = basis_reconstruction(space);
  ordered_json states;
  for (size_t f = 0; f < static_cast<size_t>(kFingers); ++f)
    states[std::string(kFingerNames[f])] = {{"extended", rep.states.extended[f]}, {"curled", rep.states.curled[f]}};
  report["finger_states_deg"] = states;
  report["combinations"] = ordered_json::array();
  for (int m = 0; m < kBasisCombinations; ++m)
    report["combinations"].push_back({{"mask", m},
                                      {"name", basis_name(static_cast<uint8_t>(m))},
                                      {"excluded", combination_excluded(static_cast<uint8_t>(m))},
                                      {"nearest_samples", rep.nearest_combination[static_cast<size_t>(m)]},
                                      {"close_samples", rep.close_to_combination[static_cast<size_t>(m)]}});
  return report;
}

// Leave each subject out in turn, then learn from one dataset and test on the
// other; every fold at the same dimension so that they compare.
ordered_json cross_validate(const GloveSamples& all, LearnOptions options, int dim, const HandModel& model) {
  struct Fold {
    std::string name;
    std::vector<bool> test;
  };
  std::vector<Fold> folds;
  for (size_t s = 0; s < all.subjects.size(); ++s)
    folds.push_back({"leave out " + all.subjects[s], subjects_of(all, [&](size_t k) { return k == s; })});
  const size_t subject_folds = folds.size();
  for (const GloveDataset ds : {GloveDataset::kWestHogan, GloveDataset::kGraspDb14})
    if (all.count(ds) > 0 && all.count(ds) < all.size())
      folds.push_back({"test on " + std::string(dataset_name(ds)) + ", train on the other",
                       subjects_of(all, [&](size_t k) { return all.subject_dataset[k] == ds; })});
  options.dim = dim;

  ordered_json out = ordered_json::array();
  double sum_recon = 0, sum_dist = 0, sum_joint = 0;
  size_t pooled = 0;
  std::vector<std::pair<std::string, HoldoutReport>> results;
  {
    platform::Progress progress("cross-validation", static_cast<long long>(folds.size()));
    for (size_t f = 0; f < folds.size(); ++f) {
      std::vector<bool> keep(folds[f].test.size());
      for (size_t k = 0; k < keep.size(); ++k) keep[k] = !folds[f].test[k];
      const GloveSamples train = all.subset(keep), test = all.subset(folds[f].test);
      const LearnedSpace learned = learn_space(train.joints, options, model, "{}");
      const HoldoutReport r = evaluate_space(learned.space, test.joints, model);
      out.push_back({{"fold", folds[f].name},
                     {"test_subjects", names_of(all, folds[f].test)},
                     {"train_samples", train.size()},
                     {"dip_pip_ratio", learned.report.dip_pip_ratio},
                     {"variance_kept", learned.space.variance_kept()},
                     {"report", holdout_json(r)}});
      if (f < subject_folds) {
        sum_recon += r.reconstruction_mae * static_cast<double>(r.samples);
        sum_dist += r.manifold_distance_mean * static_cast<double>(r.samples);
        sum_joint += r.manifold_joint_mae * static_cast<double>(r.samples);
        pooled += r.samples;
      }
      results.emplace_back(folds[f].name, r);
      progress.update(static_cast<long long>(f + 1));
    }
  }
  for (const auto& [name, r] : results) log_holdout(name, r);
  const double n = static_cast<double>(std::max<size_t>(1, pooled));
  spdlog::info("leave-one-subject-out, all {} subjects pooled: reconstruction MAE {:.2f} deg, nearest manifold {:.1f} "
               "(space units), joints {:.2f} deg MAE",
               all.subjects.size(), sum_recon / n, sum_dist / n, sum_joint / n);
  return {{"folds", out},
          {"leave_one_subject_out_pooled",
           {{"samples", pooled},
            {"reconstruction_mae_deg", sum_recon / n},
            {"manifold_distance_mean", sum_dist / n},
            {"manifold_joint_mae_deg", sum_joint / n}}}};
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
  const PreparedSamples prepared = prepare_samples(a, neutral, model);
  const GloveSamples& all = prepared.all;

  // 2. Training and held-out subjects.
  const std::vector<bool> held = held_out_subjects(all, a.holdout);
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
  definition.provenance = make_provenance(a, neutral, prepared, train, held, rep).dump();
  const ConfigurationSpace space(std::move(definition));
  log_learning(rep, a.learn, space);
  ordered_json report = learning_report(prepared, neutral, train, held, rep, a.learn, space);

  // 4. How well it describes samples: its own, the held-out subjects', other folds'.
  const HoldoutReport in_sample = evaluate_space(space, train.joints, model);
  report["training_fit"] = holdout_json(in_sample);
  log_holdout("training samples (in-sample)", in_sample);
  if (test.size() > 0) {
    const HoldoutReport r = evaluate_space(space, test.joints, model);
    report["holdout"] = {{"subjects", names_of(all, held)}, {"report", holdout_json(r)}};
    log_holdout(fmt::format("held-out {}", fmt::join(names_of(all, held), ",")), r);
  }
  if (a.cross_validate) report["cross_validation"] = cross_validate(all, a.learn, rep.dim, model);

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
