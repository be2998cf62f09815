#include "engine/io/keypoint_csv.hpp"

#include <algorithm>
#include <cmath>
#include <tuple>

#include "engine/io/csv_text.hpp"
#include "engine/io/format_error.hpp"
#include "engine/model/hand_model.hpp"

namespace handcap {

std::vector<KeypointPoint> parse_keypoint_csv(std::string_view text, std::string_view source) {
  csv_text::LineReader in(text, source);
  if (!in.read_header()) throw FormatError(source, "", "empty file (no header line)");
  const int frame_col = in.required_column("frame"), kp_col = in.required_column("kp");
  const int u_col = in.required_column("u"), v_col = in.required_column("v");

  std::vector<std::string_view> fields;
  std::vector<KeypointPoint> points;
  while (in.next_row(fields)) {
    if (points.size() >= csv_text::kMaxRows) in.fail("", "too many rows");
    KeypointPoint p;
    p.line = in.line();
    const auto frame = csv_text::to_index(fields[frame_col], csv_text::kMaxFrame);
    if (!frame) in.fail("frame", "must be an integer in 0..1000000000, got " + quote_input(fields[frame_col]));
    const auto kp = csv_text::to_index(fields[kp_col], kKeypoints - 1);
    if (!kp) in.fail("kp", "must be an integer in 0..20, got " + quote_input(fields[kp_col]));
    p.frame = static_cast<int>(*frame);
    p.kp = static_cast<int>(*kp);
    for (const int c : {u_col, v_col}) {
      const auto d = csv_text::to_double(fields[c]);
      if (!d) in.fail_at(c, "not a finite number: " + quote_input(fields[c]));
      if (std::abs(*d) > csv_text::kMaxPixel) in.fail_at(c, "beyond the image coordinate limit (1e6 px)");
      (c == u_col ? p.u : p.v) = *d;
    }
    points.push_back(p);
  }

  const auto key = [](const KeypointPoint& p) { return std::tie(p.frame, p.kp); };
  // Lines are unique: a total order, file order among repeats.
  std::sort(points.begin(), points.end(),
            [&](const auto& a, const auto& b) { return std::tie(a.frame, a.kp, a.line) < std::tie(b.frame, b.kp, b.line); });
  // Name the earliest line that repeats a pair.
  const KeypointPoint* first = nullptr;
  const KeypointPoint* again = nullptr;
  for (size_t i = 1; i < points.size(); ++i)
    if (key(points[i - 1]) == key(points[i]) && (!again || points[i].line < again->line)) {
      first = &points[i - 1];
      again = &points[i];
    }
  if (again)
    throw FormatError(source, "line " + std::to_string(again->line),
                      "frame " + std::to_string(again->frame) + ", kp " + std::to_string(again->kp) +
                          " given twice (first on line " + std::to_string(first->line) + ")");
  return points;
}

std::vector<KeypointPoint> read_keypoint_csv(const std::string& path) {
  return parse_keypoint_csv(read_text_file(path, csv_text::kMaxFileBytes), path);
}

bool has_keypoint_csv_header(std::string_view text) {
  std::vector<std::string_view> fields;
  csv_text::split(text.substr(0, std::min(text.find('\n'), csv_text::kMaxLineBytes)), fields);
  const auto has = [&](std::string_view name) { return std::find(fields.begin(), fields.end(), name) != fields.end(); };
  return has("frame") && has("kp") && has("u") && has("v");
}

}  // namespace handcap
