// Reader and writer of the pose CSV (formats.md section 3).
#pragma once

#include <array>
#include <cstdio>
#include <limits>
#include <optional>
#include <string>
#include <string_view>
#include <vector>

#include <fmt/format.h>

#include "engine/model/hand_model.hpp"
#include "engine/model/pose.hpp"

namespace handcap {

struct PoseRecord {
  int frame = 0;
  Pose pose;
  JointAngles joints{};
  // Optional columns (NaN / empty when absent).
  double score = std::numeric_limits<double>::quiet_NaN();
  std::string status;
  // k0_u, k0_v ... k20_u, k20_v as read: empty where the file has no
  // keypoint columns or the row's are empty. (PoseCsvWriter::write takes the
  // keypoints to write as its own argument.)
  std::optional<std::array<Eigen::Vector2d, kKeypoints>> keypoints;
};

// Parses and validates a pose CSV; `source` names the file in error messages.
// Throws FormatError ("truth.csv: line 7, column qw: not a number"). Keypoint
// columns, when there, must be all 42 of them, and each row's all empty or all
// finite numbers within csv_text::kMaxPixel. Limits: csv_text.hpp.
std::vector<PoseRecord> parse_pose_csv(std::string_view text, std::string_view source);
std::vector<PoseRecord> read_pose_csv(const std::string& path);

// Streaming writer. The header is written by open(); write() formats into a
// buffer reused across rows, so the steady state does not allocate.
class PoseCsvWriter {
 public:
  struct Columns {
    bool keypoints = false;  // k0_u, k0_v ... k20_u, k20_v
    bool score = false;
    bool status = false;
    bool latency = false;    // latency_ms
  };

  PoseCsvWriter() = default;
  ~PoseCsvWriter();
  PoseCsvWriter(const PoseCsvWriter&) = delete;
  PoseCsvWriter& operator=(const PoseCsvWriter&) = delete;

  // "-" writes to stdout. Throws OutputError when the file cannot be opened.
  // `name` (default: `path`) is what path() and messages call the output,
  // e.g. the target of a temporary file (platform/files/output_file.hpp).
  void open(const std::string& path, Columns columns, const std::string& name = {});
  // Returns false when the write failed (e.g. disk full); the error is sticky.
  bool write(const PoseRecord& rec, const std::array<Eigen::Vector2d, kKeypoints>* keypoints = nullptr,
             double latency_ms = 0.0) noexcept;
  bool flush() noexcept;
  bool close() noexcept;
  // Every row flushed as it is written, so a reader following the output
  // (a pipe, a file read while a camera runs) never sees a cut row.
  void set_flush_each_row(bool on) noexcept { flush_each_row_ = on; }
  bool ok() const noexcept { return ok_; }
  // errno of the first failed write or flush (0: none or unknown).
  int error_number() const noexcept { return errno_; }
  const std::string& path() const noexcept { return path_; }

 private:
  void fail() noexcept;

  FILE* file_ = nullptr;
  bool owns_ = false;
  bool ok_ = true;
  bool flush_each_row_ = false;
  int errno_ = 0;
  Columns columns_{};
  std::string path_;
  fmt::memory_buffer buf_;
};

// How far a pose may put the hand: drawn at scale s the model spans up to
// 2 s hand_reach_mm(model) px, which must lie in [kMinHandSpanPx,
// kMaxViewMultiple * max(width, height)], and (tx, ty) must lie within
// kMaxViewMultiple * max(width, height) px of the image centre. A pose beyond
// that cannot show the hand in the image.
inline constexpr double kMinHandSpanPx = 1.0;
inline constexpr double kMaxViewMultiple = 8.0;

// Throws FormatError naming `source`, the row's frame and the field (tx, ty or
// s) when `row` puts the hand outside those bounds for a width x height image.
void check_pose_in_view(const PoseRecord& row, const HandModel& model, int width, int height,
                        const std::string& source);

// Whole-file convenience writer (tests, synth).
void write_pose_csv(const std::string& path, const std::vector<PoseRecord>& records);

}  // namespace handcap
