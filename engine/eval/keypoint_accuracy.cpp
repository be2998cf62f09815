#include "engine/eval/keypoint_accuracy.hpp"

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <limits>
#include <tuple>

#include <fmt/format.h>
#include <nlohmann/json.hpp>

#include "engine/io/csv_text.hpp"
#include "engine/io/format_error.hpp"
#include "engine/eval/report_json.hpp"

namespace handcap {

namespace {

constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();

double ratio(int num, int den) { return den > 0 ? static_cast<double>(num) / den : kNaN; }

bool before(const KeypointPoint& a, const KeypointPoint& b) { return std::tie(a.frame, a.kp) < std::tie(b.frame, b.kp); }

void add(KeypointCounts& c, const double* distance) {
  ++c.labelled;
  if (!distance) return;
  ++c.predicted;
  c.sum_px += *distance;
  c.within10 += *distance <= 10.0;
  c.within20 += *distance <= 20.0;
}

// The points of one estimate file, either kind.
std::vector<KeypointPoint> read_estimate_file(const std::string& path) {
  const std::string text = read_text_file(path, csv_text::kMaxFileBytes);
  if (has_keypoint_csv_header(text)) return parse_keypoint_csv(text, path);
  return tracked_keypoints(parse_pose_csv(text, path));
}

std::vector<KeypointPoint> read_stills_folder(const std::string& dir) {
  namespace fs = std::filesystem;
  std::vector<std::pair<int, std::string>> files;
  std::error_code ec;
  for (fs::directory_iterator it(dir, ec), end; !ec && it != end; it.increment(ec)) {
    const fs::path& p = it->path();
    const std::string stem = p.stem().string();
    if (p.extension() != ".csv" || stem.empty() || stem.size() > 9 ||
        !std::all_of(stem.begin(), stem.end(), [](char c) { return c >= '0' && c <= '9'; }))
      continue;
    files.emplace_back(std::stoi(stem), p.string());
  }
  if (ec) throw FormatError(dir, "", "cannot list the folder: " + ec.message());
  if (files.empty()) throw FormatError(dir, "", "no estimate file named by an image index (000000.csv, ...)");
  std::sort(files.begin(), files.end());
  for (size_t i = 1; i < files.size(); ++i)
    if (files[i].first == files[i - 1].first)
      throw FormatError(files[i].second, "", "a second estimate of image " + std::to_string(files[i].first) +
                                                 " (also " + files[i - 1].second + ")");
  std::vector<KeypointPoint> points;
  for (const auto& [index, path] : files) {
    for (KeypointPoint p : read_estimate_file(path)) {
      if (p.frame != 0)
        throw FormatError(path, p.line ? "line " + std::to_string(p.line) : "",
                          "frame " + std::to_string(p.frame) + ": a still's estimate holds frame 0 only");
      if (points.size() >= csv_text::kMaxRows) throw FormatError(path, "", "too many points in the folder");
      p.frame = index;
      points.push_back(p);
    }
  }
  return points;  // in (index, kp) order: files by index, each file's points by kp
}

constexpr std::array<const char*, kKeypoints> kNames = {
    "wrist",      "thumb_cmc",  "thumb_mcp",  "thumb_ip",   "thumb_tip",  "index_mcp", "index_pip",
    "index_dip",  "index_tip",  "middle_mcp", "middle_pip", "middle_dip", "middle_tip", "ring_mcp",
    "ring_pip",   "ring_dip",   "ring_tip",   "little_mcp", "little_pip", "little_dip", "little_tip"};

std::string cell(double v, int decimals) { return std::isfinite(v) ? fmt::format("{:.{}f}", v, decimals) : "-"; }

}  // namespace

double KeypointCounts::mean_px() const { return predicted > 0 ? sum_px / predicted : kNaN; }
double KeypointCounts::pck10() const { return ratio(within10, labelled); }
double KeypointCounts::pck20() const { return ratio(within20, labelled); }

const char* keypoint_name(int k) { return k >= 0 && k < kKeypoints ? kNames[k] : "?"; }

KeypointScore score_keypoints(const std::vector<KeypointPoint>& labels, const std::vector<KeypointPoint>& estimate) {
  KeypointScore s;
  size_t e = 0;
  int frame = -1;
  bool frame_hit = false;
  for (const KeypointPoint& l : labels) {
    if (l.frame != frame) {
      if (frame >= 0 && !frame_hit) ++s.frames_missing;
      frame = l.frame;
      frame_hit = false;
      ++s.frames_labelled;
    }
    while (e < estimate.size() && before(estimate[e], l)) ++e;
    const bool hit = e < estimate.size() && !before(l, estimate[e]);
    double distance = 0;
    if (hit) distance = std::hypot(estimate[e].u - l.u, estimate[e].v - l.v);
    frame_hit = frame_hit || hit;
    add(s.all, hit ? &distance : nullptr);
    add(s.per_kp[static_cast<size_t>(l.kp)], hit ? &distance : nullptr);
  }
  if (frame >= 0 && !frame_hit) ++s.frames_missing;
  return s;
}

std::vector<KeypointPoint> tracked_keypoints(const std::vector<PoseRecord>& rows) {
  std::vector<KeypointPoint> points;
  for (const PoseRecord& r : rows) {
    if (!r.keypoints || !(r.status.empty() || r.status == "ok")) continue;
    for (int k = 0; k < kKeypoints; ++k) {
      const Eigen::Vector2d& p = (*r.keypoints)[static_cast<size_t>(k)];
      points.push_back({r.frame, k, p.x(), p.y(), 0});
    }
  }
  return points;
}

std::vector<KeypointPoint> read_keypoint_estimate(const std::string& path) {
  std::error_code ec;
  if (std::filesystem::is_directory(path, ec)) return read_stills_folder(path);
  return read_estimate_file(path);
}

std::string keypoint_score_table(const KeypointScore& s) {
  std::string out = fmt::format("2-D keypoints against labels: {} labelled points in {} frames\n", s.all.labelled,
                                s.frames_labelled);
  out += fmt::format("  {:<12} {:>8} {:>9} {:>8} {:>7} {:>7}\n", "keypoint", "labelled", "predicted", "mean px",
                     "PCK@10", "PCK@20");
  auto row = [&](std::string_view name, const KeypointCounts& c) {
    out += fmt::format("  {:<12} {:>8} {:>9} {:>8} {:>7} {:>7}\n", name, c.labelled, c.predicted, cell(c.mean_px(), 2),
                       cell(c.pck10(), 3), cell(c.pck20(), 3));
  };
  for (int k = 0; k < kKeypoints; ++k)
    if (s.per_kp[static_cast<size_t>(k)].labelled > 0) row(kNames[static_cast<size_t>(k)], s.per_kp[static_cast<size_t>(k)]);
  row("all", s.all);
  out += fmt::format("  not predicted: {} of {} labelled points, {} of {} labelled frames\n", s.all.missing(),
                     s.all.labelled, s.frames_missing, s.frames_labelled);
  return out;
}

std::string keypoint_score_json(const KeypointScore& s) {
  nlohmann::ordered_json j;
  j["n_labelled"] = s.all.labelled;
  j["n_predicted"] = s.all.predicted;
  j["n_predicted_missing"] = s.all.missing();
  j["n_frames_labelled"] = s.frames_labelled;
  j["n_frames_missing"] = s.frames_missing;
  j["overall_mean_px"] = number_or_null(s.all.mean_px());
  j["pck10"] = number_or_null(s.all.pck10());
  j["pck20"] = number_or_null(s.all.pck20());
  nlohmann::ordered_json per = nlohmann::ordered_json::object();
  for (int k = 0; k < kKeypoints; ++k) {
    const KeypointCounts& c = s.per_kp[static_cast<size_t>(k)];
    if (c.labelled == 0) continue;
    per[std::to_string(k)] = {{"name", kNames[static_cast<size_t>(k)]},   {"n_labelled", c.labelled},
                              {"n_predicted", c.predicted},               {"mean_px", number_or_null(c.mean_px())},
                              {"pck10", number_or_null(c.pck10())},       {"pck20", number_or_null(c.pck20())}};
  }
  j["per_keypoint"] = per;
  return j.dump(2) + "\n";
}

}  // namespace handcap
