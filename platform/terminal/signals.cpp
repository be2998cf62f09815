#include "platform/terminal/signals.hpp"

#include <atomic>
#include <csignal>
#include <cstring>
#include <mutex>

#include <unistd.h>

namespace handcap::platform {

namespace {
std::atomic<int> g_signals{0};
static_assert(std::atomic<int>::is_always_lock_free, "the signal handler needs a lock-free counter");

// A slot is published by storing its `used` flag after the path (release) and
// withdrawn by clearing the flag before the path is reused; the handler reads
// only slots whose flag it sees set.
struct CleanupSlot {
  std::atomic<bool> used{false};
  char path[kMaxCleanupPathBytes] = {};
};
CleanupSlot g_cleanup[kMaxCleanupPaths];
std::mutex g_cleanup_mutex;

extern "C" void on_stop_signal(int) {
  if (g_signals.fetch_add(1, std::memory_order_relaxed) == 0) return;
  // Second signal: unlink and _exit are async-signal-safe.
  for (CleanupSlot& slot : g_cleanup)
    if (slot.used.load(std::memory_order_acquire)) ::unlink(slot.path);
  ::_exit(130);
}
}  // namespace

void install_stop_signals() noexcept {
  struct sigaction sa {};
  sa.sa_handler = on_stop_signal;
  sigemptyset(&sa.sa_mask);
  sa.sa_flags = 0;  // no SA_RESTART: a blocking read returns EINTR and the loop checks the flag
  sigaction(SIGINT, &sa, nullptr);
  sigaction(SIGTERM, &sa, nullptr);
  sigaction(SIGHUP, &sa, nullptr);
}

bool stop_signalled() noexcept { return g_signals.load(std::memory_order_relaxed) > 0; }
void clear_stop_signal() noexcept { g_signals.store(0, std::memory_order_relaxed); }

bool register_cleanup_path(const char* path) noexcept {
  const size_t n = std::strlen(path);
  if (n >= static_cast<size_t>(kMaxCleanupPathBytes)) return false;
  const std::lock_guard<std::mutex> lock(g_cleanup_mutex);
  for (CleanupSlot& slot : g_cleanup) {
    if (slot.used.load(std::memory_order_relaxed)) continue;
    std::memcpy(slot.path, path, n + 1);
    slot.used.store(true, std::memory_order_release);
    return true;
  }
  return false;
}

void unregister_cleanup_path(const char* path) noexcept {
  const std::lock_guard<std::mutex> lock(g_cleanup_mutex);
  for (CleanupSlot& slot : g_cleanup)
    if (slot.used.load(std::memory_order_relaxed) && std::strcmp(slot.path, path) == 0) {
      slot.used.store(false, std::memory_order_release);
      return;
    }
}

}  // namespace handcap::platform
