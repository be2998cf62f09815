#include "platform/sources/frame_pattern.hpp"

#include <iterator>

#include <fmt/format.h>

namespace handcap::platform {

const char* frame_pattern_error(const std::string& pattern) noexcept {
  int conversions = 0;
  for (size_t i = 0; i < pattern.size(); ++i) {
    if (pattern[i] != '%') continue;
    ++i;
    if (i < pattern.size() && pattern[i] == '%') continue;
    if (i < pattern.size() && pattern[i] == '0') ++i;
    int digits = 0;
    while (i < pattern.size() && pattern[i] >= '0' && pattern[i] <= '9') {
      ++i;
      if (++digits > 2) return "field width too large";
    }
    if (i >= pattern.size() || (pattern[i] != 'd' && pattern[i] != 'i' && pattern[i] != 'u'))
      return "only %d, %0Nd, %i, %u conversions are allowed";
    ++conversions;
  }
  return conversions == 1 ? nullptr : "must contain exactly one integer conversion such as %06d";
}

void append_frame_index(std::string& out, const std::string& pattern, long long index) {
  auto it = std::back_inserter(out);
  for (size_t i = 0; i < pattern.size(); ++i) {
    if (pattern[i] != '%') {
      out.push_back(pattern[i]);
      continue;
    }
    ++i;
    if (pattern[i] == '%') {
      out.push_back('%');
      continue;
    }
    const bool zero = pattern[i] == '0';
    if (zero) ++i;
    int width = 0;
    while (pattern[i] >= '0' && pattern[i] <= '9') width = width * 10 + (pattern[i++] - '0');
    if (zero)
      fmt::format_to(it, "{:0{}d}", index, width);
    else
      fmt::format_to(it, "{:{}d}", index, width);
  }
}

std::string format_frame_index(const std::string& pattern, long long index) {
  std::string out;
  append_frame_index(out, pattern, index);
  return out;
}

}  // namespace handcap::platform
