#include "platform/sinks/host_port.hpp"

#include <charconv>

#include "platform/errors.hpp"

namespace handcap::platform {

void parse_host_port(const std::string& text, const char* what, uint16_t default_port, std::string& host,
                     uint16_t& port) {
  const std::string name = std::string(what) + " " + text;
  std::string port_text;
  bool has_port = true;
  if (!text.empty() && text.front() == '[') {
    const size_t close = text.find(']');
    if (close == std::string::npos) throw OutputError(name + ": expected [IPV6]:PORT");
    host = text.substr(1, close - 1);
    if (close + 1 == text.size() && default_port != 0) {
      has_port = false;
    } else if (close + 1 >= text.size() || text[close + 1] != ':') {
      throw OutputError(name + ": expected [IPV6]:PORT");
    } else {
      port_text = text.substr(close + 2);
    }
  } else if (const size_t colon = text.rfind(':'); colon != std::string::npos) {
    host = text.substr(0, colon);
    port_text = text.substr(colon + 1);
    if (host.find(':') != std::string::npos) throw OutputError(name + ": write IPv6 hosts as [ADDR]:PORT");
  } else if (default_port != 0 && !text.empty() && text.find_first_not_of("0123456789") != std::string::npos) {
    host = text;  // a name or IPv4 address without a port
    has_port = false;
  } else {
    host.clear();
    port_text = text;
  }
  if (host.empty()) host = "127.0.0.1";
  if (!has_port) {
    port = default_port;
    return;
  }
  unsigned value = 0;
  const auto [end, ec] = std::from_chars(port_text.data(), port_text.data() + port_text.size(), value);
  if (port_text.empty() || ec != std::errc() || end != port_text.data() + port_text.size() || value == 0 ||
      value > 65535)
    throw OutputError(name + ": port must be 1-65535");
  port = static_cast<uint16_t>(value);
}

}  // namespace handcap::platform
