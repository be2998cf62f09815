// Errors of the file-format readers: one line naming the file, the field or line,
// and the reason ("hand.json: fingers.index.lengths[1]: must be > 0").
// Readers run at start-up, so they throw; the app boundary prints e.what().
#pragma once

#include <cstddef>
#include <stdexcept>
#include <string>
#include <string_view>

#include "platform/errors.hpp"

namespace handcap {

class FormatError : public InputError {
 public:
  FormatError(std::string_view file, std::string_view where, std::string_view reason)
      : InputError(compose(file, where, reason)) {}

 private:
  static std::string compose(std::string_view file, std::string_view where, std::string_view reason) {
    std::string s(file);
    if (!where.empty()) s.append(": ").append(where);
    s.append(": ").append(reason);
    return s;
  }
};

inline constexpr size_t kMaxJsonBytes = size_t{1} << 20;  // 1 MiB: far above any real JSON input

// Reads a whole file into a string, refusing files larger than `max_bytes`
// before reading them. Throws FormatError naming the file.
std::string read_text_file(const std::string& path, size_t max_bytes);

}  // namespace handcap
