#include "engine/space/glove_data.hpp"

#include <algorithm>
#include <cctype>
#include <charconv>
#include <cmath>
#include <numbers>
#include <optional>

#include "engine/io/csv_text.hpp"
#include "engine/io/format_error.hpp"

namespace handcap::space {

namespace {

constexpr double kDegPerRad = 180.0 / std::numbers::pi;

// The mapping (docs/configuration-space.md, "Glove columns -> model joints").
// Signs, checked against the recordings:
// - flexion: the glove reports flexion NEGATIVE (curled grasps and the
//   calibration fist read -70 to -160 deg), the model positive: sign -1;
//   the thumb rotation (across the palm) reads -109 in the fist against -35
//   flat, the thumb IP -36 against -2: sign -1.
// - finger abduction: the glove software reports one abduction per finger
//   (derived from the between-finger sensors) as a rotation growing toward
//   the little finger. In the GraspDB14 calibration, the spread pose (MCPs
//   hyperextended) has I_ABD 27 deg lower and R_ABD, L_ABD 30 and 59 deg
//   higher than the flat hand with the fingers together, whose values the
//   MCP-90 pose repeats (at 90 deg MCP flexion the collateral ligaments do
//   not let fingers spread); over both datasets I_ABD falls and R_ABD, L_ABD
//   rise as the MCPs extend. The model's abduction is positive toward the
//   thumb: sign -1 for all four.
// - thumb abduction (thumb-index sensor) rises when the hand spreads (-30 to
//   -15 deg in the calibration) and opens for a grasp: the thumb turns away
//   from the index, toward +x: sign +1.
// - M_ABD barely moves (p5-p95 spans 6 deg in West & Hogan and 12 in
//   GraspDB14, against 18-45 for the other fingers; its correlation with
//   finger extension changes sign between the datasets): the middle finger
//   is the reference the other abductions are measured from, held at 0.
// neutral_referenced: the glove's zero of these sensors differs by tens of
// degrees between subjects (thumb rotation: over 100 deg), see reference_to_neutral.
constexpr std::array<JointSource, kJoints> kSources = {{
    {kGloveThumbRotation, -1.0, true},  // thumb_cmc_flex
    {kGloveThumbAbd, +1.0, true},       // thumb_cmc_abd
    {kGloveThumbMcp, -1.0, true},       // thumb_mcp_flex
    {kGloveThumbIp, -1.0, true},        // thumb_ip_flex
    {kGloveIndexMcp, -1.0, false},      // index_mcp_flex
    {kGloveIndexAbd, -1.0, true},       // index_mcp_abd
    {kGloveIndexPip, -1.0, false},      // index_pip_flex
    {kGloveIndexDip, -1.0, false},      // index_dip_flex
    {kGloveMiddleMcp, -1.0, false},     // middle_mcp_flex
    {-1, 1.0, false},                   // middle_mcp_abd: the reference, 0
    {kGloveMiddlePip, -1.0, false},     // middle_pip_flex
    {kGloveMiddleDip, -1.0, false},     // middle_dip_flex
    {kGloveRingMcp, -1.0, false},       // ring_mcp_flex
    {kGloveRingAbd, -1.0, true},        // ring_mcp_abd
    {kGloveRingPip, -1.0, false},       // ring_pip_flex
    {kGloveRingDip, -1.0, false},       // ring_dip_flex
    {kGloveLittleMcp, -1.0, false},     // little_mcp_flex
    {kGloveLittleAbd, -1.0, true},      // little_mcp_abd
    {kGloveLittlePip, -1.0, false},     // little_pip_flex
    {kGloveLittleDip, -1.0, false},     // little_dip_flex
}};

std::string_view trim(std::string_view s) {
  while (!s.empty() && (s.front() == ' ' || s.front() == '\t' || s.front() == '\r')) s.remove_prefix(1);
  while (!s.empty() && (s.back() == ' ' || s.back() == '\t' || s.back() == '\r')) s.remove_suffix(1);
  return s;
}

using csv_text::to_double;

// Calls fn(line_number, line) for every line; a blank line is an error
// except at the very end (trailing newlines).
template <typename Fn>
void for_each_line(std::string_view text, std::string_view source, Fn&& fn) {
  size_t pos = 0, line_no = 0;
  while (pos < text.size()) {
    size_t eol = text.find('\n', pos);
    if (eol == std::string_view::npos) eol = text.size();
    const std::string_view line = trim(text.substr(pos, eol - pos));
    pos = eol + 1;
    ++line_no;
    if (line.empty()) {
      if (pos >= text.size() || text.find_first_not_of(" \t\r\n", pos) == std::string_view::npos) break;
      throw FormatError(source, "line " + std::to_string(line_no), "empty line");
    }
    if (line.size() > 100'000) throw FormatError(source, "line " + std::to_string(line_no), "line too long");
    fn(line_no, line);
  }
}

void split(std::string_view line, bool on_comma, std::vector<std::string_view>& out) {
  if (on_comma) {
    csv_text::split(line, out);
    return;
  }
  out.clear();
  size_t i = 0;
  while (i < line.size()) {
    while (i < line.size() && (line[i] == ' ' || line[i] == '\t')) ++i;
    const size_t start = i;
    while (i < line.size() && line[i] != ' ' && line[i] != '\t') ++i;
    if (i > start) out.push_back(line.substr(start, i - start));
  }
}

std::string where(size_t line_no, std::string_view column = {}) {
  std::string w = "line " + std::to_string(line_no);
  if (!column.empty()) w.append(", column ").append(column);
  return w;
}

double angle_field(std::string_view text, std::string_view source, size_t line_no, std::string_view column) {
  const auto v = to_double(text);
  if (!v) throw FormatError(source, where(line_no, column), "not a number: \"" + std::string(text) + "\"");
  if (std::abs(*v) > kMaxGloveRadians)
    throw FormatError(source, where(line_no, column), "angle " + std::string(text) + " is beyond 2 pi (expected radians)");
  return *v;
}

double median_in_place(std::vector<double>& v) {
  const auto mid = v.begin() + static_cast<std::ptrdiff_t>(v.size() / 2);
  std::nth_element(v.begin(), mid, v.end());
  return *mid;
}

bool ends_with(std::string_view s, std::string_view tail) {
  return s.size() >= tail.size() && s.substr(s.size() - tail.size()) == tail;
}

std::string_view basename(std::string_view path) {
  const size_t slash = path.find_last_of('/');
  return slash == std::string_view::npos ? path : path.substr(slash + 1);
}

}  // namespace

const std::array<JointSource, kJoints>& glove_joint_sources() { return kSources; }

JointAngles glove_to_joints(const GloveAngles& radians) noexcept {
  JointAngles out{};
  for (size_t j = 0; j < static_cast<size_t>(kJoints); ++j) {
    const JointSource& src = kSources[j];
    out[j] = src.column < 0 ? 0.0 : src.sign * radians[static_cast<size_t>(src.column)] * kDegPerRad;
  }
  return out;
}

std::string_view dataset_name(GloveDataset dataset) {
  return dataset == GloveDataset::kWestHogan ? "west-hogan" : "graspdb14";
}

int GloveSamples::subject_index(const std::string& name, GloveDataset dataset) {
  const auto it = std::find(subjects.begin(), subjects.end(), name);
  if (it != subjects.end()) return static_cast<int>(it - subjects.begin());
  subjects.push_back(name);
  subject_dataset.push_back(dataset);
  return static_cast<int>(subjects.size() - 1);
}

GloveSamples GloveSamples::subset(const std::vector<bool>& keep_subject) const {
  // The subject table is copy-constructed, not copy-assigned into an empty
  // vector: GCC 12 for aarch64 at -O3 inlines vector<string>::operator= and
  // then reports -Wnull-dereference on the (empty) destroy loop.
  GloveSamples out{.joints = {}, .subject = {}, .subjects = subjects, .subject_dataset = subject_dataset};
  for (size_t k = 0; k < joints.size(); ++k) {
    const auto s = static_cast<size_t>(subject[k]);
    if (s < keep_subject.size() && keep_subject[s]) {
      out.joints.push_back(joints[k]);
      out.subject.push_back(subject[k]);
    }
  }
  return out;
}

size_t GloveSamples::count(GloveDataset dataset) const {
  size_t n = 0;
  for (const int s : subject) n += subject_dataset[static_cast<size_t>(s)] == dataset ? 1 : 0;
  return n;
}

void parse_west_hogan_csv(std::string_view text, std::string_view source, GloveSamples& out) {
  std::vector<std::string_view> fields;
  std::array<int, kGloveAngles> col{};
  col.fill(-1);
  int subject_col = -1;
  size_t header_fields = 0;
  bool have_header = false;
  for_each_line(text, source, [&](size_t line_no, std::string_view line) {
    split(line, true, fields);
    if (!have_header) {
      have_header = true;
      header_fields = fields.size();
      for (size_t i = 0; i < fields.size(); ++i) {
        if (fields[i] == "subject") subject_col = static_cast<int>(i);
        for (int c = 0; c < kGloveAngles; ++c)
          if (fields[i] == kGloveColumnNames[static_cast<size_t>(c)]) col[static_cast<size_t>(c)] = static_cast<int>(i);
      }
      if (subject_col < 0) throw FormatError(source, where(line_no), "header has no \"subject\" column");
      for (int c = 0; c < kGloveAngles; ++c)
        if (col[static_cast<size_t>(c)] < 0)
          throw FormatError(source, where(line_no),
                            "header has no \"" + std::string(kGloveColumnNames[static_cast<size_t>(c)]) + "\" column");
      return;
    }
    if (fields.size() != header_fields)
      throw FormatError(source, where(line_no),
                        "expected " + std::to_string(header_fields) + " fields, got " + std::to_string(fields.size()));
    const std::string_view subject_text = fields[static_cast<size_t>(subject_col)];
    int subject_id = -1;
    const auto [p, ec] = std::from_chars(subject_text.data(), subject_text.data() + subject_text.size(), subject_id);
    if (ec != std::errc() || p != subject_text.data() + subject_text.size() || subject_id < 0)
      throw FormatError(source, where(line_no, "subject"),
                        "expected a subject number, got \"" + std::string(subject_text) + "\"");
    GloveAngles angles{};
    for (int c = 0; c < kGloveAngles; ++c)
      angles[static_cast<size_t>(c)] = angle_field(fields[static_cast<size_t>(col[static_cast<size_t>(c)])], source,
                                                   line_no, kGloveColumnNames[static_cast<size_t>(c)]);
    out.joints.push_back(glove_to_joints(angles));
    out.subject.push_back(out.subject_index("wh-s" + std::to_string(subject_id), GloveDataset::kWestHogan));
  });
  if (!have_header) throw FormatError(source, "", "empty file (expected a header line)");
}

void parse_graspdb14_txt(std::string_view text, std::string_view source, std::string_view subject, GloveSamples& out) {
  constexpr size_t kLeading = 7;  // yyyy mm dd HH MM SS.sss switch
  constexpr size_t kFields = kLeading + kGloveAngles;
  static constexpr std::array<std::string_view, kLeading> kLeadingNames = {"year", "month", "day", "hour",
                                                                           "minute", "second", "switch"};
  const int subject_id = out.subject_index("gdb-" + std::string(subject), GloveDataset::kGraspDb14);
  std::vector<std::string_view> fields;
  size_t rows = 0;
  for_each_line(text, source, [&](size_t line_no, std::string_view line) {
    split(line, false, fields);
    if (fields.size() != kFields)
      throw FormatError(source, where(line_no),
                        "expected 30 fields (date, time, switch, 23 angles), got " + std::to_string(fields.size()));
    for (size_t i = 0; i < kLeading; ++i)
      if (!to_double(fields[i]))
        throw FormatError(source, where(line_no, kLeadingNames[i]), "not a number: \"" + std::string(fields[i]) + "\"");
    GloveAngles angles{};
    for (size_t c = 0; c < static_cast<size_t>(kGloveAngles); ++c)
      angles[c] = angle_field(fields[kLeading + c], source, line_no, kGloveColumnNames[c]);
    out.joints.push_back(glove_to_joints(angles));
    out.subject.push_back(subject_id);
    ++rows;
  });
  if (rows == 0) throw FormatError(source, "", "no samples");
}

std::string graspdb14_subject(std::string_view path) {
  const std::string_view name = basename(path);
  for (size_t i = name.size(); i-- > 0;) {
    if (i + 2 < name.size() && name.substr(i, 2) == "su" && std::isdigit(static_cast<unsigned char>(name[i + 2]))) {
      size_t end = i + 2;
      while (end < name.size() && std::isdigit(static_cast<unsigned char>(name[end]))) ++end;
      return std::string(name.substr(i, end - i));
    }
  }
  throw FormatError(path, "", "cannot tell the subject from the file name (GraspDB14 names end in \"-suNN\")");
}

std::string_view file_kind_name(GloveFileKind kind) {
  switch (kind) {
    case GloveFileKind::kWestHogan: return "west-hogan csv";
    case GloveFileKind::kGraspDb14Recording: return "graspdb14 recording";
    case GloveFileKind::kGraspDb14Calibration: return "graspdb14 calibration stream";
    case GloveFileKind::kGraspDb14Annotation: return "graspdb14 annotation";
  }
  return "?";
}

GloveFileKind classify_glove_file(const std::string& path, std::string_view text) {
  const std::string_view name = basename(path);
  if (ends_with(name, ".csv") || ends_with(name, ".CSV")) return GloveFileKind::kWestHogan;
  if (ends_with(name, ".txt") || ends_with(name, ".TXT")) {
    if (trim(text).substr(0, 1) == "#") return GloveFileKind::kGraspDb14Annotation;
    if (name.find("calib") != std::string_view::npos) return GloveFileKind::kGraspDb14Calibration;
    return GloveFileKind::kGraspDb14Recording;
  }
  throw FormatError(path, "", "unknown glove file type (expected a West & Hogan .csv or a GraspDB14 .txt)");
}

GloveSamples read_glove_files(const std::vector<std::string>& paths, const GloveReadOptions& options,
                              std::vector<GloveFileSummary>* summary, const std::function<void(int, int)>& progress) {
  GloveSamples out;
  int done = 0;
  for (const std::string& path : paths) {
    const std::string text = read_text_file(path, kMaxGloveFileBytes);
    GloveFileSummary s;
    s.path = path;
    s.kind = classify_glove_file(path, text);
    const size_t before = out.size();
    switch (s.kind) {
      case GloveFileKind::kWestHogan:
        parse_west_hogan_csv(text, path, out);
        s.used = true;
        break;
      case GloveFileKind::kGraspDb14Recording:
        parse_graspdb14_txt(text, path, graspdb14_subject(path), out);
        s.used = true;
        break;
      case GloveFileKind::kGraspDb14Calibration:
        if (options.include_calibration) {
          parse_graspdb14_txt(text, path, graspdb14_subject(path), out);
          s.used = true;
        } else {
          s.note = "calibration stream (posed postures held still, not natural motion)";
        }
        break;
      case GloveFileKind::kGraspDb14Annotation:
        s.note = "annotation of another recording's phases (no samples)";
        break;
    }
    s.samples = out.size() - before;
    if (summary) summary->push_back(std::move(s));
    if (progress) progress(++done, static_cast<int>(paths.size()));
  }
  return out;
}

std::string_view neutral_mode_name(NeutralMode mode) {
  switch (mode) {
    case NeutralMode::kGlove: return "glove";
    case NeutralMode::kThumbAndAbduction: return "thumb-abduction";
    case NeutralMode::kAll: return "all";
  }
  return "?";
}

std::vector<JointAngles> reference_to_neutral(GloveSamples& samples, NeutralMode mode, double open_fraction) {
  std::array<bool, kJoints> referenced{};
  for (size_t j = 0; j < static_cast<size_t>(kJoints); ++j)
    referenced[j] = kSources[j].column >= 0 &&
                    (mode == NeutralMode::kAll || (mode == NeutralMode::kThumbAndAbduction && kSources[j].neutral_referenced));

  std::vector<JointAngles> neutral(samples.subjects.size(), JointAngles{});
  std::vector<std::vector<size_t>> members(samples.subjects.size());
  for (size_t k = 0; k < samples.size(); ++k) members[static_cast<size_t>(samples.subject[k])].push_back(k);

  std::vector<std::pair<double, size_t>> openness;
  std::vector<double> values;
  for (size_t s = 0; s < members.size(); ++s) {
    const auto& idx = members[s];
    if (idx.empty()) continue;
    // Openness: MCP + PIP flexion of the four fingers (the glove's own zero,
    // unaffected by the neutral); a constant calibration offset of the
    // subject does not change which samples are the most open.
    openness.clear();
    for (const size_t k : idx) {
      const JointAngles& j = samples.joints[k];
      double flex = 0.0;
      for (int f = kIndex; f <= kLittle; ++f) flex += j[joint_index(f, kFlex1)] + j[joint_index(f, kFlex2)];
      openness.emplace_back(flex, k);
    }
    const size_t n_open = std::clamp<size_t>(static_cast<size_t>(std::lround(open_fraction * static_cast<double>(idx.size()))),
                                             1, idx.size());
    std::nth_element(openness.begin(), openness.begin() + static_cast<std::ptrdiff_t>(n_open - 1), openness.end());
    for (size_t j = 0; j < static_cast<size_t>(kJoints); ++j) {
      if (!referenced[j]) continue;
      values.clear();
      for (size_t o = 0; o < n_open; ++o) values.push_back(samples.joints[openness[o].second][j]);
      neutral[s][j] = median_in_place(values);
    }
    for (const size_t k : idx)
      for (size_t j = 0; j < static_cast<size_t>(kJoints); ++j) samples.joints[k][j] -= neutral[s][j];
  }
  return neutral;
}

size_t clamp_to_model_limits(GloveSamples& samples, const HandModel& model, std::array<size_t, kJoints>* per_joint) {
  size_t changed = 0;
  if (per_joint) per_joint->fill(0);
  for (JointAngles& j : samples.joints) {
    const JointAngles c = clamp_to_limits(model, j);
    for (size_t r = 0; r < static_cast<size_t>(kJoints); ++r)
      if (c[r] != j[r]) {
        ++changed;
        if (per_joint) ++(*per_joint)[r];
      }
    j = c;
  }
  return changed;
}

}  // namespace handcap::space
