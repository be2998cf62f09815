// Reader and writer of sequence.json ("handseq/1", formats.md section 4).
#pragma once

#include <optional>
#include <string>
#include <string_view>

namespace handcap {

struct SequenceSpec {
  std::string dir;             // folder holding sequence.json; paths below are relative to it
  std::string frames_pattern;  // printf pattern over 0..count-1 (empty when `video` is used)
  std::string video;           // video file in place of the frame pattern (optional)
  int count = 0;
  double fps = 30.0;
  std::string hand;            // relative path of hand.json
  std::string init;            // relative path of init.csv
  std::string truth;           // optional ground truth (empty when absent)

  std::string frame_path(int index) const;  // dir / pattern % index
  std::string path_of(const std::string& relative) const;
};

inline constexpr int kMaxSequenceFrames = 10'000'000;

// Checks that `pattern` holds exactly one integer conversion (%d, %05d, %i, %u)
// and otherwise only literal text and %%. Returns the reason when it does not.
// The grammar is platform/sources/frame_pattern.hpp's (frame_pattern_error);
// platform::format_frame_index formats a checked pattern.
std::optional<std::string> check_frame_pattern(std::string_view pattern);

// `path` is the folder or the sequence.json inside it. Throws FormatError.
SequenceSpec read_sequence_json(const std::string& path);
SequenceSpec parse_sequence_json(std::string_view text, std::string_view source, const std::string& dir);
void write_sequence_json(const std::string& dir, const SequenceSpec& spec);

}  // namespace handcap
