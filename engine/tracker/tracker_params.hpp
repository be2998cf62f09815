// Named access to the tracker's tunable parameters, for `--param NAME=VALUE`
// on the command line and for parameter studies. Each entry says what it is.
#pragma once

#include <string>
#include <string_view>
#include <vector>

#include "engine/tracker/hand_tracker.hpp"

namespace handcap {

struct TrackerParamInfo {
  std::string name;
  std::string help;
  double value;  // current value
};

// Sets one parameter; returns false (and leaves `params` unchanged) for an
// unknown name or a value outside its range.
bool set_tracker_param(TrackerParams& params, std::string_view name, double value, std::string* why = nullptr);
// Parses "NAME=VALUE"; throws InputError naming the problem.
void apply_tracker_param(TrackerParams& params, const std::string& assignment);
// What apply_tracker_param would reject in `assignment` ("" when nothing):
// the command line checks --param with it while parsing (exit code 2).
std::string tracker_param_error(const std::string& assignment);
std::vector<TrackerParamInfo> list_tracker_params(const TrackerParams& params);

}  // namespace handcap
