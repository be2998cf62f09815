// One frame's result as the JSON object the live sinks send (UDP datagram,
// MQTT message; docs/sources.md): it mirrors the pose CSV row
// (../shared/spec/formats.md section 3) - frame, status, pose {tx, ty, s, qw,
// qx, qy, qz}, joints {column: degrees}, keypoints [[u, v] x 21], score,
// latency_ms - ending in a newline (a JSON line: one UDP datagram; an MQTT
// message goes without it).
#pragma once

#include <string_view>

#include "engine/tracker/hand_tracker.hpp"
#include "platform/sinks/json_line.hpp"

namespace handcap {

// Formats into `line` (cleared first) and returns its text with the newline,
// valid until the line changes; empty when the line's capacity was too small.
// No allocation.
std::string_view format_result_json(platform::JsonLine& line, const FrameResult& result, double latency_ms) noexcept;

}  // namespace handcap
