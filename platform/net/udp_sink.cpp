#include "platform/net/udp_sink.hpp"

#include <cerrno>
#include <charconv>
#include <cmath>
#include <cstdio>
#include <cstring>

#include <fcntl.h>
#include <netdb.h>
#include <netinet/in.h>
#include <sys/socket.h>
#include <unistd.h>

#include "platform/errors.hpp"

namespace handcap::platform {

void parse_udp_target(const std::string& target, std::string& host, uint16_t& port) {
  std::string port_text;
  if (!target.empty() && target.front() == '[') {
    const size_t close = target.find(']');
    if (close == std::string::npos || close + 1 >= target.size() || target[close + 1] != ':')
      throw OutputError("udp " + target + ": expected [IPV6]:PORT");
    host = target.substr(1, close - 1);
    port_text = target.substr(close + 2);
  } else if (const size_t colon = target.rfind(':'); colon != std::string::npos) {
    host = target.substr(0, colon);
    port_text = target.substr(colon + 1);
    if (host.find(':') != std::string::npos) throw OutputError("udp " + target + ": write IPv6 hosts as [ADDR]:PORT");
  } else {
    host.clear();
    port_text = target;
  }
  if (host.empty()) host = "127.0.0.1";
  unsigned value = 0;
  const auto [end, ec] = std::from_chars(port_text.data(), port_text.data() + port_text.size(), value);
  if (port_text.empty() || ec != std::errc() || end != port_text.data() + port_text.size() || value == 0 ||
      value > 65535)
    throw OutputError("udp " + target + ": port must be 1-65535");
  port = static_cast<uint16_t>(value);
}

void UdpSink::configure(const std::string& target) {
  close();
  std::string host;
  uint16_t port = 0;
  parse_udp_target(target, host, port);
  addrinfo hints{};
  hints.ai_family = AF_UNSPEC;
  hints.ai_socktype = SOCK_DGRAM;
  hints.ai_protocol = IPPROTO_UDP;
  addrinfo* found = nullptr;
  const std::string service = std::to_string(port);
  const int rc = ::getaddrinfo(host.c_str(), service.c_str(), &hints, &found);
  if (rc != 0) throw OutputError("udp " + target + ": cannot resolve " + host + ": " + ::gai_strerror(rc));
  std::string last_error = "no address";
  for (addrinfo* a = found; a != nullptr; a = a->ai_next) {
    const int fd = ::socket(a->ai_family, a->ai_socktype | SOCK_NONBLOCK | SOCK_CLOEXEC, a->ai_protocol);
    if (fd < 0) {
      last_error = std::strerror(errno);
      continue;
    }
    if (::connect(fd, a->ai_addr, a->ai_addrlen) != 0) {
      last_error = std::strerror(errno);
      ::close(fd);
      continue;
    }
    fd_ = fd;
    char name[NI_MAXHOST] = "";
    ::getnameinfo(a->ai_addr, a->ai_addrlen, name, sizeof name, nullptr, 0, NI_NUMERICHOST);
    peer_ = a->ai_family == AF_INET6 ? "[" + std::string(name) + "]:" + service : std::string(name) + ":" + service;
    break;
  }
  ::freeaddrinfo(found);
  if (fd_ < 0) throw OutputError("udp " + target + ": cannot open a socket: " + last_error);
  stats_ = UdpSinkStats{};
}

bool UdpSink::send(std::string_view datagram) noexcept {
  if (fd_ < 0) {
    ++stats_.failed;
    stats_.last_errno = EBADF;
    return false;
  }
  if (datagram.size() > kMaxDatagram) {
    ++stats_.oversized;
    return false;
  }
  // MSG_DONTWAIT on top of O_NONBLOCK; MSG_NOSIGNAL for symmetry with streams.
  const ssize_t n = ::send(fd_, datagram.data(), datagram.size(), MSG_DONTWAIT | MSG_NOSIGNAL);
  if (n < 0 || static_cast<size_t>(n) != datagram.size()) {
    ++stats_.failed;
    stats_.last_errno = n < 0 ? errno : EMSGSIZE;
    return false;
  }
  ++stats_.sent;
  return true;
}

void UdpSink::close() noexcept {
  if (fd_ >= 0) ::close(fd_);
  fd_ = -1;
}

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
