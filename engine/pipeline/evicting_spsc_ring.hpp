// EvictingSpscRing<T>: a single-producer single-consumer ring whose PRODUCER
// may also retire the oldest element (the live policy: a camera that outruns
// the pipeline drops the oldest waiting frame, never the newest).
//
// Same layout and wake-up protocol as SpscRing (spsc_ring.hpp), except that
// the head index is advanced by compare-and-swap, because two threads retire
// elements: the consumer (pop) and the producer (evict). The counters are
// monotonic 64-bit values, so a CAS can never succeed on a recycled index
// (no ABA). The slots are std::atomic<T> (T small and trivially copyable, e.g.
// the pipeline's 8-byte Message): a consumer whose CAS is about to lose may
// read a slot the producer is rewriting, which is harmless for an atomic and
// would be a data race for a plain T.
//
// Thread roles as for SpscRing: one producer (try_push, push_wait,
// push_evicting, try_evict_oldest), one consumer (try_pop, pop_wait).
#pragma once

#include <atomic>
#include <cstddef>
#include <cstdint>
#include <memory>
#include <stdexcept>
#include <type_traits>

#include "engine/pipeline/ring_common.hpp"
#include "platform/thread/event_count.hpp"

namespace handcap::pipeline {

template <typename T>
class EvictingSpscRing {
  static_assert(std::is_trivially_copyable_v<T>, "elements are stored in std::atomic<T>");
  static_assert(std::atomic<T>::is_always_lock_free, "elements must fit a lock-free atomic (<= 8 bytes)");

 public:
  EvictingSpscRing() = default;
  explicit EvictingSpscRing(std::size_t capacity) { configure(capacity); }
  EvictingSpscRing(const EvictingSpscRing&) = delete;
  EvictingSpscRing& operator=(const EvictingSpscRing&) = delete;

  // Allocates the slots (capacity >= 1) and empties the ring. Allocates, may throw.
  void configure(std::size_t capacity) {
    if (capacity == 0) throw std::invalid_argument("EvictingSpscRing: capacity must be at least 1");
    const std::size_t slots = round_up_pow2(capacity);
    slots_ = std::make_unique<std::atomic<T>[]>(slots);
    mask_ = slots - 1;
    capacity_ = capacity;
    reset();
  }

  // Empties the ring, clears the stop flag. Only while no other thread uses it.
  void reset() noexcept {
    producer_.tail.store(0, std::memory_order_relaxed);
    producer_.cached_head = 0;
    consumer_.head.store(0, std::memory_order_relaxed);
    consumer_.cached_tail = 0;
    stop_.store(false, std::memory_order_seq_cst);
  }

  // See SpscRing::bind_data_event. Configure time only.
  void bind_data_event(platform::EventCount& event) noexcept { data_event_ = &event; }

  std::size_t capacity() const noexcept { return capacity_; }

  // Producer. Never blocks, never allocates.
  bool try_push(const T& value) noexcept {
    const uint64_t tail = producer_.tail.load(std::memory_order_relaxed);
    if (tail - producer_.cached_head >= capacity_) {
      // cached_head may also be stale because this producer evicted: reload.
      producer_.cached_head = consumer_.head.load(std::memory_order_acquire);
      if (tail - producer_.cached_head >= capacity_) return false;
    }
    slots_[tail & mask_].store(value, std::memory_order_relaxed);
    producer_.tail.store(tail + 1, std::memory_order_seq_cst);  // publishes the slot (release) + wake-up protocol
    data_event_->notify_all();
    return true;
  }

  // Producer. Pushes `value`; if the ring is full, first retires the oldest
  // element into `evicted` and returns true (false: nothing was evicted).
  // Never blocks, never allocates; always pushes.
  bool push_evicting(const T& value, T& evicted) noexcept {
    if (try_push(value)) return false;
    const bool did_evict = try_evict_oldest(evicted);
    // Either we evicted or the consumer popped concurrently: there is room
    // now, and only this thread pushes.
    [[maybe_unused]] const bool pushed = try_push(value);
    return did_evict;
  }

