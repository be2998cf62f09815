#include "platform/terminal/signals.hpp"

#include <atomic>
#include <csignal>

namespace handcap::platform {

namespace {
std::atomic<bool> g_stop{false};
static_assert(std::atomic<bool>::is_always_lock_free, "the signal handler needs a lock-free flag");

extern "C" void on_stop_signal(int) { g_stop.store(true, std::memory_order_relaxed); }
}  // namespace

void install_stop_signals() noexcept {
  struct sigaction sa {};
  sa.sa_handler = on_stop_signal;
  sigemptyset(&sa.sa_mask);
  sa.sa_flags = 0;  // no SA_RESTART: a blocking read returns EINTR and the loop checks the flag
  sigaction(SIGINT, &sa, nullptr);
  sigaction(SIGTERM, &sa, nullptr);
}

bool stop_signalled() noexcept { return g_stop.load(std::memory_order_relaxed); }
void clear_stop_signal() noexcept { g_stop.store(false, std::memory_order_relaxed); }

}  // namespace handcap::platform
