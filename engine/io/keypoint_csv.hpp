// Reader of 2-D keypoint files, `frame,kp,u,v` (formats.md section 6): human
// labels of real images, and any tool's 2-D keypoints compared with them.
#pragma once

#include <cstddef>
#include <string>
#include <string_view>
#include <vector>

namespace handcap {

struct KeypointPoint {
  int frame = 0;     // 0-based video frame, or the image index of a folder of stills
  int kp = 0;        // 0..20, the 21-keypoint order of formats.md section 2
  double u = 0, v = 0;  // pixels, image frame of formats.md section 1
  size_t line = 0;   // line of the file it was read from (0: not read from a file)
};

// Parses and validates a keypoint file; `source` names the file in error
// messages ("labels.csv: line 7, column kp: must be an integer in 0..20").
// Columns frame, kp, u, v in any order (other columns ignored); every row
// gives a frame in 0..csv_text::kMaxFrame, a kp in 0..20 (both integers) and
// finite u, v within +-csv_text::kMaxPixel; a (frame, kp) pair appears once.
// A header alone is a valid file with no points. Returns the points sorted by
// (frame, kp).
std::vector<KeypointPoint> parse_keypoint_csv(std::string_view text, std::string_view source);
std::vector<KeypointPoint> read_keypoint_csv(const std::string& path);

// True when the first line of `text` names the columns frame, kp, u and v
// (a keypoint file rather than a pose CSV).
bool has_keypoint_csv_header(std::string_view text);

}  // namespace handcap
