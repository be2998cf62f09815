// libFuzzer target: hand.json (docs/formats.md section 2) through
// parse_hand_json, the reader read_hand_json wraps. Any input must either parse
// into a model that survives a write/read round trip unchanged, or be refused
// with a one-line FormatError naming the file (fuzz_common.hpp).
#include <cstddef>
#include <cstdint>
#include <string>
#include <string_view>

#include "engine/io/hand_json.hpp"
#include "tests/fuzz/fuzz_common.hpp"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  using namespace handcap;
  if (size > kMaxJsonBytes) return 0;  // read_hand_json refuses larger files before parsing
  const std::string_view text(reinterpret_cast<const char*>(data), size);
  HandModel model;
  try {
    model = parse_hand_json(text, "hand.json");
  } catch (const FormatError& e) {
    fuzz::check_rejection(e, "hand.json");
    return 0;
  }
  // Accepted: what the writer makes of it must read back as the same model.
  const std::string written = hand_json_string(model);
  try {
    const HandModel again = parse_hand_json(written, "rewritten hand.json");
    if (hand_json_string(again) != written) fuzz::finding("the round trip changed the model", written);
  } catch (const FormatError& e) {
    fuzz::finding("the reader refuses what the writer wrote", e.what());
  }
  return 0;
}
