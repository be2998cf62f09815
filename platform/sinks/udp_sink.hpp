// JSON lines over UDP: one datagram per frame to HOST:PORT. The socket is
// non-blocking and sends with MSG_DONTWAIT, so a slow or absent consumer never
// stalls the engine; datagrams that cannot be sent are counted and dropped.
// Nothing is allocated per frame: the caller formats into a JsonLine
// (json_line.hpp, a fixed buffer sized once) and send() hands its bytes to the kernel.
#pragma once

#include <cstddef>
#include <cstdint>
#include <string>
#include <string_view>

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

// Splits "HOST:PORT" / "[V6]:PORT" / "PORT" (host_port.hpp). Throws OutputError.
void parse_udp_target(const std::string& target, std::string& host, uint16_t& port);

}  // namespace handcap::platform
