// What learn-space records beside the space (engine/space/space_report.hpp):
// subject selection, held-out evaluation folds and provenance.
#include <gtest/gtest.h>

#include <stdexcept>

#include "engine/space/space_report.hpp"
#include "tests/unit/test_space_common.hpp"

using namespace handcap;
using namespace handcap::space;

namespace {

// Three synthetic subjects of two datasets, `per_subject` samples each.
GloveSamples three_subjects(size_t per_subject) {
  GloveSamples s;
  const char* names[] = {"wh-s1", "wh-s2", "gdb-su01"};
  const GloveDataset sets[] = {GloveDataset::kWestHogan, GloveDataset::kWestHogan, GloveDataset::kGraspDb14};
  for (int k = 0; k < 3; ++k) {
    const int index = s.subject_index(names[k], sets[k]);
    for (const JointAngles& j : test::synthetic_hand_samples(per_subject, 10 + static_cast<uint64_t>(k))) {
      s.joints.push_back(j);
      s.subject.push_back(index);
    }
  }
  return s;
}

}  // namespace

TEST(SpaceReport, SubjectPatternsSelectByPrefixOrExactNameAndNameTheUnknown) {
  const GloveSamples s = three_subjects(4);
  EXPECT_TRUE(subject_matches("wh-*", "wh-s2"));
  EXPECT_FALSE(subject_matches("wh-s", "wh-s2"));
  EXPECT_EQ(select_subjects(s, {"wh-*"}), (std::vector<bool>{true, true, false}));
  EXPECT_EQ(select_subjects(s, {"gdb-su01", "wh-s1"}), (std::vector<bool>{true, false, true}));
  EXPECT_EQ(select_subjects(s, {}), (std::vector<bool>{false, false, false}));
  EXPECT_EQ(subject_names(s, {false, true, true}), (std::vector<std::string>{"wh-s2", "gdb-su01"}));
  try {
    select_subjects(s, {"wh-s9"});
    ADD_FAILURE() << "an unknown subject was accepted";
  } catch (const std::invalid_argument& e) {
    const std::string what = e.what();
    EXPECT_NE(what.find("wh-s9"), std::string::npos) << what;
    EXPECT_NE(what.find("gdb-su01"), std::string::npos) << what;  // the subjects there are
  }
}

TEST(SpaceReport, CrossValidationHasAFoldPerSubjectAndPerDatasetAtOneDimension) {
  const GloveSamples s = three_subjects(300);
  const HandModel& model = default_hand_model();
  int calls = 0, last_total = 0;
  const nlohmann::ordered_json cv = cross_validate(s, LearnOptions{}, 6, model, [&](int done, int total) {
    ++calls;
    EXPECT_EQ(done, calls);
    last_total = total;
  });
  ASSERT_EQ(cv["folds"].size(), 5u);  // 3 subjects left out, 2 datasets
  EXPECT_EQ(calls, 5);
  EXPECT_EQ(last_total, 5);
  size_t pooled = 0;
  for (size_t f = 0; f < 3; ++f) {
    const auto& fold = cv["folds"][f];
    EXPECT_EQ(fold["test_subjects"].size(), 1u);
    EXPECT_EQ(fold["train_samples"].get<size_t>(), 600u);
    pooled += fold["report"]["samples"].get<size_t>();
    EXPECT_GT(fold["report"]["reconstruction_mae_deg"].get<double>(), 0.0);
  }
  EXPECT_EQ(cv["folds"][3]["test_subjects"], (nlohmann::ordered_json{"wh-s1", "wh-s2"}));
  EXPECT_EQ(cv["leave_one_subject_out_pooled"]["samples"].get<size_t>(), pooled);
  EXPECT_EQ(pooled, 900u);
}

TEST(SpaceReport, ProvenanceRecordsTheCommandTheHeldOutSubjectsAndAFixedDate) {
  const GloveSamples s = three_subjects(300);
  PreparedSamples prepared;
  prepared.all = s;
  const std::vector<bool> held = {false, false, true};
  const GloveSamples train = s.subset({true, true, false});
  const LearnedSpace learned = learn_space(train.joints, LearnOptions{}, default_hand_model(), "{}");
  ::setenv("SOURCE_DATE_EPOCH", "1765756800", 1);  // 2025-12-15 00:00 UTC
  const nlohmann::json p =
      space_provenance(LearnOptions{}, "handcap learn-space --glove x", NeutralMode::kAll, prepared, train, held,
                       learned.report);
  ::unsetenv("SOURCE_DATE_EPOCH");
  EXPECT_EQ(p["command"], "handcap learn-space --glove x");
  EXPECT_EQ(p["date"], "2025-12-15");
  EXPECT_EQ(p["held_out_subjects"], (nlohmann::json{"gdb-su01"}));
  EXPECT_EQ(p["samples"].get<size_t>(), 600u);
  EXPECT_EQ(p["left_out_combinations"].size(), 4u);
}
