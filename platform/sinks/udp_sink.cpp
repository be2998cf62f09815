#include "platform/sinks/udp_sink.hpp"

#include <cerrno>
#include <cstring>

#include <fcntl.h>
#include <netdb.h>
#include <netinet/in.h>
#include <sys/socket.h>
#include <unistd.h>

#include "platform/errors.hpp"
#include "platform/sinks/host_port.hpp"

namespace handcap::platform {

void parse_udp_target(const std::string& target, std::string& host, uint16_t& port) {
  parse_host_port(target, "udp", 0, host, port);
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

}  // namespace handcap::platform
