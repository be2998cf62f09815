#include "engine/eval/steadiness.hpp"

#include <cmath>
#include <limits>

#include <fmt/format.h>
#include <nlohmann/json.hpp>

#include "engine/eval/report_json.hpp"

namespace handcap {

JointSteadiness joint_steadiness(const std::vector<PoseRecord>& rows) {
  JointSteadiness s;
  double step = 0, jitter = 0;
  const PoseRecord* prev = nullptr;
  const PoseRecord* prev2 = nullptr;
  for (const PoseRecord& r : rows) {
    if (!(r.status.empty() || r.status == "ok")) {
      prev = prev2 = nullptr;
      continue;
    }
    ++s.rows;
    if (prev && r.frame == prev->frame + 1) {
      ++s.pairs;
      for (int j = 0; j < kJoints; ++j) step += std::abs(r.joints[static_cast<size_t>(j)] - prev->joints[static_cast<size_t>(j)]);
      if (prev2 && prev->frame == prev2->frame + 1) {
        ++s.triples;
        for (int j = 0; j < kJoints; ++j) {
          const auto i = static_cast<size_t>(j);
          jitter += std::abs(r.joints[i] - 2 * prev->joints[i] + prev2->joints[i]);
        }
      }
      prev2 = prev;
    } else {
      prev2 = nullptr;
    }
    prev = &r;
  }
  constexpr double kNan = std::numeric_limits<double>::quiet_NaN();
  s.step_deg = s.pairs > 0 ? step / (static_cast<double>(s.pairs) * kJoints) : kNan;
  s.jitter_deg = s.triples > 0 ? jitter / (static_cast<double>(s.triples) * kJoints) : kNan;
  return s;
}

std::string joint_steadiness_json(const JointSteadiness& s) {
  nlohmann::ordered_json j;
  j["rows"] = s.rows;
  j["pairs"] = s.pairs;
  j["triples"] = s.triples;
  j["step_deg"] = number_or_null(s.step_deg);
  j["jitter_deg"] = number_or_null(s.jitter_deg);
  return j.dump() + "\n";
}

std::string joint_steadiness_table(const JointSteadiness& s) {
  return fmt::format("joint angles over {} tracked rows: step {:.2f} deg per frame ({} pairs), jitter {:.2f} deg "
                     "(second difference, {} triples)\n",
                     s.rows, s.step_deg, s.pairs, s.jitter_deg, s.triples);
}

}  // namespace handcap
