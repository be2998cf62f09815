// How steady a pose CSV's 20 joint angles are from frame to frame (issue
// "Real hands in real video": the fusion must keep the model's steadiness
// where the raw network's angles shake). Over the rows tracked ("ok", or no
// status column) with consecutive frame indices:
//   step   = mean over pairs and joints of |theta_t - theta_{t-1}|     (deg)
//   jitter = mean over triples and joints of |theta_{t+1} - 2 theta_t + theta_{t-1}|
// Jitter is the second difference: a steady motion scores 0, shaking does not.
#pragma once

#include <string>
#include <vector>

#include "engine/io/pose_csv.hpp"

namespace handcap {

struct JointSteadiness {
  long long rows = 0;     // tracked rows
  long long pairs = 0;    // consecutive tracked pairs
  long long triples = 0;  // consecutive tracked triples
  double step_deg = 0;    // NaN without pairs
  double jitter_deg = 0;  // NaN without triples
};

JointSteadiness joint_steadiness(const std::vector<PoseRecord>& rows);
std::string joint_steadiness_json(const JointSteadiness& s);   // one JSON object (null where undefined)
std::string joint_steadiness_table(const JointSteadiness& s);  // human-readable

}  // namespace handcap
