// The MQTT sink (platform/sinks/mqtt_sink.hpp) without a broker: targets,
// options, and the accounting of messages a broker never got. With a broker
// (Debian's mosquitto): tests/mqtt/check_mqtt.sh.
#include <gtest/gtest.h>

#include <string>

#include <netinet/in.h>
#include <sys/socket.h>
#include <unistd.h>

#include "platform/errors.hpp"
#include "platform/sinks/mqtt_sink.hpp"

using namespace handcap;
using namespace handcap::platform;

namespace {

// A loopback TCP port nobody listens on (bound, then released).
uint16_t closed_port() {
  const int fd = ::socket(AF_INET, SOCK_STREAM, 0);
  sockaddr_in a{};
  a.sin_family = AF_INET;
  a.sin_addr.s_addr = htonl(INADDR_LOOPBACK);
  EXPECT_EQ(::bind(fd, reinterpret_cast<sockaddr*>(&a), sizeof a), 0);
  socklen_t len = sizeof a;
  EXPECT_EQ(::getsockname(fd, reinterpret_cast<sockaddr*>(&a), &len), 0);
  ::close(fd);
  return ntohs(a.sin_port);
}

}  // namespace

TEST(PlatformMqtt, TargetsNameHostPortAndTopic) {
  struct Case {
    const char* text;
    const char* host;
    uint16_t port;
    const char* topic;
  };
  for (const Case& c : {Case{"broker.local:1884/fleet/hand/7", "broker.local", 1884, "fleet/hand/7"},
                        Case{"10.0.0.2/handcap", "10.0.0.2", 1883, "handcap"},
                        Case{"/handcap", "127.0.0.1", 1883, "handcap"},
                        Case{"[::1]:1900/a/b", "::1", 1900, "a/b"}, Case{"[fe80::1]/x", "fe80::1", 1883, "x"}}) {
    const MqttTarget t = parse_mqtt_target(c.text);
    EXPECT_EQ(t.host, c.host) << c.text;
    EXPECT_EQ(t.port, c.port) << c.text;
    EXPECT_EQ(t.topic, c.topic) << c.text;
  }
}

TEST(PlatformMqtt, BadTargetsAreRefusedNamingTheText) {
  for (const char* bad : {"broker", "broker/", "broker:0/t", "broker:70000/t", "broker:x/t", "broker/a/+",
                          "broker/#", "[::1/t", "::1/t", "[::1]x/t"}) {
    try {
      parse_mqtt_target(bad);
      ADD_FAILURE() << bad << " was accepted";
    } catch (const OutputError& e) {
      EXPECT_NE(std::string(e.what()).find(std::string("mqtt ") + bad), std::string::npos) << e.what();
    }
  }
  EXPECT_THROW(parse_mqtt_target(std::string("broker/a\xff")), OutputError);
}

TEST(PlatformMqtt, OptionsOutOfRangeAreRefused) {
  const std::string target = "127.0.0.1:" + std::to_string(closed_port()) + "/t";
  auto refused = [&](MqttOptions o) {
    MqttSink sink;
    EXPECT_THROW(sink.configure(target, o), OutputError);
    EXPECT_FALSE(sink.is_open());
  };
  MqttOptions o;
  o.qos = 2;
  refused(o);
  o = {};
  o.max_queued = 0;
  refused(o);
  o = {};
  o.reconnect_min_s = 5;
  o.reconnect_max_s = 2;
  refused(o);
  o = {};
  o.keepalive_s = 1;
  refused(o);
}

TEST(PlatformMqtt, AnAbsentBrokerCostsMessagesNotTheRun) {
  MqttOptions o;
  o.connect_wait_ms = 100;
  MqttSink sink;
  ASSERT_NO_THROW(sink.configure("127.0.0.1:" + std::to_string(closed_port()) + "/t", o));
  EXPECT_TRUE(sink.is_open());
  EXPECT_FALSE(sink.connected());
  for (int i = 0; i < 5; ++i) EXPECT_FALSE(sink.publish("{\"frame\":1}"));
  MqttSinkStats s = sink.stats();
  EXPECT_EQ(s.published, 5u);
  EXPECT_EQ(s.dropped_offline, 5u);
  EXPECT_EQ(s.sent, 0u);
  EXPECT_EQ(s.connects, 0u);
  sink.close(0);
  EXPECT_FALSE(sink.is_open());
  s = sink.stats();  // kept after close
  EXPECT_EQ(s.published, 5u);
  EXPECT_EQ(s.not_sent(), 5u);
  EXPECT_FALSE(sink.publish("x"));
}

TEST(PlatformMqtt, QosOneQueuesUpToItsBoundAndCountsTheRestLostAtClose) {
  MqttOptions o;
  o.qos = 1;
  o.max_queued = 8;
  o.connect_wait_ms = 0;
  MqttSink sink;
  sink.configure("127.0.0.1:" + std::to_string(closed_port()) + "/t", o);
  int taken = 0;
  for (int i = 0; i < 11; ++i) taken += sink.publish("{\"frame\":2}") ? 1 : 0;
  EXPECT_EQ(taken, 8);
  EXPECT_EQ(sink.stats().dropped_full, 3u);
  EXPECT_EQ(sink.stats().dropped_offline, 0u);
  sink.close(0);
  const MqttSinkStats s = sink.stats();
  EXPECT_EQ(s.lost, 8u);
  EXPECT_EQ(s.sent, 0u);
  EXPECT_EQ(s.published, s.sent + s.not_sent());
}
