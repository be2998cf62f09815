// UDP sink (JSON lines, one datagram per frame) on loopback, and the
// fixed-buffer JSON line formatter.
#include <gtest/gtest.h>

#include <cerrno>
#include <cmath>
#include <cstring>
#include <limits>
#include <string>

#include <arpa/inet.h>
#include <fcntl.h>
#include <netinet/in.h>
#include <sys/socket.h>
#include <unistd.h>

#include <nlohmann/json.hpp>

#include "platform/errors.hpp"
#include "platform/sinks/json_line.hpp"
#include "platform/sinks/udp_sink.hpp"
#include "tests/unit/test_platform_alloc.hpp"

using namespace handcap;
using namespace handcap::platform;

namespace {

// A UDP socket bound to a free loopback port (IPv4 or IPv6).
class Receiver {
 public:
  explicit Receiver(int family = AF_INET, int rcvbuf = 0) {
    fd_ = ::socket(family, SOCK_DGRAM | SOCK_CLOEXEC, 0);
    if (fd_ < 0) return;
    if (rcvbuf > 0) ::setsockopt(fd_, SOL_SOCKET, SO_RCVBUF, &rcvbuf, sizeof rcvbuf);
    timeval tv{2, 0};  // a lost datagram fails the test instead of hanging it
    ::setsockopt(fd_, SOL_SOCKET, SO_RCVTIMEO, &tv, sizeof tv);
    sockaddr_storage addr{};
    socklen_t len = 0;
    if (family == AF_INET) {
      auto* a = reinterpret_cast<sockaddr_in*>(&addr);
      a->sin_family = AF_INET;
      a->sin_addr.s_addr = htonl(INADDR_LOOPBACK);
      len = sizeof *a;
    } else {
      auto* a = reinterpret_cast<sockaddr_in6*>(&addr);
      a->sin6_family = AF_INET6;
      a->sin6_addr = in6addr_loopback;
      len = sizeof *a;
    }
    if (::bind(fd_, reinterpret_cast<sockaddr*>(&addr), len) != 0 ||
        ::getsockname(fd_, reinterpret_cast<sockaddr*>(&addr), &len) != 0) {
      ::close(fd_);
      fd_ = -1;
      return;
    }
    port_ = ntohs(family == AF_INET ? reinterpret_cast<sockaddr_in*>(&addr)->sin_port
                                    : reinterpret_cast<sockaddr_in6*>(&addr)->sin6_port);
  }
  ~Receiver() {
    if (fd_ >= 0) ::close(fd_);
  }
  bool ok() const { return fd_ >= 0; }
  int port() const { return port_; }
  std::string receive() {
    char buf[70000];
    const ssize_t n = ::recv(fd_, buf, sizeof buf, 0);
    return n < 0 ? std::string("(nothing: ") + std::strerror(errno) + ")" : std::string(buf, static_cast<size_t>(n));
  }

 private:
  int fd_ = -1;
  int port_ = 0;
};

std::string frame_line(JsonLine& line, long long frame) {
  line.clear();
  line.begin_object();
  line.key("frame");
  line.value(frame);
  line.key("tx");
  line.value(312.25 + static_cast<double>(frame));
  line.key("joints");
  line.begin_array();
  for (int j = 0; j < 3; ++j) line.value(0.5 * j + static_cast<double>(frame));
  line.end_array();
  line.key("status");
  line.value("ok");
  line.end_object();
  return std::string(line.finish());
}

}  // namespace

TEST(PlatformNet, UdpSinkDeliversOneDatagramPerLineOnLoopback) {
  Receiver rx;
  ASSERT_TRUE(rx.ok());
  UdpSink sink;
  sink.configure("127.0.0.1:" + std::to_string(rx.port()));
  EXPECT_EQ(sink.peer(), "127.0.0.1:" + std::to_string(rx.port()));
  JsonLine line;
  for (long long i = 0; i < 20; ++i) {
    const std::string text = frame_line(line, i);
    ASSERT_TRUE(sink.send(text)) << std::strerror(sink.stats().last_errno);
    const std::string got = rx.receive();
    EXPECT_EQ(got, text);
    const auto j = nlohmann::json::parse(got);
    EXPECT_EQ(j["frame"], i);
    EXPECT_EQ(j["joints"].size(), 3u);
  }
  EXPECT_EQ(sink.stats().sent, 20u);
  EXPECT_EQ(sink.stats().failed, 0u);
}

TEST(PlatformNet, PortAloneMeansLoopbackAndNamesAndIpv6Resolve) {
  Receiver rx;
  ASSERT_TRUE(rx.ok());
  for (const std::string& target : {std::to_string(rx.port()), "localhost:" + std::to_string(rx.port())}) {
    UdpSink sink;
    sink.configure(target);
    ASSERT_TRUE(sink.send("{\"x\":1}\n")) << target;
    EXPECT_EQ(rx.receive(), "{\"x\":1}\n") << target;
  }
  Receiver rx6(AF_INET6);
  if (!rx6.ok()) GTEST_SKIP() << "no IPv6 loopback here";
  UdpSink sink6;
  sink6.configure("[::1]:" + std::to_string(rx6.port()));
  EXPECT_EQ(sink6.peer(), "[::1]:" + std::to_string(rx6.port()));
  ASSERT_TRUE(sink6.send("v6\n"));
  EXPECT_EQ(rx6.receive(), "v6\n");
}

