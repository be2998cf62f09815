// JSON lines over UDP: one datagram per frame to HOST:PORT. The socket is
// non-blocking and sends with MSG_DONTWAIT, so a slow or absent consumer never
// stalls the engine; datagrams that cannot be sent are counted and dropped.
// Nothing is allocated per frame: the caller formats into a JsonLine (a fixed
// buffer sized once) and send() hands its bytes to the kernel.
#pragma once

#include <cstddef>
#include <cstdint>
#include <string>
#include <string_view>
#include <vector>

namespace handcap::platform {

struct UdpSinkStats {
  uint64_t sent = 0;       // datagrams the kernel accepted
  uint64_t failed = 0;     // send errors (EAGAIN: buffer full; ECONNREFUSED: nobody listening; ...)
  uint64_t oversized = 0;  // lines longer than a datagram can carry, not sent
  int last_errno = 0;
};

class UdpSink {
 public:
  static constexpr size_t kMaxDatagram = 65507;  // IPv4 UDP payload limit

  UdpSink() = default;
  ~UdpSink() { close(); }
  UdpSink(const UdpSink&) = delete;
  UdpSink& operator=(const UdpSink&) = delete;

  // `target`: "HOST:PORT", "[IPV6]:PORT", or "PORT" alone (loopback 127.0.0.1).
  // HOST may be a name (resolved once, here). Opens a non-blocking UDP socket
  // connected to the target. Throws OutputError naming the target.
  void configure(const std::string& target);

  // Sends one datagram. Returns false (and counts it) when it was not sent.
  bool send(std::string_view datagram) noexcept;
  void close() noexcept;

  bool is_open() const noexcept { return fd_ >= 0; }
  int fd() const noexcept { return fd_; }
  const std::string& peer() const noexcept { return peer_; }  // "127.0.0.1:9000"
  const UdpSinkStats& stats() const noexcept { return stats_; }

 private:
  int fd_ = -1;
  std::string peer_;
  UdpSinkStats stats_;
};

// Splits "HOST:PORT" / "[V6]:PORT" / "PORT". Throws OutputError.
void parse_udp_target(const std::string& target, std::string& host, uint16_t& port);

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
