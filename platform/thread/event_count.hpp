// EventCount: lets one or more threads sleep until a condition on other
// atomics becomes true, without a mutex on the notifying side and without
// burning a core (the machine has 2 cores and up to 6 pipeline threads, so an
// idle stage must sleep in the kernel, not spin).
//
// Protocol (the Dekker pattern; all the accesses involved are seq_cst, so the
// single total order of seq_cst operations forbids a lost wake-up):
//   notifier:  publish the change with a seq_cst store or RMW, then notify_all().
//   waiter:    await(ready), where ready() reads the condition with seq_cst loads.
//
// State: one 32-bit word, bit 0 = "someone may be sleeping", bits 1.. = epoch.
// A waiter sets bit 0, re-checks its condition, then sleeps until the word
// changes (C++20 std::atomic<uint32_t>::wait: a futex on Linux after a short
// bounded spin inside libstdc++). notify_all() costs one load while bit 0 is
// clear; otherwise the first notifier clears it and bumps the epoch in one
// CAS and makes the wake-up system call, and the notifiers after it (until
// someone waits again) are back to one load. So a producer pushing a burst
// into a ring whose consumer is waking up pays one system call, not one per
// element.
//
// Nothing here allocates. await() blocks; notify_all() never blocks.
#pragma once

#include <atomic>
#include <cstdint>

namespace handcap::platform {

class EventCount {
 public:
  EventCount() = default;
  EventCount(const EventCount&) = delete;
  EventCount& operator=(const EventCount&) = delete;

  // Blocks until ready() returns true. ready() must read every atomic it
  // depends on with memory_order_seq_cst and must be cheap: it is called
  // before and after registering as a waiter and after every wake-up.
  template <typename Ready>
  void await(Ready&& ready) noexcept {
    while (!ready()) {
      const uint32_t key = prepare_wait();
      if (ready()) return;  // cancel: leaving bit 0 set costs at most one spare wake-up
      commit_wait(key);
    }
  }

  // Wakes every thread blocked in await() so it re-evaluates its condition.
  // Call after the seq_cst store that may have made a condition true.
  // Never blocks, never allocates.
  void notify_all() noexcept {
    uint32_t state = state_.load(std::memory_order_seq_cst);
    if ((state & kWaiterBit) == 0) return;
    // Clear the waiter bit and advance the epoch. If the CAS fails, another
    // notifier did exactly that (waiters only ever set the bit, which is
    // already set), and it makes the wake-up call.
    if (state_.compare_exchange_strong(state, (state | kWaiterBit) + 1, std::memory_order_seq_cst))
      state_.notify_all();
  }

  // Low-level halves of await(): prepare_wait() registers and returns the key
  // to pass to commit_wait(), which sleeps until a notify_all() after the
  // registration. Between the two, re-check the condition.
  uint32_t prepare_wait() noexcept { return state_.fetch_or(kWaiterBit, std::memory_order_seq_cst) | kWaiterBit; }
  void commit_wait(uint32_t key) noexcept { state_.wait(key, std::memory_order_seq_cst); }

 private:
  static constexpr uint32_t kWaiterBit = 1;
  std::atomic<uint32_t> state_{0};
};

}  // namespace handcap::platform
