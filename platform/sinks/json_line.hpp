// One JSON object per line in a fixed buffer: the text the network sinks
// (udp_sink.hpp, mqtt_sink.hpp) send for each frame.
#pragma once

#include <cstddef>
#include <string_view>
#include <vector>

namespace handcap::platform {

// A JSON object formatted into a fixed buffer, one line per frame:
//   line.clear(); line.begin_object(); line.key("frame"); line.value(12); ...
//   line.end_object(); sink.send(line.finish());
// Appends never allocate; text that does not fit sets overflow() and the line
// must not be sent. Non-finite numbers are written as null (JSON has no NaN).
class JsonLine {
 public:
  explicit JsonLine(size_t capacity = 4096) : buffer_(capacity) {}

  void clear() noexcept;
  void begin_object() noexcept { open('{'); }
  void end_object() noexcept { close('}'); }
  void begin_array() noexcept { open('['); }
  void end_array() noexcept { close(']'); }
  void key(std::string_view name) noexcept;
  void value(double v, int precision = 6) noexcept;  // %.{precision}g
  void value(long long v) noexcept;
  void value(int v) noexcept { value(static_cast<long long>(v)); }
  void value(bool v) noexcept;
  void value(std::string_view s) noexcept;
  void value(const char* s) noexcept { value(std::string_view(s ? s : "")); }
  void null() noexcept;
  // Adds the newline and returns the line (empty when it overflowed).
  std::string_view finish() noexcept;

  bool overflow() const noexcept { return overflow_; }
  std::string_view text() const noexcept { return {buffer_.data(), size_}; }

 private:
  static constexpr int kMaxDepth = 16;
  void open(char bracket) noexcept;
  void close(char bracket) noexcept;
  void separator() noexcept;  // a comma before every element but the first
  void put(char c) noexcept;
  void put(std::string_view s) noexcept;

  std::vector<char> buffer_;
  size_t size_ = 0;
  bool overflow_ = false;
  int depth_ = 0;
  bool first_[kMaxDepth] = {};
  bool after_key_ = false;
};

}  // namespace handcap::platform
