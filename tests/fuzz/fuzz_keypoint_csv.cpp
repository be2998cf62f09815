// libFuzzer target: 2-D keypoint files, frame,kp,u,v (docs/formats.md section
// 6), through parse_keypoint_csv, the reader read_keypoint_csv wraps. Any input
// must either parse into points that keep the format's rules (kp 0..20, frame
// within its limit, finite u, v within theirs, sorted by (frame, kp), each pair
// once), or be refused with a one-line FormatError naming the file and line
// (fuzz_common.hpp).
#include <cmath>
#include <cstddef>
#include <cstdint>
#include <string_view>
#include <tuple>

#include "engine/io/csv_text.hpp"
#include "engine/io/keypoint_csv.hpp"
#include "tests/fuzz/fuzz_common.hpp"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  using namespace handcap;
  const std::string_view text(reinterpret_cast<const char*>(data), size);
  std::vector<KeypointPoint> points;
  try {
    points = parse_keypoint_csv(text, "labels.csv");
  } catch (const FormatError& e) {
    fuzz::check_rejection(e, "labels.csv");
    return 0;
  }
  for (size_t i = 0; i < points.size(); ++i) {
    const KeypointPoint& p = points[i];
    if (p.kp < 0 || p.kp > 20 || p.frame < 0 || p.frame > csv_text::kMaxFrame) fuzz::finding("index out of range", text);
    if (!std::isfinite(p.u) || !std::isfinite(p.v) || std::abs(p.u) > csv_text::kMaxPixel ||
        std::abs(p.v) > csv_text::kMaxPixel)
      fuzz::finding("coordinate not finite or beyond the limit", text);
    if (i > 0 && !(std::tie(points[i - 1].frame, points[i - 1].kp) < std::tie(p.frame, p.kp)))
      fuzz::finding("points not sorted or a pair twice", text);
  }
  return 0;
}
