// Network addresses as the sinks' options write them.
#pragma once

#include <cstdint>
#include <string>

namespace handcap::platform {

// Splits "HOST:PORT", "[IPV6]:PORT", "PORT" (host 127.0.0.1) or, when
// `default_port` is not 0, "HOST" alone. HOST is not resolved here. Throws
// OutputError starting with `what` and the text ("udp x:0: port must be
// 1-65535").
void parse_host_port(const std::string& text, const char* what, uint16_t default_port, std::string& host,
                     uint16_t& port);

}  // namespace handcap::platform
