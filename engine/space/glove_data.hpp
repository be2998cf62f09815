// CyberGlove joint-angle recordings as model joint angles, the raw material
// of the configuration space (paper section 2: "more than 30,000 joint angle
// data from various hand motions using CyberGlove").
//
// Two public datasets share the glove software's 23-angle order (radians):
//   T_Rot T_MCP T_IP T_ABD | I_MCP I_PIP I_DIP I_ABD | M_... | R_... | L_... | PA W_Pitch W_Yaw
// - West & Hogan reach-to-grasp (CSV: subject, object, t_s, 23 angles);
// - GraspDB14 (whitespace: yyyy mm dd HH MM SS.sss switch, 23 angles; the
//   subject is in the file name, "...-su04.txt").
// The mapping onto the 20 joints of formats.md section 3 (signs, which
// column feeds which joint, the neutral reference) was worked out from the
// data and is documented in docs/configuration-space.md; glove_joint_sources()
// is the table.
#pragma once

#include <array>
#include <cstddef>
#include <cstdint>
#include <functional>
#include <string>
#include <string_view>
#include <vector>

#include "engine/model/hand_model.hpp"

namespace handcap::space {

inline constexpr int kGloveAngles = 23;

// Column index within the 23 angles of one record.
enum GloveColumn : int {
  kGloveThumbRotation = 0, kGloveThumbMcp, kGloveThumbIp, kGloveThumbAbd,
  kGloveIndexMcp, kGloveIndexPip, kGloveIndexDip, kGloveIndexAbd,
  kGloveMiddleMcp, kGloveMiddlePip, kGloveMiddleDip, kGloveMiddleAbd,
  kGloveRingMcp, kGloveRingPip, kGloveRingDip, kGloveRingAbd,
  kGloveLittleMcp, kGloveLittlePip, kGloveLittleDip, kGloveLittleAbd,
  kGlovePalmArch, kGloveWristPitch, kGloveWristYaw
};

// West & Hogan's header names; GraspDB14 files have no header.
inline constexpr std::array<std::string_view, kGloveAngles> kGloveColumnNames = {
    "T_Rot", "T_MCP", "T_IP",  "T_ABD", "I_MCP", "I_PIP", "I_DIP", "I_ABD", "M_MCP", "M_PIP", "M_DIP", "M_ABD",
    "R_MCP", "R_PIP", "R_DIP", "R_ABD", "L_MCP", "L_PIP", "L_DIP", "L_ABD", "PA",    "W_Pitch", "W_Yaw"};

using GloveAngles = std::array<double, kGloveAngles>;  // radians, as recorded

// How one model joint is read from a record: joint = sign * degrees(column),
// then (when neutral_referenced) minus the subject's neutral, see
// reference_to_neutral(). column -1: the joint is held at 0 (middle
// abduction, the reference the other abductions are measured from).
struct JointSource {
  int column = -1;
  double sign = 1.0;
  bool neutral_referenced = false;
};
const std::array<JointSource, kJoints>& glove_joint_sources();

// Signs and degrees only: no neutral, no clamping.
JointAngles glove_to_joints(const GloveAngles& radians) noexcept;

enum class GloveDataset : uint8_t { kWestHogan = 0, kGraspDb14 = 1 };
std::string_view dataset_name(GloveDataset dataset);  // "west-hogan", "graspdb14"

// Samples of any number of recordings, each with its subject.
struct GloveSamples {
  std::vector<JointAngles> joints;
  std::vector<int> subject;               // per sample, index into subjects
  std::vector<std::string> subjects;      // "wh-s3", "gdb-su04": unique across datasets
  std::vector<GloveDataset> subject_dataset;  // per subject

  size_t size() const { return joints.size(); }
  // Index of the subject of that name, added if new.
  int subject_index(const std::string& name, GloveDataset dataset);
  // Samples whose subject has keep[subject] set (subject table kept whole).
  GloveSamples subset(const std::vector<bool>& keep_subject) const;
  size_t count(GloveDataset dataset) const;
};

inline constexpr size_t kMaxGloveFileBytes = size_t{1} << 28;  // 256 MiB
// Angles beyond +-2 pi cannot be radians; such a file was written in degrees.
inline constexpr double kMaxGloveRadians = 6.2832;

// Readers: append the file's samples to `out`. Throw FormatError naming the
// file, the line (and column) and the reason.
void parse_west_hogan_csv(std::string_view text, std::string_view source, GloveSamples& out);
void parse_graspdb14_txt(std::string_view text, std::string_view source, std::string_view subject,
                         GloveSamples& out);
// "su04" from ".../vt_10_ex01-rad-003-grasp-su04.txt"; throws FormatError when
// the name carries no "suNN".
std::string graspdb14_subject(std::string_view path);

enum class GloveFileKind { kWestHogan, kGraspDb14Recording, kGraspDb14Calibration, kGraspDb14Annotation };
std::string_view file_kind_name(GloveFileKind kind);
// By extension and content: *.csv is West & Hogan; a *.txt whose first line
// starts with '#' is a GraspDB14 annotation (phases, no samples); a *.txt
// named "*calib*" is a calibration stream (posed calibration postures held
// still, not natural motion); other *.txt are recordings. Throws FormatError
// for anything else.
GloveFileKind classify_glove_file(const std::string& path, std::string_view text);

struct GloveFileSummary {
  std::string path;
  GloveFileKind kind = GloveFileKind::kWestHogan;
  size_t samples = 0;  // samples taken from the file (0 when skipped)
  bool used = false;
  std::string note;    // why it was skipped
};

struct GloveReadOptions {
  bool include_calibration = false;  // GraspDB14 calibration streams are skipped by default
};

// Reads every file (skipping annotations, and calibration streams unless
// asked); `progress(done_files, total_files)` after each file.
GloveSamples read_glove_files(const std::vector<std::string>& paths, const GloveReadOptions& options,
                              std::vector<GloveFileSummary>* summary = nullptr,
                              const std::function<void(int, int)>& progress = {});

// Which joints are measured from a per-subject neutral rather than the
// glove's own zero (docs/configuration-space.md, "Neutral reference").
enum class NeutralMode { kGlove, kThumbAndAbduction, kAll };
std::string_view neutral_mode_name(NeutralMode mode);  // "glove", "thumb-abduction", "all"

inline constexpr double kNeutralOpenFraction = 0.05;

// Per subject: the neutral is the per-joint median of the subject's most
// open samples (the `open_fraction` with the least MCP + PIP flexion of the
// four fingers); it is subtracted from the joints the mode selects, so the
// subject's open hand sits at the model's zero (rest angle, flat finger).
// Returns the neutral of each subject (zero where not subtracted).
std::vector<JointAngles> reference_to_neutral(GloveSamples& samples, NeutralMode mode,
                                              double open_fraction = kNeutralOpenFraction);

// Clamps every sample to the model's joint limits; returns how many values
// changed, and per joint in `per_joint` when given.
size_t clamp_to_model_limits(GloveSamples& samples, const HandModel& model,
                             std::array<size_t, kJoints>* per_joint = nullptr);

}  // namespace handcap::space
