// Per-frame results to an MQTT broker (a fleet's collection point), through
// libmosquitto (Debian libmosquitto-dev, MQTT 3.1.1).
//
// Threads and blocking: configure() starts libmosquitto's network thread, the
// only thread the sink owns, for the whole run. publish() never waits on the
// network: it hands the message to that thread's queue, or drops it and
// counts why. Losing the broker costs messages, never the run: the network
// thread reconnects by itself (MqttOptions::reconnect_min_s .. max_s, the
// delay growing while the broker stays away), and publish() drops (QoS 0) or
// queues (QoS 1) what arrives meanwhile.
//
// Accounting: every publish() ends in exactly one of stats()'s counters once
// close() has returned: sent (QoS 0: written to the socket; QoS 1:
// acknowledged by the broker), dropped_offline (QoS 0 while not connected;
// QoS 1 queues while offline and sends after reconnecting),
// dropped_full (more than max_queued waiting), lost (queued when the
// connection dropped, or still waiting at close), failed (refused by the
// library). Under QoS 0 a message written to a socket whose broker has just
// died is counted sent and yet lost: only QoS 1 knows.
//
// Memory: the queue is bounded by max_queued messages; libmosquitto
// allocates each queued packet (one malloc per message, on the output side of
// the pipeline, after tracking).
#pragma once

#include <cstdint>
#include <memory>
#include <string>
#include <string_view>

namespace handcap::platform {

struct MqttTarget {
  std::string host;
  uint16_t port = 1883;
  std::string topic;
};

// "HOST[:PORT]/TOPIC" or "[IPV6][:PORT]/TOPIC" (port 1883 by default; host
// 127.0.0.1 when empty, "/TOPIC"); the topic is the rest after the first '/',
// a publish topic (no '+' or '#', at most 65535 bytes of UTF-8). Throws
// OutputError naming the text.
MqttTarget parse_mqtt_target(const std::string& text);

struct MqttOptions {
  int qos = 0;              // 0 or 1
  int keepalive_s = 10;     // a silent broker is declared gone after 1.5x this
  int max_queued = 64;      // messages waiting for the network thread, at most
  int reconnect_min_s = 1;  // first retry delay; one more each failed retry, up to max
  int reconnect_max_s = 3;
  // configure() waits this long for the first connection, so that a run
  // started beside a running broker loses none of its first frames; 0: no
  // wait. A broker not reached by then is retried in the background.
  int connect_wait_ms = 2000;
};

struct MqttSinkStats {
  uint64_t published = 0;        // publish() calls
  uint64_t sent = 0;
  uint64_t dropped_offline = 0;
  uint64_t dropped_full = 0;
  uint64_t lost = 0;
  uint64_t failed = 0;
  uint64_t connects = 0;         // connections accepted by the broker (CONNACK 0)
  uint64_t disconnects = 0;      // connections lost or closed
  int last_error = 0;            // the last libmosquitto error code (mosquitto_strerror)
  uint64_t not_sent() const noexcept { return dropped_offline + dropped_full + lost + failed; }
};

class MqttSink {
 public:
  MqttSink();
  ~MqttSink();
  MqttSink(const MqttSink&) = delete;
  MqttSink& operator=(const MqttSink&) = delete;

  // Parses `target` (parse_mqtt_target), starts connecting and the network
  // thread. Throws OutputError for a bad target or options, a host that does
  // not resolve, or libmosquitto failing to start; an unreachable broker is
  // not an error (connected() tells, the thread retries).
  void configure(const std::string& target, const MqttOptions& options = {});
  // Queues one message (the payload is copied). False when it was dropped
  // (counted). Thread-safe against the network thread; one caller at a time.
  bool publish(std::string_view payload) noexcept;
  // Waits up to `drain_ms` for the queue to empty, disconnects and stops the
  // network thread. What is still queued is counted lost. Idempotent.
  void close(int drain_ms = 1000) noexcept;

  bool is_open() const noexcept;
  bool connected() const noexcept;
  // "HOST:PORT/TOPIC" as configured.
  const std::string& peer() const noexcept { return peer_; }
  // A snapshot (the counters move on the network thread).
  MqttSinkStats stats() const noexcept;

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
  std::string peer_;
  MqttSinkStats closed_stats_;  // stats() after close()
};

}  // namespace handcap::platform
