#include "platform/sinks/mqtt_sink.hpp"

#include <atomic>
#include <cerrno>
#include <chrono>
#include <condition_variable>
#include <cstring>
#include <mutex>
#include <thread>

#include <mosquitto.h>
#include <mqtt_protocol.h>

#include "platform/errors.hpp"
#include "platform/sinks/host_port.hpp"
#include "platform/thread/signal_mask.hpp"

namespace handcap::platform {

MqttTarget parse_mqtt_target(const std::string& text) {
  const std::string name = "mqtt " + text;
  // The host part ends at the first '/' after an optional [IPv6] literal.
  size_t from = 0;
  if (!text.empty() && text.front() == '[') {
    from = text.find(']');
    if (from == std::string::npos) throw OutputError(name + ": expected [IPV6][:PORT]/TOPIC");
  }
  const size_t slash = text.find('/', from);
  if (slash == std::string::npos) throw OutputError(name + ": expected HOST[:PORT]/TOPIC");
  MqttTarget target;
  const std::string address = text.substr(0, slash);
  if (address.empty()) {
    target.host = "127.0.0.1";
  } else {
    try {
      parse_host_port(address, "mqtt", 1883, target.host, target.port);
    } catch (const OutputError& e) {
      // "mqtt ADDRESS: why" named by the whole target.
      const std::string why = e.what();
      const size_t colon = why.find(": ", 5 + address.size());
      throw OutputError(name + (colon == std::string::npos ? ": " + why : why.substr(colon)));
    }
  }
  target.topic = text.substr(slash + 1);
  if (target.topic.empty()) throw OutputError(name + ": the topic is empty");
  if (target.topic.size() > 65535) throw OutputError(name + ": the topic is longer than 65535 bytes");
  if (target.topic.find_first_of("+#") != std::string::npos)
    throw OutputError(name + ": '+' and '#' are for subscriptions, not a topic to publish to");
  if (target.topic.find('\0') != std::string::npos) throw OutputError(name + ": the topic holds a NUL byte");
  if (mosquitto_validate_utf8(target.topic.data(), static_cast<int>(target.topic.size())) != MOSQ_ERR_SUCCESS)
    throw OutputError(name + ": the topic is not valid UTF-8");
  return target;
}

namespace {

void init_library_once() {
  static std::once_flag once;
  std::call_once(once, [] {
    mosquitto_lib_init();
  });
}

}  // namespace

// The counters are written by the network thread (callbacks) and the caller
// (publish, close); stats() reads them from either.
struct MqttSink::Impl {
  mosquitto* client = nullptr;
  MqttOptions options;
  MqttTarget target;

  std::atomic<bool> connected{false};
  std::atomic<int64_t> queued{0};  // published to the library, neither sent nor lost yet
  std::atomic<uint64_t> published{0}, sent{0}, dropped_offline{0}, dropped_full{0}, lost{0}, failed{0};
  std::atomic<uint64_t> connects{0}, disconnects{0};
  std::atomic<int> last_error{0};

  std::mutex mutex;  // guards nothing but the waits below
  std::condition_variable changed;

  void notify() {
    { std::lock_guard<std::mutex> lock(mutex); }
    changed.notify_all();
  }

  // Takes one message off `queued`; false when a disconnect or close already
  // counted every queued message lost (the message is not counted twice).
  bool take_queued() noexcept {
    int64_t now = queued.load();
    while (now > 0 && !queued.compare_exchange_weak(now, now - 1)) {
    }
    return now > 0;
  }

  static void on_connect(mosquitto*, void* self, int rc) {
    auto& impl = *static_cast<Impl*>(self);
    if (rc == 0) {
      impl.connected.store(true);
      impl.connects.fetch_add(1);
    } else {
      impl.last_error.store(MOSQ_ERR_CONN_REFUSED);
    }
    impl.notify();
  }

