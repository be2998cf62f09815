// Errors of the file-format readers: one line naming the file, the field or line,
// and the reason ("hand.json: fingers.index.lengths[1]: must be > 0").
// Readers run at start-up, so they throw; the app boundary prints e.what().
// Values taken from the input go through quote_input(), and the field and reason
// are kept on one line whatever they hold (control bytes escaped, length cut).
#pragma once

#include <cstddef>
#include <stdexcept>
#include <string>
#include <string_view>

#include "platform/errors.hpp"

namespace handcap {

namespace format_error_detail {

// Appends `text` with control bytes (and, when `escape_non_ascii`, bytes >= 0x80)
// as \xNN, cut after `max_bytes` input bytes with "...".
inline void append_escaped(std::string& out, std::string_view text, size_t max_bytes, bool escape_non_ascii) {
  const bool cut = text.size() > max_bytes;
  if (cut) text = text.substr(0, max_bytes);
  for (const char c : text) {
    const auto u = static_cast<unsigned char>(c);
    if (u < 0x20 || u == 0x7f || (escape_non_ascii && u >= 0x80)) {
      static constexpr char kHex[] = "0123456789abcdef";
      const char hex[4] = {'\\', 'x', kHex[u >> 4], kHex[u & 15]};
      out.append(hex, 4);
    } else {
      out.push_back(c);
    }
  }
  if (cut) out.append("...");
}

}  // namespace format_error_detail

// A value from the input for a message: in double quotes, at most `max_bytes`
// of it (then "..."), control and non-ASCII bytes as \xNN:
// quote_input("a\nb") == "\"a\\x0ab\"".
inline std::string quote_input(std::string_view value, size_t max_bytes = 40) {
  std::string s = "\"";
  format_error_detail::append_escaped(s, value, max_bytes, true);
  s.push_back('"');
  return s;
}

class FormatError : public InputError {
 public:
  FormatError(std::string_view file, std::string_view where, std::string_view reason)
      : InputError(compose(file, where, reason)) {}

  // Longest field path and reason kept in a message (the rest becomes "...").
  static constexpr size_t kMaxPartBytes = 300;

 private:
  static std::string compose(std::string_view file, std::string_view where, std::string_view reason) {
    std::string s(file);
    if (!where.empty()) {
      s.append(": ");
      format_error_detail::append_escaped(s, where, kMaxPartBytes, false);
    }
    s.append(": ");
    format_error_detail::append_escaped(s, reason, kMaxPartBytes, false);
    return s;
  }
};

inline constexpr size_t kMaxJsonBytes = size_t{1} << 20;  // 1 MiB: far above any real JSON input

// Reads a whole file into a string, refusing files larger than `max_bytes`
// before reading them. Throws FormatError naming the file.
std::string read_text_file(const std::string& path, size_t max_bytes);

}  // namespace handcap
