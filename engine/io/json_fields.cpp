#include "engine/io/json_fields.hpp"

#include <algorithm>

namespace handcap::json_fields {

namespace {

// Line and column of the byte at `offset` (0-based) of `text`.
std::string line_column(std::string_view text, size_t offset) {
  size_t line = 1, col = 1;
  const size_t end = std::min(offset, text.size());
  for (size_t i = 0; i < end; ++i) {
    if (text[i] == '\n') {
      ++line;
      col = 1;
    } else {
      ++col;
    }
  }
  return "line " + std::to_string(line) + " column " + std::to_string(col);
}

// Offset of the first number token spelled `token` outside strings, or npos.
size_t find_number_token(std::string_view text, std::string_view token) {
  bool in_string = false, escaped = false;
  for (size_t i = 0; i < text.size(); ++i) {
    const char c = text[i];
    if (in_string) {
      if (escaped)
        escaped = false;
      else if (c == '\\')
        escaped = true;
      else if (c == '"')
        in_string = false;
      continue;
    }
    if (c == '"') {
      in_string = true;
      continue;
    }
    const bool starts = i == 0 || std::string_view("-+.0123456789eE").find(text[i - 1]) == std::string_view::npos;
    if (starts && text.substr(i, token.size()) == token) return i;
  }
  return std::string_view::npos;
}

// nlohmann's what() without its "[json.exception.parse_error.101] parse error
// at line 1, column 7: " prefix.
std::string reason_of(const std::string& what) {
  size_t from = what.find("] ");
  from = from == std::string::npos ? 0 : from + 2;
  const size_t at = what.find(", column ", from);
  if (at != std::string::npos) {
    const size_t colon = what.find(": ", at);
    if (colon != std::string::npos) from = colon + 2;
  }
  return what.substr(from);
}

}  // namespace

nlohmann::json Reader::parse(std::string_view text) const {
  try {
    return nlohmann::json::parse(text.begin(), text.end());
  } catch (const nlohmann::json::parse_error& e) {
    // Report the position as line:column; nlohmann gives a 1-based byte offset.
    fail(line_column(text, e.byte == 0 ? 0 : e.byte - 1), "invalid JSON: " + reason_of(e.what()));
  } catch (const nlohmann::json::out_of_range& e) {
    // A number beyond double's range ("number overflow parsing '1e999'"): nlohmann
    // throws out_of_range without a position; locate the token it names.
    const std::string reason = reason_of(e.what());
    const size_t q1 = reason.find('\''), q2 = reason.rfind('\'');
    const size_t at = q1 != std::string::npos && q2 > q1
                          ? find_number_token(text, std::string_view(reason).substr(q1 + 1, q2 - q1 - 1))
                          : std::string_view::npos;
    fail(at == std::string_view::npos ? std::string() : line_column(text, at), "invalid JSON: " + reason);
  } catch (const nlohmann::json::exception& e) {
    // Any other refusal of the JSON library is still a malformed file.
    fail("", "invalid JSON: " + reason_of(e.what()));
  }
}

}  // namespace handcap::json_fields
