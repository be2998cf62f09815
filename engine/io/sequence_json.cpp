#include "engine/io/sequence_json.hpp"

#include <filesystem>
#include <fstream>

#include "engine/io/json_fields.hpp"
#include "platform/sources/frame_pattern.hpp"

namespace handcap {

namespace fs = std::filesystem;

// One grammar for frame patterns, the image-list source's (the sequence's
// "frames" is read by it).
std::optional<std::string> check_frame_pattern(std::string_view pattern) {
  if (const char* why = platform::frame_pattern_error(std::string(pattern))) return std::string(why);
  return std::nullopt;
}

std::string SequenceSpec::path_of(const std::string& relative) const {
  if (relative.empty()) return relative;
  return (fs::path(dir) / relative).string();
}

std::string SequenceSpec::frame_path(int index) const { return path_of(platform::format_frame_index(frames_pattern, index)); }

namespace {

std::string relative_path(const json_fields::Reader& rd, const nlohmann::json& v, const std::string& field) {
  std::string p = rd.string(v, field);
  if (p.empty()) rd.fail(field, "must not be empty");
  if (p.size() > 4096) rd.fail(field, "path too long");
  if (p.find('\0') != std::string::npos) rd.fail(field, "contains a NUL byte");
  return p;
}

}  // namespace

SequenceSpec parse_sequence_json(std::string_view text, std::string_view source, const std::string& dir) {
  const json_fields::Reader rd(source);
  const nlohmann::json root = rd.parse(text);
  if (!root.is_object()) rd.fail("", "top level must be a JSON object");
  const std::string format = rd.string(rd.member(root, "", "format"), "format");
  if (format != "handseq/1") rd.fail("format", "expected \"handseq/1\", got " + quote_input(format));

  SequenceSpec spec;
  spec.dir = dir;
  const auto* frames = rd.optional_member(root, "", "frames");
  const auto* video = rd.optional_member(root, "", "video");
  if (!frames && !video) rd.fail("frames", "missing (give \"frames\" or \"video\")");
  if (frames) {
    spec.frames_pattern = relative_path(rd, *frames, "frames");
    if (const auto why = check_frame_pattern(spec.frames_pattern)) rd.fail("frames", *why);
  }
  if (video) spec.video = relative_path(rd, *video, "video");
  spec.count = static_cast<int>(rd.integer(rd.member(root, "", "count"), "count", 1, kMaxSequenceFrames));
  spec.fps = rd.number(rd.member(root, "", "fps"), "fps", 1e-3, 10000.0);
  spec.hand = relative_path(rd, rd.member(root, "", "hand"), "hand");
  spec.init = relative_path(rd, rd.member(root, "", "init"), "init");
  if (const auto* truth = rd.optional_member(root, "", "truth")) spec.truth = relative_path(rd, *truth, "truth");
  return spec;
}

SequenceSpec read_sequence_json(const std::string& path) {
  fs::path p(path);
  std::error_code ec;
  if (fs::is_directory(p, ec)) p /= "sequence.json";
  const std::string file = p.string();
  return parse_sequence_json(read_text_file(file, kMaxJsonBytes), file, p.parent_path().string());
}

void write_sequence_json(const std::string& dir, const SequenceSpec& spec) {
  nlohmann::ordered_json root;
  root["format"] = "handseq/1";
  if (!spec.frames_pattern.empty()) root["frames"] = spec.frames_pattern;
  if (!spec.video.empty()) root["video"] = spec.video;
  root["count"] = spec.count;
  root["fps"] = spec.fps;
  root["hand"] = spec.hand;
  root["init"] = spec.init;
  if (!spec.truth.empty()) root["truth"] = spec.truth;
  const std::string path = (fs::path(dir) / "sequence.json").string();
  std::ofstream out(path, std::ios::binary);
  if (!out) throw OutputError(path + ": cannot open for writing");
  out << root.dump(2) << "\n";
  if (!out.flush()) throw OutputError(path + ": write failed");
}

}  // namespace handcap
