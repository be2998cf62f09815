#include "engine/io/csv_text.hpp"

#include <charconv>
#include <cmath>

#include "engine/io/format_error.hpp"

namespace handcap::csv_text {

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

std::optional<long long> to_index(std::string_view s, double max) {
  const auto d = to_double(s);
  if (!d || *d < 0 || *d > max || *d != std::floor(*d)) return std::nullopt;
  return static_cast<long long>(*d);
}

bool LineReader::next_line(std::string_view& line) {
  while (pos_ < text_.size()) {
    size_t eol = text_.find('\n', pos_);
    if (eol == std::string_view::npos) eol = text_.size();
    line = text_.substr(pos_, eol - pos_);
    pos_ = eol + 1;
    ++line_no_;
    if (!line.empty() && line.back() == '\r') line.remove_suffix(1);
    if (trim(line).empty()) {
      // A blank last line is a trailing newline; a blank line in between is not a row.
      if (pos_ >= text_.size()) return false;
      fail("", "empty line");
    }
    if (line.size() > kMaxLineBytes) fail("", "line too long");
    return true;
  }
  return false;
}

bool LineReader::read_header() {
  std::string_view line;
  if (!next_line(line)) return false;
  std::vector<std::string_view> fields;
  split(line, fields);
  if (fields.size() > kMaxColumns)
    fail("", "too many columns (" + std::to_string(fields.size()) + ", limit " + std::to_string(kMaxColumns) + ")");
  header_.clear();
  for (const std::string_view f : fields) {
    const std::string name(f);
    for (const auto& h : header_)
      if (h == name) fail(quote_input(name), "duplicate column name");
    header_.push_back(name);
  }
  return true;
}

int LineReader::column(std::string_view name) const {
  for (size_t i = 0; i < header_.size(); ++i)
    if (header_[i] == name) return static_cast<int>(i);
  return -1;
}

int LineReader::required_column(std::string_view name) const {
  const int c = column(name);
  if (c < 0) fail(name, "required column missing from the header");
  return c;
}

bool LineReader::next_row(std::vector<std::string_view>& fields) {
  std::string_view line;
  if (!next_line(line)) return false;
  split(line, fields);
  if (fields.size() != header_.size())
    fail("", "expected " + std::to_string(header_.size()) + " fields, got " + std::to_string(fields.size()));
  return true;
}

void LineReader::fail(std::string_view column, std::string_view reason) const {
  std::string where = "line " + std::to_string(line_no_);
  if (!column.empty()) where.append(", column ").append(column);
  throw FormatError(source_, where, reason);
}

}  // namespace handcap::csv_text
