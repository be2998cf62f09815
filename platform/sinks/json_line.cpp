#include "platform/sinks/json_line.hpp"

#include <charconv>
#include <cmath>
#include <cstdio>
#include <cstring>

namespace handcap::platform {

void JsonLine::clear() noexcept {
  size_ = 0;
  overflow_ = false;
  depth_ = 0;
  after_key_ = false;
}

void JsonLine::put(char c) noexcept {
  if (size_ < buffer_.size()) {
    buffer_[size_++] = c;
  } else {
    overflow_ = true;
  }
}

void JsonLine::put(std::string_view s) noexcept {
  if (s.size() > buffer_.size() - size_) {
    overflow_ = true;
    return;
  }
  std::memcpy(buffer_.data() + size_, s.data(), s.size());
  size_ += s.size();
}

void JsonLine::separator() noexcept {
  if (after_key_) {
    after_key_ = false;
    return;
  }
  if (depth_ > 0) {
    if (!first_[depth_ - 1]) put(',');
    first_[depth_ - 1] = false;
  }
}

void JsonLine::open(char bracket) noexcept {
  separator();
  put(bracket);
  if (depth_ >= kMaxDepth) {
    overflow_ = true;
    return;
  }
  first_[depth_++] = true;
}

void JsonLine::close(char bracket) noexcept {
  if (depth_ > 0) --depth_;
  put(bracket);
}

void JsonLine::key(std::string_view name) noexcept {
  value(name);
  put(':');
  after_key_ = true;
}

void JsonLine::value(double v, int precision) noexcept {
  separator();
  if (!std::isfinite(v)) {
    put("null");
    return;
  }
  char text[40];
  const auto [end, ec] = std::to_chars(text, text + sizeof text, v, std::chars_format::general,
                                       precision < 1 ? 1 : (precision > 17 ? 17 : precision));
  if (ec != std::errc()) {
    overflow_ = true;
    return;
  }
  put(std::string_view(text, static_cast<size_t>(end - text)));
}

void JsonLine::value(long long v) noexcept {
  separator();
  char text[24];
  const auto [end, ec] = std::to_chars(text, text + sizeof text, v);
  (void)ec;
  put(std::string_view(text, static_cast<size_t>(end - text)));
}

void JsonLine::value(bool v) noexcept {
  separator();
  put(v ? "true" : "false");
}

void JsonLine::null() noexcept {
  separator();
  put("null");
}

void JsonLine::value(std::string_view s) noexcept {
  separator();
  put('"');
  for (const char ch : s) {
    const auto c = static_cast<unsigned char>(ch);
    switch (c) {
      case '"': put("\\\""); break;
      case '\\': put("\\\\"); break;
      case '\n': put("\\n"); break;
      case '\r': put("\\r"); break;
      case '\t': put("\\t"); break;
      default:
        if (c < 0x20) {
          char esc[8];
          std::snprintf(esc, sizeof esc, "\\u%04x", c);
          put(esc);
        } else {
          put(ch);
        }
    }
  }
  put('"');
}

std::string_view JsonLine::finish() noexcept {
  put('\n');
  return overflow_ ? std::string_view() : text();
}

}  // namespace handcap::platform
