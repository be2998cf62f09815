// engine/eval/steadiness.hpp: the joint angles' step and jitter on rows with
// a known answer.
#include <gtest/gtest.h>

#include <cmath>
#include <vector>

#include "engine/eval/steadiness.hpp"

using namespace handcap;

namespace {

PoseRecord row(int frame, double angle, const char* status = "ok") {
  PoseRecord r;
  r.frame = frame;
  r.joints.fill(angle);
  r.status = status;
  return r;
}

}  // namespace

TEST(EvalSteadiness, SteadyMotionHasNoJitterAndShakingHasItsAmplitude) {
  std::vector<PoseRecord> rows;
  for (int f = 0; f < 10; ++f) rows.push_back(row(f, 2.0 * f));  // 2 deg a frame, every joint
  JointSteadiness s = joint_steadiness(rows);
  EXPECT_EQ(s.rows, 10);
  EXPECT_EQ(s.pairs, 9);
  EXPECT_EQ(s.triples, 8);
  EXPECT_NEAR(s.step_deg, 2.0, 1e-12);
  EXPECT_NEAR(s.jitter_deg, 0.0, 1e-12);
  rows.clear();
  for (int f = 0; f < 10; ++f) rows.push_back(row(f, f % 2 ? 3.0 : -3.0));  // +-3 deg
  s = joint_steadiness(rows);
  EXPECT_NEAR(s.step_deg, 6.0, 1e-12);
  EXPECT_NEAR(s.jitter_deg, 12.0, 1e-12);
}

TEST(EvalSteadiness, UntrackedRowsAndGapsBreakTheRuns) {
  const std::vector<PoseRecord> rows = {row(0, 0), row(1, 1), row(2, 50, "lost"), row(3, 3), row(4, 4),
                                        row(6, 90), row(7, 91), row(8, 92)};
  const JointSteadiness s = joint_steadiness(rows);
  EXPECT_EQ(s.rows, 7);
  EXPECT_EQ(s.pairs, 4);    // 0-1, 3-4, 6-7, 7-8
  EXPECT_EQ(s.triples, 1);  // 6-7-8
  EXPECT_NEAR(s.step_deg, 1.0, 1e-12);
  EXPECT_NEAR(s.jitter_deg, 0.0, 1e-12);
  const JointSteadiness none = joint_steadiness({row(0, 1)});
  EXPECT_TRUE(std::isnan(none.step_deg));
  EXPECT_TRUE(std::isnan(none.jitter_deg));
  EXPECT_NE(joint_steadiness_json(none).find("\"jitter_deg\":null"), std::string::npos);
}