  static void on_disconnect(mosquitto*, void* self, int rc) {
    auto& impl = *static_cast<Impl*>(self);
    if (impl.connected.exchange(false)) impl.disconnects.fetch_add(1);
    if (rc != 0) impl.last_error.store(rc);
    // Under QoS 0 libmosquitto drops the packets it had not written; under
    // QoS 1 it keeps the unacknowledged messages and sends them again once
    // reconnected (the client's own queue, whatever the session).
    if (impl.options.qos == 0) impl.lost.fetch_add(static_cast<uint64_t>(impl.queued.exchange(0)));
    impl.notify();
  }

  static void on_publish(mosquitto*, void* self, int /*mid*/) {
    auto& impl = *static_cast<Impl*>(self);
    if (impl.take_queued()) impl.sent.fetch_add(1);
    impl.notify();
  }

  template <typename Done>
  void wait_for(int ms, Done done) {
    std::unique_lock<std::mutex> lock(mutex);
    changed.wait_for(lock, std::chrono::milliseconds(ms), done);
  }
};

MqttSink::MqttSink() = default;
MqttSink::~MqttSink() { close(0); }

void MqttSink::configure(const std::string& target_text, const MqttOptions& options) {
  close(0);
  const std::string name = "mqtt " + target_text;
  if (options.qos != 0 && options.qos != 1) throw OutputError(name + ": QoS must be 0 or 1");
  if (options.keepalive_s < 5 || options.keepalive_s > 3600)
    throw OutputError(name + ": keepalive must be 5-3600 s");
  if (options.max_queued < 1 || options.max_queued > 100000)
    throw OutputError(name + ": the queue bound must be 1-100000 messages");
  if (options.reconnect_min_s < 1 || options.reconnect_max_s < options.reconnect_min_s ||
      options.reconnect_max_s > 3600)
    throw OutputError(name + ": reconnect delays must satisfy 1 <= min <= max <= 3600 s");
  if (options.connect_wait_ms < 0 || options.connect_wait_ms > 60000)
    throw OutputError(name + ": the connect wait must be 0-60000 ms");

  init_library_once();
  auto impl = std::make_unique<Impl>();
  impl->options = options;
  impl->target = parse_mqtt_target(target_text);
  // Closed by the destructor from here on, whatever throws below.
  std::unique_ptr<mosquitto, void (*)(mosquitto*)> client(mosquitto_new(nullptr, true, impl.get()), mosquitto_destroy);
  if (!client) throw OutputError(name + ": cannot create a client: " + std::strerror(errno));
  mosquitto_connect_callback_set(client.get(), &Impl::on_connect);
  mosquitto_disconnect_callback_set(client.get(), &Impl::on_disconnect);
  mosquitto_publish_callback_set(client.get(), &Impl::on_publish);
  mosquitto_reconnect_delay_set(client.get(), static_cast<unsigned>(options.reconnect_min_s),
                                static_cast<unsigned>(options.reconnect_max_s), false);
  // The network thread writes the socket with write(): a broker that
  // vanishes must fail those writes with EPIPE, not kill the process with
  // SIGPIPE. The thread inherits the mask blocked around its creation.
  ScopedSigpipeBlock no_sigpipe;
  const int rc =
      mosquitto_connect_async(client.get(), impl->target.host.c_str(), impl->target.port, options.keepalive_s);
  if (rc == MOSQ_ERR_EAI || rc == MOSQ_ERR_INVAL || rc == MOSQ_ERR_NOMEM)
    throw OutputError(name + ": " + mosquitto_strerror(rc));
  if (rc != MOSQ_ERR_SUCCESS) impl->last_error.store(rc);  // refused or unreachable: the thread retries
  const int loop_rc = mosquitto_loop_start(client.get());
  if (loop_rc != MOSQ_ERR_SUCCESS)
    throw OutputError(name + ": cannot start the network thread: " + mosquitto_strerror(loop_rc));
  impl->client = client.release();
  impl_ = std::move(impl);
  closed_stats_ = {};
  peer_ = impl_->target.host + ":" + std::to_string(impl_->target.port) + "/" + impl_->target.topic;
  if (options.connect_wait_ms > 0)
    impl_->wait_for(options.connect_wait_ms, [this] { return impl_->connected.load(); });
}

bool MqttSink::publish(std::string_view payload) noexcept {
  if (!impl_) return false;
  Impl& impl = *impl_;
  impl.published.fetch_add(1);
  // QoS 0 has no queue across a reconnection; QoS 1 queues (up to
  // max_queued) and libmosquitto sends after reconnecting.
  if (impl.options.qos == 0 && !impl.connected.load()) {
    impl.dropped_offline.fetch_add(1);
    return false;
  }
  if (impl.queued.load() >= impl.options.max_queued) {
    impl.dropped_full.fetch_add(1);
    return false;
  }
  if (payload.size() > static_cast<size_t>(MQTT_MAX_PAYLOAD)) {
    impl.failed.fetch_add(1);
    impl.last_error.store(MOSQ_ERR_PAYLOAD_SIZE);
    return false;
  }
  // Counted before the call: the network thread may acknowledge the message
  // before mosquitto_publish() returns.
  impl.queued.fetch_add(1);
  const int rc = mosquitto_publish(impl.client, nullptr, impl.target.topic.c_str(), static_cast<int>(payload.size()),
                                   payload.data(), impl.options.qos, false);
  // QoS 1 without a connection: libmosquitto keeps the message in its queue
  // (sent once reconnected) and still answers MOSQ_ERR_NO_CONN.
  if (rc == MOSQ_ERR_SUCCESS || (rc == MOSQ_ERR_NO_CONN && impl.options.qos == 1)) return true;
  // Not taken: undo the count unless a disconnect already counted it lost.
  // MOSQ_ERR_NO_CONN: the connection dropped between the check and the call.
  if (impl.take_queued()) (rc == MOSQ_ERR_NO_CONN ? impl.dropped_offline : impl.failed).fetch_add(1);
  impl.last_error.store(rc);
  return false;
}

void MqttSink::close(int drain_ms) noexcept {
  if (!impl_) return;
  Impl& impl = *impl_;
  if (drain_ms > 0 && impl.connected.load())
    impl.wait_for(drain_ms, [&impl] { return impl.queued.load() <= 0 || !impl.connected.load(); });
  const bool was_connected = impl.connected.load();
  mosquitto_disconnect(impl.client);
  // The network thread runs whenever impl_ exists (configure). After a clean
  // DISCONNECT it ends by itself; a client still waiting to reconnect is
  // stopped in its sleep.
  mosquitto_loop_stop(impl.client, !was_connected);
  impl.connected.store(false);
  const int64_t left = impl.queued.exchange(0);
  if (left > 0) impl.lost.fetch_add(static_cast<uint64_t>(left));
  mosquitto_destroy(impl.client);
  impl.client = nullptr;
  // The counters stay readable (stats()) until the next configure().
  closed_stats_ = stats();
  impl_.reset();
}

bool MqttSink::is_open() const noexcept { return impl_ != nullptr; }

bool MqttSink::connected() const noexcept { return impl_ && impl_->connected.load(); }

MqttSinkStats MqttSink::stats() const noexcept {
  if (!impl_) return closed_stats_;
  const Impl& impl = *impl_;
  MqttSinkStats s;
  s.published = impl.published.load();
  s.sent = impl.sent.load();
  s.dropped_offline = impl.dropped_offline.load();
  s.dropped_full = impl.dropped_full.load();
  s.lost = impl.lost.load();
  s.failed = impl.failed.load();
  s.connects = impl.connects.load();
  s.disconnects = impl.disconnects.load();
  s.last_error = impl.last_error.load();
  return s;
}

}  // namespace handcap::platform