TEST(PlatformNet, SlowOrAbsentConsumerNeverBlocksAndFailuresAreCounted) {
  // A consumer that never reads, with a tiny receive buffer: the kernel drops
  // what does not fit; send() must return at once every time.
  Receiver slow(AF_INET, 2048);
  ASSERT_TRUE(slow.ok());
  UdpSink sink;
  sink.configure("127.0.0.1:" + std::to_string(slow.port()));
  EXPECT_NE(::fcntl(sink.fd(), F_GETFL) & O_NONBLOCK, 0) << "the socket must be non-blocking";
  const std::string payload(1200, 'x');
  constexpr int kSends = 5000;
  for (int i = 0; i < kSends; ++i) sink.send(payload);
  EXPECT_EQ(sink.stats().sent + sink.stats().failed, static_cast<uint64_t>(kSends));

  // Nobody listening at all: the port is closed, ICMP refusals come back as
  // ECONNREFUSED on later sends; they are counted, not thrown.
  int closed_port = 0;
  {
    Receiver gone;
    ASSERT_TRUE(gone.ok());
    closed_port = gone.port();
  }
  UdpSink orphan;
  orphan.configure("127.0.0.1:" + std::to_string(closed_port));
  for (int i = 0; i < 50; ++i) orphan.send("{}\n");
  EXPECT_EQ(orphan.stats().sent + orphan.stats().failed, 50u);
  EXPECT_GT(orphan.stats().failed, 0u);
  EXPECT_EQ(orphan.stats().last_errno, ECONNREFUSED);
}

TEST(PlatformNet, OversizedLinesAreNotSentAndTargetsAreValidated) {
  Receiver rx;
  ASSERT_TRUE(rx.ok());
  UdpSink sink;
  sink.configure("127.0.0.1:" + std::to_string(rx.port()));
  EXPECT_FALSE(sink.send(std::string(UdpSink::kMaxDatagram + 1, 'x')));
  EXPECT_EQ(sink.stats().oversized, 1u);
  EXPECT_TRUE(sink.send(std::string(60000, 'y')));
  EXPECT_EQ(rx.receive().size(), 60000u);

  for (const char* bad : {"127.0.0.1:0", "127.0.0.1:70000", "127.0.0.1:abc", "[::1", "::1:9000", ""}) {
    UdpSink s;
    try {
      s.configure(bad);
      ADD_FAILURE() << "accepted " << bad;
    } catch (const OutputError& e) {
      EXPECT_EQ(std::string(e.what()).rfind(std::string("udp ") + bad + ":", 0), 0u) << e.what();
    }
  }
  UdpSink closed;
  EXPECT_FALSE(closed.send("x"));
  EXPECT_EQ(closed.stats().failed, 1u);
}

TEST(PlatformNet, JsonLineFormatsValidJsonWithoutAllocating) {
  JsonLine line(512);
  const bool counting = test::allocation_counting_works();
  test::begin_counting_allocations();
  line.clear();
  line.begin_object();
  line.key("name");
  line.value("quote \" backslash \\ newline \n tab \t bell \x07");
  line.key("nan");
  line.value(std::numeric_limits<double>::quiet_NaN());
  line.key("inf");
  line.value(-std::numeric_limits<double>::infinity());
  line.key("pi");
  line.value(3.14159265358979, 4);
  line.key("big");
  line.value(-1234567890123LL);
  line.key("flags");
  line.begin_array();
  line.value(true);
  line.value(false);
  line.null();
  line.begin_object();
  line.end_object();
  line.end_array();
  line.end_object();
  const std::string_view text = line.finish();
  const long long allocations = test::end_counting_allocations();
  if (counting) {
    EXPECT_EQ(allocations, 0);
  }
  ASSERT_FALSE(line.overflow());
  ASSERT_EQ(text.back(), '\n');
  const auto j = nlohmann::json::parse(text);
  EXPECT_EQ(j["name"], "quote \" backslash \\ newline \n tab \t bell \x07");
  EXPECT_TRUE(j["nan"].is_null());
  EXPECT_TRUE(j["inf"].is_null());
  EXPECT_DOUBLE_EQ(j["pi"].get<double>(), 3.142);
  EXPECT_EQ(j["big"], -1234567890123LL);
  EXPECT_EQ(j["flags"].dump(), "[true,false,null,{}]");

  JsonLine tiny(16);
  tiny.begin_object();
  tiny.key("a long key that does not fit");
  tiny.value(1);
  tiny.end_object();
  EXPECT_TRUE(tiny.overflow());
  EXPECT_TRUE(tiny.finish().empty()) << "an overflowed line must not be sent";
  tiny.clear();
  tiny.begin_object();
  tiny.end_object();
  EXPECT_EQ(tiny.finish(), "{}\n");
}
