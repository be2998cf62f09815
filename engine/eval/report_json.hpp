// The evaluation reports' JSON: a figure that is undefined (NaN: no frame to
// measure it on) is written null, never a number.
#pragma once

#include <cmath>

#include <nlohmann/json.hpp>

namespace handcap {

inline nlohmann::ordered_json number_or_null(double v) {
  return std::isfinite(v) ? nlohmann::ordered_json(v) : nlohmann::ordered_json(nullptr);
}

}  // namespace handcap
