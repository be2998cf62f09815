// The numbered-frame pattern of a "dir:" spec and of sequence.json's
// "frames" (docs/formats.md): printf-like text with one integer conversion.
#pragma once

#include <string>

namespace handcap::platform {

// nullptr when `pattern` holds exactly one integer conversion (%d, %0Nd, %i,
// %u, width <= 2 digits) and otherwise only literal text and %%; else the reason.
const char* frame_pattern_error(const std::string& pattern) noexcept;
// Precondition for both: frame_pattern_error(pattern) == nullptr.
std::string format_frame_index(const std::string& pattern, long long index);
// Appends the formatted index to `out` (no allocation within its capacity).
void append_frame_index(std::string& out, const std::string& pattern, long long index);

}  // namespace handcap::platform
