#include "engine/io/json_fields.hpp"

namespace handcap::json_fields {

nlohmann::json Reader::parse(std::string_view text) const {
  try {
    return nlohmann::json::parse(text.begin(), text.end());
  } catch (const nlohmann::json::parse_error& e) {
    // Report the position as line:column; nlohmann gives a byte offset.
    size_t line = 1, col = 1;
    const size_t end = std::min<size_t>(e.byte == 0 ? 0 : e.byte - 1, text.size());
    for (size_t i = 0; i < end; ++i) {
      if (text[i] == '\n') {
        ++line;
        col = 1;
      } else {
        ++col;
      }
    }
    std::string what = e.what();
    // Keep only the reason after nlohmann's "[json.exception...] parse error at ...: ".
    const auto colon = what.rfind(": ");
    if (colon != std::string::npos) what = what.substr(colon + 2);
    fail("line " + std::to_string(line) + " column " + std::to_string(col), "invalid JSON: " + what);
  }
}

}  // namespace handcap::json_fields
