#include "engine/io/pose_csv.hpp"

#include <cerrno>
#include <charconv>
#include <cmath>
#include <cstring>
#include <optional>
#include <stdexcept>

#include "engine/io/format_error.hpp"

namespace handcap {

namespace {

constexpr std::array<std::string_view, 8> kPoseColumns = {"frame", "tx", "ty", "s", "qw", "qx", "qy", "qz"};

std::string_view trim(std::string_view s) {
  while (!s.empty() && (s.front() == ' ' || s.front() == '\t')) s.remove_prefix(1);
  while (!s.empty() && (s.back() == ' ' || s.back() == '\t' || s.back() == '\r')) s.remove_suffix(1);
  return s;
}

void split(std::string_view line, std::vector<std::string_view>& out) {
  out.clear();
  size_t start = 0;
  while (true) {
    const size_t comma = line.find(',', start);
    out.push_back(trim(line.substr(start, comma == std::string_view::npos ? std::string_view::npos : comma - start)));
    if (comma == std::string_view::npos) break;
    start = comma + 1;
  }
}

std::optional<double> to_double(std::string_view s) {
  if (s.empty()) return std::nullopt;
  if (s.front() == '+') s.remove_prefix(1);
  double v = 0;
  const auto [p, ec] = std::from_chars(s.data(), s.data() + s.size(), v);
  if (ec != std::errc() || p != s.data() + s.size() || !std::isfinite(v)) return std::nullopt;
  return v;
}

}  // namespace

std::vector<PoseRecord> parse_pose_csv(std::string_view text, std::string_view source) {
  auto fail = [&](size_t line, std::string_view where, std::string_view reason) -> void {
    std::string w = "line " + std::to_string(line);
    if (!where.empty()) w.append(", column ").append(where);
    throw FormatError(source, w, reason);
  };

  std::vector<std::string_view> fields;
  std::vector<std::string> header;
  // Column index of each required field: 8 pose columns then the 20 joints.
  std::array<int, 8 + kJoints> col{};
  col.fill(-1);
  int status_col = -1, score_col = -1;
  std::vector<PoseRecord> records;

  size_t pos = 0, line_no = 0;
  bool have_header = false;
  while (pos < text.size()) {
    size_t eol = text.find('\n', pos);
    if (eol == std::string_view::npos) eol = text.size();
    std::string_view line = text.substr(pos, eol - pos);
    pos = eol + 1;
    ++line_no;
    if (!line.empty() && line.back() == '\r') line.remove_suffix(1);
    if (trim(line).empty()) {
      // A blank last line is a trailing newline; a blank line in between is not a row.
      if (pos >= text.size()) break;
      fail(line_no, "", "empty line");
    }
    if (line.size() > 1'000'000) fail(line_no, "", "line too long");
    split(line, fields);

    if (!have_header) {
      have_header = true;
      if (fields.size() > kMaxCsvColumns)
        fail(line_no, "", "too many columns (" + std::to_string(fields.size()) + ", limit " +
                              std::to_string(kMaxCsvColumns) + ")");
      for (size_t i = 0; i < fields.size(); ++i) {
        const std::string name(fields[i]);
        for (const auto& h : header)
          if (h == name) fail(line_no, quote_input(name), "duplicate column name");
        header.push_back(name);
        for (size_t k = 0; k < kPoseColumns.size(); ++k)
          if (name == kPoseColumns[k]) col[k] = static_cast<int>(i);
        for (int k = 0; k < kJoints; ++k)
          if (name == kJointColumns[k]) col[8 + k] = static_cast<int>(i);
        if (name == "status") status_col = static_cast<int>(i);
        if (name == "score") score_col = static_cast<int>(i);
      }
      for (size_t k = 0; k < col.size(); ++k)
        if (col[k] < 0) {
          const std::string_view missing = k < 8 ? kPoseColumns[k] : kJointColumns[k - 8];
          fail(line_no, missing, "required column missing from the header");
        }
      continue;
    }

    if (fields.size() != header.size())
      fail(line_no, "", "expected " + std::to_string(header.size()) + " fields, got " + std::to_string(fields.size()));
    if (records.size() >= kMaxCsvRows) fail(line_no, "", "too many rows");

    PoseRecord rec;
    double v[8 + kJoints];
    for (size_t k = 0; k < col.size(); ++k) {
      const auto d = to_double(fields[col[k]]);
      if (!d) fail(line_no, header[col[k]], "not a finite number: " + quote_input(fields[col[k]]));
      v[k] = *d;
    }
    if (v[0] < 0 || v[0] != std::floor(v[0]) || v[0] > 1e9) fail(line_no, "frame", "must be a non-negative integer");
    rec.frame = static_cast<int>(v[0]);
    if (!records.empty() && rec.frame <= records.back().frame)
      fail(line_no, "frame", "frames must be strictly increasing");
    rec.pose.tx = v[1];
    rec.pose.ty = v[2];
    rec.pose.s = v[3];
    if (!(rec.pose.s > 0)) fail(line_no, "s", "scale must be > 0");
    const Eigen::Quaterniond q(v[4], v[5], v[6], v[7]);
    const double qn = q.norm();
    if (std::abs(qn - 1.0) > 1e-2) fail(line_no, "qw", "quaternion is not unit length (norm " + std::to_string(qn) + ")");
    rec.pose.R = rotation_from_quaternion(q);
    for (int k = 0; k < kJoints; ++k) {
      rec.joints[k] = v[8 + k];
      if (std::abs(rec.joints[k]) > 360.0) fail(line_no, kJointColumns[k], "joint angle beyond 360 degrees");
    }
    if (status_col >= 0) rec.status = std::string(fields[status_col]);
    if (score_col >= 0) {
      if (const auto d = to_double(fields[score_col])) rec.score = *d;
    }
    records.push_back(std::move(rec));
  }
  if (!have_header) throw FormatError(source, "", "empty file (no header line)");
  return records;
}

std::vector<PoseRecord> read_pose_csv(const std::string& path) {
  return parse_pose_csv(read_text_file(path, kMaxCsvBytes), path);
}

PoseCsvWriter::~PoseCsvWriter() { close(); }

void PoseCsvWriter::open(const std::string& path, Columns columns) {
  close();
  path_ = path;
  columns_ = columns;
  ok_ = true;
  if (path == "-") {
    file_ = stdout;
    owns_ = false;
  } else {
    file_ = std::fopen(path.c_str(), "wb");
    if (!file_) throw OutputError(path + ": cannot open for writing: " + std::strerror(errno));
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

void write_pose_csv(const std::string& path, const std::vector<PoseRecord>& records) {
  PoseCsvWriter w;
  w.open(path, {});
  for (const auto& r : records) w.write(r);
  if (!w.close()) throw OutputError(path + ": write failed");
}

}  // namespace handcap
