// Line and field reading shared by the CSV readers (pose CSV, formats.md
// section 3; 2-D keypoints, section 6): comma separated, `.` decimal point,
// LF or CRLF line ends, one header line. Failures are FormatErrors
// "<file>: line N[, column C]: <reason>" (format_error.hpp).
#pragma once

#include <cstddef>
#include <optional>
#include <string>
#include <string_view>
#include <vector>

namespace handcap::csv_text {

// Limits of every CSV reader (docs/formats.md): a file beyond them is refused as malformed.
inline constexpr size_t kMaxFileBytes = size_t{1} << 30;  // 1 GiB
inline constexpr size_t kMaxRows = 10'000'000;
inline constexpr size_t kMaxLineBytes = 1'000'000;
inline constexpr size_t kMaxColumns = 1024;  // the tracker writes 73; the header check is quadratic in it
inline constexpr double kMaxFrame = 1e9;     // largest frame index
inline constexpr double kMaxPixel = 1e6;     // largest |u|, |v| of an image point (px)

// Spaces and tabs off both ends (and a trailing '\r').
std::string_view trim(std::string_view s);

// The comma-separated fields of one line, each trimmed, into `out` (cleared first).
void split(std::string_view line, std::vector<std::string_view>& out);

// A finite decimal number (an optional leading '+'; no hex, inf or nan);
// nullopt for anything else, the empty field included.
std::optional<double> to_double(std::string_view s);

// An integer in 0..max written as a number ("7", "7.0"); nullopt otherwise.
std::optional<long long> to_index(std::string_view s, double max);

// Reads a CSV text line by line. A blank last line is the file's trailing
// newline; a blank line before it, a line over kMaxLineBytes, a header over
// kMaxColumns columns or with a name twice, and a row whose field count is not
// the header's are refused.
class LineReader {
 public:
  LineReader(std::string_view text, std::string_view source) : text_(text), source_(source) {}

  // Reads the header line; false for an empty file (no line at all).
  bool read_header();
  const std::vector<std::string>& header() const { return header_; }
  // Index of the named column, or -1.
  int column(std::string_view name) const;
  // Index of the named column; fails "required column missing from the header".
  int required_column(std::string_view name) const;

  // The next row's fields (valid until the next call); false at the end.
  bool next_row(std::vector<std::string_view>& fields);
  size_t line() const { return line_no_; }

  // Throws FormatError(source, "line N[, column <column>]", reason).
  [[noreturn]] void fail(std::string_view column, std::string_view reason) const;
  // The same naming the column of field `index` of the header.
  [[noreturn]] void fail_at(int index, std::string_view reason) const { fail(header_.at(index), reason); }

 private:
  bool next_line(std::string_view& line);

  std::string_view text_;
  std::string_view source_;
  size_t pos_ = 0, line_no_ = 0;
  std::vector<std::string> header_;
};

}  // namespace handcap::csv_text
