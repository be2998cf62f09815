// Reader and writer of the pose CSV (formats.md section 3).
#pragma once

#include <array>
#include <cstdio>
#include <limits>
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
};

inline constexpr size_t kMaxCsvBytes = size_t{1} << 30;  // 1 GiB
inline constexpr size_t kMaxCsvRows = 10'000'000;
inline constexpr size_t kMaxCsvColumns = 1024;  // the tracker writes 73; the header check is quadratic in it

// Parses and validates a pose CSV; `source` names the file in error messages.
// Throws FormatError ("truth.csv: line 7, column qw: not a number").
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
  void open(const std::string& path, Columns columns);
  // Returns false when the write failed (e.g. disk full); the error is sticky.
  bool write(const PoseRecord& rec, const std::array<Eigen::Vector2d, kKeypoints>* keypoints = nullptr,
             double latency_ms = 0.0) noexcept;
  bool flush() noexcept;
  bool close() noexcept;
  bool ok() const noexcept { return ok_; }
  // errno of the first failed write or flush (0: none or unknown).
  int error_number() const noexcept { return errno_; }
  const std::string& path() const noexcept { return path_; }

 private:
  void fail() noexcept;

  FILE* file_ = nullptr;
  bool owns_ = false;
  bool ok_ = true;
  int errno_ = 0;
  Columns columns_{};
  std::string path_;
  fmt::memory_buffer buf_;
};

// Whole-file convenience writer (tests, synth).
void write_pose_csv(const std::string& path, const std::vector<PoseRecord>& records);

}  // namespace handcap
