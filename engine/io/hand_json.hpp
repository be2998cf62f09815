// Reader and writer of hand.json ("cardboard-hand/1", formats.md section 2).
#pragma once

#include <string>
#include <string_view>

#include "engine/model/hand_model.hpp"

namespace handcap {

inline constexpr size_t kMaxPalmVertices = 256;

// Parses and validates; `source` names the file in error messages. Throws FormatError.
HandModel parse_hand_json(std::string_view text, std::string_view source);
HandModel read_hand_json(const std::string& path);

std::string hand_json_string(const HandModel& model);
void write_hand_json(const std::string& path, const HandModel& model);

}  // namespace handcap
