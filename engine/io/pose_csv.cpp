#include "engine/io/pose_csv.hpp"

#include <algorithm>
#include <cerrno>
#include <cmath>
#include <cstring>

#include "engine/io/csv_text.hpp"
#include "engine/io/format_error.hpp"

namespace handcap {

namespace {

constexpr std::array<std::string_view, 8> kPoseColumns = {"frame", "tx", "ty", "s", "qw", "qx", "qy", "qz"};

}  // namespace

std::vector<PoseRecord> parse_pose_csv(std::string_view text, std::string_view source) {
  using csv_text::to_double;
  csv_text::LineReader in(text, source);
  if (!in.read_header()) throw FormatError(source, "", "empty file (no header line)");
  // Column index of each required field: 8 pose columns then the 20 joints.
  std::array<int, 8 + kJoints> col{};
  for (size_t k = 0; k < col.size(); ++k)
    col[k] = in.required_column(k < 8 ? kPoseColumns[k] : kJointColumns[k - 8]);
  const int status_col = in.column("status"), score_col = in.column("score");
  // k0_u, k0_v ... k20_u, k20_v: all of them or none.
  std::array<int, 2 * kKeypoints> kp_col{};
  int kp_present = 0;
  for (int k = 0; k < 2 * kKeypoints; ++k) {
    kp_col[k] = in.column(fmt::format("k{}_{}", k / 2, k % 2 == 0 ? 'u' : 'v'));
    kp_present += kp_col[k] >= 0;
  }
  if (kp_present > 0 && kp_present < 2 * kKeypoints)
    for (int k = 0; k < 2 * kKeypoints; ++k)
      if (kp_col[k] < 0)
        in.fail(fmt::format("k{}_{}", k / 2, k % 2 == 0 ? 'u' : 'v'),
                "keypoint column missing from the header (the other keypoint columns are there)");

  std::vector<std::string_view> fields;
  std::vector<PoseRecord> records;
  while (in.next_row(fields)) {
    if (records.size() >= csv_text::kMaxRows) in.fail("", "too many rows");
    PoseRecord rec;
    double v[8 + kJoints];
    for (size_t k = 0; k < col.size(); ++k) {
      const auto d = to_double(fields[col[k]]);
      if (!d) in.fail_at(col[k], "not a finite number: " + quote_input(fields[col[k]]));
      v[k] = *d;
    }
    if (v[0] < 0 || v[0] != std::floor(v[0]) || v[0] > csv_text::kMaxFrame)
      in.fail("frame", "must be a non-negative integer");
    rec.frame = static_cast<int>(v[0]);
    if (!records.empty() && rec.frame <= records.back().frame)
      in.fail("frame", "frames must be strictly increasing");
    rec.pose.tx = v[1];
    rec.pose.ty = v[2];
    rec.pose.s = v[3];
    if (!(rec.pose.s > 0)) in.fail("s", "scale must be > 0");
    const Eigen::Quaterniond q(v[4], v[5], v[6], v[7]);
    const double qn = q.norm();
    if (std::abs(qn - 1.0) > 1e-2) in.fail("qw", "quaternion is not unit length (norm " + std::to_string(qn) + ")");
    rec.pose.R = rotation_from_quaternion(q);
    for (int k = 0; k < kJoints; ++k) {
      rec.joints[k] = v[8 + k];
      if (std::abs(rec.joints[k]) > 360.0) in.fail(kJointColumns[k], "joint angle beyond 360 degrees");
    }
    if (status_col >= 0) rec.status = std::string(fields[status_col]);
    if (score_col >= 0) {
      if (const auto d = to_double(fields[score_col])) rec.score = *d;
    }
    if (kp_present > 0) {
      int empty = 0;
      for (const int c : kp_col) empty += fields[c].empty();
      if (empty > 0 && empty < 2 * kKeypoints)
        for (const int c : kp_col)
          if (fields[c].empty()) in.fail_at(c, "empty, but other keypoint columns of the row are not (all or none)");
      if (empty == 0) {
        auto& pts = rec.keypoints.emplace();
        for (int k = 0; k < 2 * kKeypoints; ++k) {
          const int c = kp_col[k];
          const auto d = to_double(fields[c]);
          if (!d) in.fail_at(c, "not a finite number: " + quote_input(fields[c]));
          if (std::abs(*d) > csv_text::kMaxPixel) in.fail_at(c, "beyond the image coordinate limit (1e6 px)");
          pts[k / 2][k % 2] = *d;
        }
      }
    }
    records.push_back(std::move(rec));
  }
  return records;
}

std::vector<PoseRecord> read_pose_csv(const std::string& path) {
  return parse_pose_csv(read_text_file(path, csv_text::kMaxFileBytes), path);
}

PoseCsvWriter::~PoseCsvWriter() { close(); }

void PoseCsvWriter::open(const std::string& path, Columns columns, const std::string& display_name) {
  close();
  path_ = display_name.empty() ? path : display_name;
  columns_ = columns;
  ok_ = true;
  if (path == "-") {
    file_ = stdout;
    owns_ = false;
  } else {
    file_ = std::fopen(path.c_str(), "wb");
    if (!file_) throw OutputError(path_ + ": cannot open for writing: " + std::strerror(errno));
    owns_ = true;
  }
  buf_.clear();
  buf_.reserve(4096);
  fmt::format_to(std::back_inserter(buf_), "frame,tx,ty,s,qw,qx,qy,qz");
  for (const auto& name : kJointColumns) fmt::format_to(std::back_inserter(buf_), ",{}", name);
  if (columns_.keypoints)
    for (int k = 0; k < kKeypoints; ++k) fmt::format_to(std::back_inserter(buf_), ",k{0}_u,k{0}_v", k);
  if (columns_.score) fmt::format_to(std::back_inserter(buf_), ",score");
  if (columns_.status) fmt::format_to(std::back_inserter(buf_), ",status");
  if (columns_.latency) fmt::format_to(std::back_inserter(buf_), ",latency_ms");
  buf_.push_back('\n');
  if (std::fwrite(buf_.data(), 1, buf_.size(), file_) != buf_.size()) fail();
}

bool PoseCsvWriter::write(const PoseRecord& rec, const std::array<Eigen::Vector2d, kKeypoints>* keypoints,
                          double latency_ms) noexcept {
  if (!file_ || !ok_) return false;
  buf_.clear();
  const Eigen::Quaterniond q = quaternion_from_rotation(rec.pose.R);
  auto out = std::back_inserter(buf_);
  fmt::format_to(out, "{},{:.4f},{:.4f},{:.6f},{:.8f},{:.8f},{:.8f},{:.8f}", rec.frame, rec.pose.tx, rec.pose.ty,
                 rec.pose.s, q.w(), q.x(), q.y(), q.z());
  for (double a : rec.joints) fmt::format_to(out, ",{:.4f}", a);
  if (columns_.keypoints) {
    for (int k = 0; k < kKeypoints; ++k) {
      if (keypoints)
        fmt::format_to(out, ",{:.3f},{:.3f}", (*keypoints)[k].x(), (*keypoints)[k].y());
      else
        fmt::format_to(out, ",,");
    }
  }
  if (columns_.score) {
    if (std::isfinite(rec.score))
      fmt::format_to(out, ",{:.4f}", rec.score);
    else
      fmt::format_to(out, ",");
  }
  if (columns_.status) fmt::format_to(out, ",{}", rec.status.empty() ? std::string_view("ok") : rec.status);
  if (columns_.latency) fmt::format_to(out, ",{:.3f}", latency_ms);
  buf_.push_back('\n');
  if (std::fwrite(buf_.data(), 1, buf_.size(), file_) != buf_.size()) fail();
  if (flush_each_row_ && ok_ && std::fflush(file_) != 0) fail();
  return ok_;
}

void PoseCsvWriter::fail() noexcept {
  if (ok_) errno_ = errno;  // the first failure names the cause (ENOSPC, EPIPE, ...)
  ok_ = false;
}

bool PoseCsvWriter::flush() noexcept {
  if (!file_) return ok_;
  if (std::fflush(file_) != 0) fail();
  return ok_;
}

bool PoseCsvWriter::close() noexcept {
  if (!file_) return ok_;
  flush();
  if (owns_ && std::fclose(file_) != 0) fail();
  file_ = nullptr;
  return ok_;
}

void check_pose_in_view(const PoseRecord& row, const HandModel& model, int width, int height,
                        const std::string& source) {
  const double side = static_cast<double>(std::max(width, height));
  const double limit = kMaxViewMultiple * side;
  const double span = 2.0 * row.pose.s * hand_reach_mm(model);
  const std::string where = fmt::format("frame {}, column ", row.frame);
  if (!(span >= kMinHandSpanPx) || !(span <= limit))
    throw FormatError(source, where + "s",
                      fmt::format("scale {:g} px/mm draws the hand {:g} px across; a {}x{} image needs {:g} to {:g} px",
                                  row.pose.s, span, width, height, kMinHandSpanPx, limit));
  const double cx = 0.5 * (width - 1), cy = 0.5 * (height - 1);
  if (!(std::abs(row.pose.tx - cx) <= limit))
    throw FormatError(source, where + "tx",
                      fmt::format("{:g} px is more than {:g} px from the {}x{} image", row.pose.tx, limit, width, height));
  if (!(std::abs(row.pose.ty - cy) <= limit))
    throw FormatError(source, where + "ty",
                      fmt::format("{:g} px is more than {:g} px from the {}x{} image", row.pose.ty, limit, width, height));
}

void write_pose_csv(const std::string& path, const std::vector<PoseRecord>& records) {
  PoseCsvWriter w;
  w.open(path, {});
  for (const auto& r : records) w.write(r);
  if (!w.close()) throw OutputError(path + ": write failed");
}

}  // namespace handcap
