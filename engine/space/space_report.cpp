#include "engine/space/space_report.hpp"

#include <algorithm>
#include <cmath>
#include <cstdlib>
#include <ctime>
#include <stdexcept>

#include <fmt/format.h>
#include <fmt/ranges.h>
#include <spdlog/spdlog.h>

namespace handcap::space {

using nlohmann::ordered_json;

namespace {

std::string base_name(const std::string& path) {
  const size_t slash = path.find_last_of('/');
  return slash == std::string::npos ? path : path.substr(slash + 1);
}

std::vector<bool> subjects_of(const GloveSamples& s, const std::function<bool(size_t)>& pick) {
  std::vector<bool> keep(s.subjects.size());
  for (size_t k = 0; k < keep.size(); ++k) keep[k] = pick(k);
  return keep;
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

}  // namespace

// "gdb-*" matches every subject starting with "gdb-"; anything else is exact.
bool subject_matches(const std::string& pattern, const std::string& name) {
  if (!pattern.empty() && pattern.back() == '*') return name.rfind(pattern.substr(0, pattern.size() - 1), 0) == 0;
  return pattern == name;
}

std::string utc_date() {
  // SOURCE_DATE_EPOCH (reproducible builds convention) fixes the date.
  std::time_t t = std::time(nullptr);
  if (const char* epoch = std::getenv("SOURCE_DATE_EPOCH")) t = static_cast<std::time_t>(std::strtoll(epoch, nullptr, 10));
  std::tm tm{};
  gmtime_r(&t, &tm);
  char buf[16];
  std::strftime(buf, sizeof buf, "%Y-%m-%d", &tm);
  return buf;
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

std::vector<std::string> subject_names(const GloveSamples& s, const std::vector<bool>& keep) {
  std::vector<std::string> out;
  for (size_t k = 0; k < keep.size(); ++k)
    if (keep[k]) out.push_back(s.subjects[k]);
  return out;
}

PreparedSamples prepare_samples(const std::vector<std::string>& files, const GloveReadOptions& read, NeutralMode neutral,
                                const HandModel& model, const std::function<void(int, int)>& progress) {
  PreparedSamples p;
  p.all = read_glove_files(files, read, &p.files, progress);
  for (const auto& f : p.files)
    spdlog::info("{}: {}, {}", f.path, file_kind_name(f.kind),
                 f.used ? fmt::format("{} samples", f.samples) : "skipped: " + f.note);
  if (p.all.size() == 0) throw std::invalid_argument("no glove samples in the given files");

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

std::vector<bool> select_subjects(const GloveSamples& all, const std::vector<std::string>& patterns) {
  std::vector<bool> held(all.subjects.size(), false);
  for (const auto& pattern : patterns) {
    bool any = false;
    for (size_t s = 0; s < all.subjects.size(); ++s)
      if (subject_matches(pattern, all.subjects[s])) held[s] = any = true;
    if (!any) {
      std::string known;
      for (const auto& n : all.subjects) known += (known.empty() ? "" : ", ") + n;
      throw std::invalid_argument("no subject \"" + pattern + "\" (subjects: " + known + ")");
    }
  }
  return held;
}

nlohmann::json space_provenance(const LearnOptions& learn, const std::string& command, NeutralMode neutral,
                                const PreparedSamples& prepared, const GloveSamples& train, const std::vector<bool>& held,
                                const LearnReport& rep) {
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
  prov["held_out_subjects"] = subject_names(prepared.all, held);
  prov["date"] = utc_date();
  prov["command"] = command;
  prov["mapping"] = "glove columns -> joints, neutral reference, constraints: docs/configuration-space.md";
  prov["neutral_reference"] = neutral_mode_name(neutral);
  prov["joint_limits"] = "default hand model (docs/formats.md section 2)";
  prov["licence"] = "the sources state no licence; only values derived from them are shipped, not the recordings";
  prov["dip_pip_ratio"] = learn.dip_pip_ratio < 0.0 ? "fitted on the samples (least squares through the origin)" : "given";
  prov["dimension"] = learn.dim > 0 ? "given"
                                      : fmt::format("the fewest axes keeping >= {:.0f}% of the samples' variance",
                                                    100.0 * learn.variance_target);
  prov["pca"] = fmt::format("covariance of the constrained samples, with the basis postures given {:.0f}% of the weight",
                            100.0 * learn.basis_weight);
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
  report["training"] = {{"subjects", subject_names(p.all, trained)}, {"samples", train.size()}};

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
ordered_json cross_validate(const GloveSamples& all, LearnOptions options, int dim, const HandModel& model,
                            const std::function<void(int, int)>& progress) {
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
  for (size_t f = 0; f < folds.size(); ++f) {
    std::vector<bool> keep(folds[f].test.size());
    for (size_t k = 0; k < keep.size(); ++k) keep[k] = !folds[f].test[k];
    const GloveSamples train = all.subset(keep), test = all.subset(folds[f].test);
    const LearnedSpace learned = learn_space(train.joints, options, model, "{}");
    const HoldoutReport r = evaluate_space(learned.space, test.joints, model);
    out.push_back({{"fold", folds[f].name},
                   {"test_subjects", subject_names(all, folds[f].test)},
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
    if (progress) progress(static_cast<int>(f + 1), static_cast<int>(folds.size()));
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

}  // namespace handcap::space
