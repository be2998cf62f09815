// libFuzzer target: sequence.json (docs/formats.md section 4) through
// parse_sequence_json, the reader read_sequence_json wraps. Any input must
// either parse into a spec within the documented limits, or be refused with a
// one-line FormatError naming the file (fuzz_common.hpp). An accepted frame
// pattern is also checked against the frame sources' own pattern code
// (platform/sources/image_list_source.hpp) and against snprintf.
#include <cstddef>
#include <cstdint>
#include <cstdio>
#include <string>
#include <string_view>

#include "engine/io/sequence_json.hpp"
#include "platform/sources/frame_pattern.hpp"
#include "tests/fuzz/fuzz_common.hpp"

namespace {

void check_pattern(const std::string& pattern, long long index) {
  const std::string ours = handcap::platform::format_frame_index(pattern, index);
  char buf[8192];
  const int n = std::snprintf(buf, sizeof buf, pattern.c_str(), static_cast<int>(index));
  if (n >= 0 && static_cast<size_t>(n) < sizeof buf && ours != std::string_view(buf, static_cast<size_t>(n)))
    handcap::fuzz::finding("the frame pattern formats differently from printf", pattern);
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  using namespace handcap;
  if (size > kMaxJsonBytes) return 0;  // read_sequence_json refuses larger files before parsing
  const std::string_view text(reinterpret_cast<const char*>(data), size);
  SequenceSpec spec;
  try {
    spec = parse_sequence_json(text, "sequence.json", "seq");
  } catch (const FormatError& e) {
    fuzz::check_rejection(e, "sequence.json");
    return 0;
  }
  if (spec.count < 1 || spec.count > kMaxSequenceFrames) fuzz::finding("count outside its limits", text);
  if (!(spec.fps > 0.0 && spec.fps <= 10000.0)) fuzz::finding("fps outside its limits", text);
  if (spec.frames_pattern.empty() == spec.video.empty() && spec.video.empty())
    fuzz::finding("neither frames nor video", text);
  if (spec.hand.empty() || spec.init.empty()) fuzz::finding("hand or init empty", text);
  if (!spec.frames_pattern.empty()) {
    check_pattern(spec.frames_pattern, 0);
    check_pattern(spec.frames_pattern, spec.count - 1);
    (void)spec.frame_path(spec.count - 1);
  }
  return 0;
}
