// Shared by the libFuzzer targets: what a reader's rejection must look like.
//
// A reader given any bytes either returns a value or throws FormatError with
// one line naming the file and the reason (docs/formats.md; the app prints
// e.what() and exits 3). Everything else is a finding: a crash or sanitizer
// report, an exception of another type (it escapes the harness and libFuzzer
// reports it), a leak, a hang, or a message that breaks this contract
// (reported here through abort()).
#pragma once

#include <cstdio>
#include <cstdlib>
#include <string_view>

#include "engine/io/format_error.hpp"

namespace handcap::fuzz {

// Longest message accepted: the file name, a field path and a reason, with the
// echoed input values quoted and cut short (format_error.hpp).
inline constexpr size_t kMaxMessageBytes = 1024;

[[noreturn]] inline void finding(const char* what, std::string_view message) {
  std::fprintf(stderr, "FINDING: %s\n  message (%zu bytes): %.*s\n", what, message.size(),
               static_cast<int>(message.size() > 2000 ? 2000 : message.size()), message.data());
  std::abort();
}

inline void check_rejection(const FormatError& e, std::string_view source) {
  const std::string_view what = e.what();
  if (what.substr(0, source.size()) != source || what.size() < source.size() + 3 ||
      what.substr(source.size(), 2) != ": ")
    finding("the message does not start with the file name", what);
  if (what.size() > kMaxMessageBytes) finding("the message is too long for one line", what);
  for (const char c : what) {
    const auto u = static_cast<unsigned char>(c);
    if (u < 0x20 || u == 0x7f) finding("the message holds a control character (not one line)", what);
  }
}

}  // namespace handcap::fuzz