  // Producer. Retires the oldest element into `evicted` (the consumer never
  // sees it). False if the ring was empty or the consumer took that element
  // first. Never blocks, never allocates.
  bool try_evict_oldest(T& evicted) noexcept {
    const uint64_t tail = producer_.tail.load(std::memory_order_relaxed);
    uint64_t head = consumer_.head.load(std::memory_order_acquire);
    if (head == tail) return false;
    const T value = slots_[head & mask_].load(std::memory_order_relaxed);  // written by this thread
    if (!consumer_.head.compare_exchange_strong(head, head + 1, std::memory_order_seq_cst,
                                                std::memory_order_acquire))
      return false;  // the consumer popped it
    evicted = value;
    space_event_.notify_all();
    return true;
  }

  // Producer. Blocks (sleeping) while full; kStopped after request_stop().
  WaitStatus push_wait(const T& value) noexcept {
    for (;;) {
      if (try_push(value)) return WaitStatus::kOk;
      if (stop_requested()) return WaitStatus::kStopped;
      space_event_.await([&] { return stop_requested() || size() < capacity_; });
    }
  }

  // Consumer. Never blocks, never allocates.
  bool try_pop(T& out) noexcept {
    uint64_t head = consumer_.head.load(std::memory_order_acquire);
    for (;;) {
      if (head >= consumer_.cached_tail) {
        consumer_.cached_tail = producer_.tail.load(std::memory_order_acquire);
        if (head >= consumer_.cached_tail) return false;
      }
      // May be stale if the producer evicted `head` meanwhile; then the CAS fails.
      const T value = slots_[head & mask_].load(std::memory_order_relaxed);
      if (consumer_.head.compare_exchange_weak(head, head + 1, std::memory_order_seq_cst,
                                               std::memory_order_acquire)) {
        out = value;
        space_event_.notify_all();
        return true;
      }
      // `head` now holds the current head; retry.
    }
  }

  // Consumer. Blocks (sleeping) while empty; after request_stop() drains, then kStopped.
  WaitStatus pop_wait(T& out) noexcept {
    for (;;) {
      if (try_pop(out)) return WaitStatus::kOk;
      if (stop_requested()) return try_pop(out) ? WaitStatus::kOk : WaitStatus::kStopped;
      data_event_->await([&] { return stop_requested() || !empty(); });
    }
  }

  void request_stop() noexcept {
    stop_.store(true, std::memory_order_seq_cst);
    data_event_->notify_all();
    space_event_.notify_all();
  }
  bool stop_requested() const noexcept { return stop_.load(std::memory_order_seq_cst); }

  bool empty() const noexcept { return size() == 0; }
  std::size_t size() const noexcept {
    // Read head first: head <= tail at every instant, and tail only grows, so
    // the difference is never negative.
    const uint64_t head = consumer_.head.load(std::memory_order_seq_cst);
    const uint64_t tail = producer_.tail.load(std::memory_order_seq_cst);
    return static_cast<std::size_t>(tail - head);
  }

  platform::EventCount& data_event() noexcept { return *data_event_; }
  platform::EventCount& space_event() noexcept { return space_event_; }

 private:
  struct alignas(kCacheLine) ProducerSide {
    std::atomic<uint64_t> tail{0};
    uint64_t cached_head = 0;
  };
  struct alignas(kCacheLine) ConsumerSide {
    std::atomic<uint64_t> head{0};  // CAS by consumer (pop) and producer (evict)
    uint64_t cached_tail = 0;       // consumer only
  };

  ProducerSide producer_;
  ConsumerSide consumer_;
  alignas(kCacheLine) std::atomic<bool> stop_{false};
  platform::EventCount own_data_event_;
  platform::EventCount* data_event_ = &own_data_event_;
  alignas(kCacheLine) platform::EventCount space_event_;
  std::unique_ptr<std::atomic<T>[]> slots_;
  uint64_t mask_ = 0;
  std::size_t capacity_ = 0;
};

}  // namespace handcap::pipeline
