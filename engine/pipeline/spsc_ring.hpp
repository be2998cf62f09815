// SpscRing<T>: bounded single-producer single-consumer lock-free ring.
//
// Design (after the well-known SPSC queues, e.g. rigtorp's SPSCQueue):
//  - slots preallocated in configure(); capacity fixed until the next configure;
//  - head (consumer) and tail (producer) are monotonically increasing 64-bit
//    counters on separate cache lines; slot = counter & mask over a
//    power-of-two array, so "full" is tail - head == capacity (exact capacity,
//    not rounded up) and the counters never wrap in practice;
//  - each side keeps a cached copy of the opposite index and reloads it only
//    when the cached value says full/empty, so in steady state a push touches
//    only the producer's line and the slot;
//  - blocking variants sleep on platform::EventCount (futex) instead of
//    spinning; the publishing stores are seq_cst so that the wake-up protocol
//    of EventCount holds (see platform/thread/event_count.hpp).
//
// Thread roles: exactly one producer thread calls try_push/push_wait, exactly
// one consumer thread calls try_pop/pop_wait; any thread may call
// request_stop(), empty(), size(). configure()/reset() only while no other
// thread uses the ring.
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
class SpscRing {
  static_assert(std::is_nothrow_default_constructible_v<T>, "ring slots are default-constructed in configure");
  static_assert(std::is_nothrow_copy_assignable_v<T>, "push/pop copy without throwing");

 public:
  SpscRing() = default;
  // Same as configure(capacity). Allocates.
  explicit SpscRing(std::size_t capacity) { configure(capacity); }
  SpscRing(const SpscRing&) = delete;
  SpscRing& operator=(const SpscRing&) = delete;

  // Allocates the slots (capacity >= 1) and empties the ring; clears the stop
  // flag. Allocates, may throw std::invalid_argument / std::bad_alloc.
  void configure(std::size_t capacity) {
    if (capacity == 0) throw std::invalid_argument("SpscRing: capacity must be at least 1");
    const std::size_t slots = round_up_pow2(capacity);
    slots_ = std::make_unique<T[]>(slots);
    mask_ = slots - 1;
    capacity_ = capacity;
    reset();
  }

  // Empties the ring and clears the stop flag. Neither allocates nor blocks;
  // only while no other thread uses the ring.
  void reset() noexcept {
    producer_.tail.store(0, std::memory_order_relaxed);
    producer_.cached_head = 0;
    consumer_.head.store(0, std::memory_order_relaxed);
    consumer_.cached_tail = 0;
    stop_.store(false, std::memory_order_seq_cst);
  }

  // Routes the "element available" wake-ups to an EventCount shared by several
  // inputs of one consumer (a pipeline stage with a forward and a feedback
  // input sleeps on one event). Configure time only; the event must outlive
  // the ring's use. pop_wait() then sleeps on that event.
  void bind_data_event(platform::EventCount& event) noexcept { data_event_ = &event; }

  std::size_t capacity() const noexcept { return capacity_; }

  // Producer. Copies `value` in if there is room. Never blocks, never allocates.
  bool try_push(const T& value) noexcept {
    const uint64_t tail = producer_.tail.load(std::memory_order_relaxed);
    if (tail - producer_.cached_head == capacity_) {
      producer_.cached_head = consumer_.head.load(std::memory_order_acquire);
      if (tail - producer_.cached_head == capacity_) return false;
    }
    slots_[tail & mask_] = value;
    producer_.tail.store(tail + 1, std::memory_order_seq_cst);  // publish (release) + wake-up protocol
    data_event_->notify_all();
    return true;
  }

  // Consumer. Copies the oldest element out if there is one. Never blocks,
  // never allocates.
  bool try_pop(T& out) noexcept {
    const uint64_t head = consumer_.head.load(std::memory_order_relaxed);
    if (head == consumer_.cached_tail) {
      consumer_.cached_tail = producer_.tail.load(std::memory_order_acquire);
      if (head == consumer_.cached_tail) return false;
    }
    out = slots_[head & mask_];
    consumer_.head.store(head + 1, std::memory_order_seq_cst);
    space_event_.notify_all();
    return true;
  }

  // Producer. Blocks (sleeping, no spinning) while the ring is full. Returns
  // kStopped without pushing if request_stop() was called while the ring was
  // full. Never allocates.
  WaitStatus push_wait(const T& value) noexcept {
    for (;;) {
      if (try_push(value)) return WaitStatus::kOk;
      if (stop_requested()) return WaitStatus::kStopped;
      space_event_.await([&] { return stop_requested() || !full_seq_cst(); });
    }
  }

  // Consumer. Blocks (sleeping) while the ring is empty. After request_stop()
  // it still returns the elements already in the ring, then kStopped. Never
  // allocates.
  WaitStatus pop_wait(T& out) noexcept {
    for (;;) {
      if (try_pop(out)) return WaitStatus::kOk;
      if (stop_requested()) return try_pop(out) ? WaitStatus::kOk : WaitStatus::kStopped;
      data_event_->await([&] { return stop_requested() || !empty(); });
    }
  }

  // Any thread. Makes blocked and future push_wait/pop_wait calls return
  // kStopped (pop_wait after draining). Never blocks, never allocates.
  void request_stop() noexcept {
    stop_.store(true, std::memory_order_seq_cst);
    data_event_->notify_all();
    space_event_.notify_all();
  }
  bool stop_requested() const noexcept { return stop_.load(std::memory_order_seq_cst); }

  // Any thread; exact for the calling side, a snapshot for the other.
  bool empty() const noexcept {
    return consumer_.head.load(std::memory_order_seq_cst) == producer_.tail.load(std::memory_order_seq_cst);
  }
  std::size_t size() const noexcept {
    const uint64_t head = consumer_.head.load(std::memory_order_seq_cst);
    const uint64_t tail = producer_.tail.load(std::memory_order_seq_cst);
    return static_cast<std::size_t>(tail - head);
  }

  // Wake-up sources, for callers that combine this ring with other conditions.
  platform::EventCount& data_event() noexcept { return *data_event_; }
  platform::EventCount& space_event() noexcept { return space_event_; }

 private:
  bool full_seq_cst() const noexcept {
    return producer_.tail.load(std::memory_order_seq_cst) - consumer_.head.load(std::memory_order_seq_cst) ==
           capacity_;
  }

  // Written by the producer only (tail is read by the consumer).
  struct alignas(kCacheLine) ProducerSide {
    std::atomic<uint64_t> tail{0};
    uint64_t cached_head = 0;
  };
  // Written by the consumer only (head is read by the producer).
  struct alignas(kCacheLine) ConsumerSide {
    std::atomic<uint64_t> head{0};
    uint64_t cached_tail = 0;
  };

  ProducerSide producer_;
  ConsumerSide consumer_;
  alignas(kCacheLine) std::atomic<bool> stop_{false};
  platform::EventCount own_data_event_;
  platform::EventCount* data_event_ = &own_data_event_;
  alignas(kCacheLine) platform::EventCount space_event_;
  std::unique_ptr<T[]> slots_;
  uint64_t mask_ = 0;
  std::size_t capacity_ = 0;
};

}  // namespace handcap::pipeline
