// What `handcap learn-space` records beside the space it learns (paper
// section 2; docs/configuration-space.md): the glove recordings prepared as
// model joints, the provenance stored in space.json, the learning report, and
// how well a space describes subjects it was not learned from (held-out
// subjects, leave-one-subject-out and cross-dataset folds).
// Offline code: allocates freely; bad input throws std::invalid_argument.
#pragma once

#include <array>
#include <functional>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "engine/model/hand_model.hpp"
#include "engine/space/configuration_space.hpp"
#include "engine/space/glove_data.hpp"
#include "engine/space/space_learning.hpp"

namespace handcap::space {

// The recordings as clamped model joints, with what it took to get there.
struct PreparedSamples {
  std::vector<GloveFileSummary> files;
  GloveSamples all;
  std::vector<JointAngles> neutrals;       // per subject, subtracted
  std::array<double, kJoints> clamped_fraction{};
  size_t clamped = 0;
  nlohmann::ordered_json percentiles_before_clamp;  // how the glove's range meets the model's limits
};

// Reads `files`, measures every joint from each subject's neutral hand
// (`neutral`) and clamps to the model's joint limits. `progress(done, total)`
// per file. Throws std::invalid_argument when no file holds a sample.
PreparedSamples prepare_samples(const std::vector<std::string>& files, const GloveReadOptions& read, NeutralMode neutral,
                                const HandModel& model, const std::function<void(int, int)>& progress = {});

// "gdb-*" matches every subject starting with "gdb-"; anything else is exact.
bool subject_matches(const std::string& pattern, const std::string& name);
// The subjects any of `patterns` names; throws std::invalid_argument naming a
// pattern that matches none (and the subjects there are).
std::vector<bool> select_subjects(const GloveSamples& all, const std::vector<std::string>& patterns);
std::vector<std::string> subject_names(const GloveSamples& samples, const std::vector<bool>& keep);

// Today as YYYY-MM-DD (UTC); SOURCE_DATE_EPOCH, when set, fixes it
// (reproducible builds).
std::string utc_date();

// The provenance object stored in space.json: sources, counts, decisions and
// the `command` that learned it.
nlohmann::json space_provenance(const LearnOptions& learn, const std::string& command, NeutralMode neutral,
                                const PreparedSamples& prepared, const GloveSamples& train, const std::vector<bool>& held,
                                const LearnReport& report);

// What was read and learned (learn-space --json, the documentation's figures).
nlohmann::ordered_json learning_report(const PreparedSamples& prepared, NeutralMode neutral, const GloveSamples& train,
                                       const std::vector<bool>& held, const LearnReport& report,
                                       const LearnOptions& options, const ConfigurationSpace& space);
nlohmann::ordered_json holdout_json(const HoldoutReport& report);

// Leaves each subject out in turn, then learns from one dataset and tests on
// the other; every fold at dimension `dim` so that they compare.
// `progress(done, total)` per fold.
nlohmann::ordered_json cross_validate(const GloveSamples& all, LearnOptions options, int dim, const HandModel& model,
                                      const std::function<void(int, int)>& progress = {});

// One line each on the log (spdlog info).
void log_holdout(const std::string& label, const HoldoutReport& report);
void log_learning(const LearnReport& report, const LearnOptions& options, const ConfigurationSpace& space);

}  // namespace handcap::space
