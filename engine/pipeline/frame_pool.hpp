// Frame slots: a fixed set of preallocated per-frame buffers that circulate
// through the pipeline. Only the slot INDEX moves through the rings; whoever
// holds the index owns the slot's contents until it passes the index on.
//
//  SlotIndexPool      the free list: indices 0..count-1 in an SpscRing.
//                     acquire = consumer side (one thread, e.g. the capture
//                     stage), release = producer side (one thread, e.g. the
//                     output stage). release() publishes the slot's contents
//                     with release semantics and acquire() sees them with
//                     acquire semantics (the ring's index stores), so the next
//                     owner never races with the previous one.
//  FramePool<Slot>    the slots themselves (an array of Slot, allocated in
//                     configure) plus their SlotIndexPool.
#pragma once

#include <cstddef>
#include <cstdint>
#include <memory>
#include <stdexcept>
#include <type_traits>

#include "engine/pipeline/spsc_ring.hpp"

namespace handcap::pipeline {

class SlotIndexPool {
 public:
  SlotIndexPool() = default;
  SlotIndexPool(const SlotIndexPool&) = delete;
  SlotIndexPool& operator=(const SlotIndexPool&) = delete;

  // Allocates the free list and puts every index 0..count-1 in it (in order).
  // Allocates, may throw; only while no other thread uses the pool.
  void configure(uint32_t count) {
    if (count == 0) throw std::invalid_argument("SlotIndexPool: at least one slot");
    free_.configure(count);
    count_ = count;
    reset();
  }

  // Returns every slot to the free list (all owners gone). Neither allocates
  // nor blocks; only while no other thread uses the pool.
  void reset() noexcept {
    free_.reset();
    for (uint32_t i = 0; i < count_; ++i) free_.try_push(i);
  }

  uint32_t count() const noexcept { return count_; }

  // Acquirer thread. Takes a free slot: the caller owns it until release()
  // (or until it hands the index to someone who will). Never blocks, never
  // allocates; false when every slot is in use.
  bool try_acquire(uint32_t& index) noexcept { return free_.try_pop(index); }

  // Acquirer thread. Blocks (sleeping) until a slot is free; kStopped after
  // request_stop(). Never allocates.
  WaitStatus acquire_wait(uint32_t& index) noexcept { return free_.pop_wait(index); }

  // Releaser thread. Gives a slot back; the caller must not touch it after.
  // Never blocks (the free list holds every index), never allocates.
  void release(uint32_t index) noexcept { [[maybe_unused]] const bool ok = free_.try_push(index); }

  // Any thread: wakes a blocked acquire_wait (shutdown).
  void request_stop() noexcept { free_.request_stop(); }

  // Any thread: snapshot of the number of free slots.
  std::size_t free_count() const noexcept { return free_.size(); }

 private:
  SpscRing<uint32_t> free_;
  uint32_t count_ = 0;
};

template <typename Slot>
class FramePool {
  static_assert(std::is_default_constructible_v<Slot>, "slots are default-constructed in configure");

 public:
  FramePool() = default;
  FramePool(const FramePool&) = delete;
  FramePool& operator=(const FramePool&) = delete;

  // Allocates `count` default-constructed slots, then calls init(slot) on each
  // (size the buffers here: images, edge maps, result arrays). Allocates, may
  // throw; only while no other thread uses the pool.
  template <typename Init>
  void configure(uint32_t count, Init&& init) {
    slots_ = std::make_unique<Slot[]>(count);
    indices_.configure(count);
    for (uint32_t i = 0; i < count; ++i) init(slots_[i]);
  }
  void configure(uint32_t count) {
    configure(count, [](Slot&) {});
  }

  uint32_t count() const noexcept { return indices_.count(); }

  // See SlotIndexPool: acquirer side, never blocks / may block, never allocate.
  bool try_acquire(uint32_t& index) noexcept { return indices_.try_acquire(index); }
  WaitStatus acquire_wait(uint32_t& index) noexcept { return indices_.acquire_wait(index); }
  // Releaser side; never blocks, never allocates.
  void release(uint32_t index) noexcept { indices_.release(index); }

  // Access to a slot by index: only by its current owner (or while no thread
  // runs, e.g. in configure). Borrowed reference, valid until reconfigure.
  Slot& operator[](uint32_t index) noexcept { return slots_[index]; }
  const Slot& operator[](uint32_t index) const noexcept { return slots_[index]; }

  // Calls fn(slot) for every slot; configure time only (no owner checks).
  template <typename Fn>
  void for_each(Fn&& fn) {
    for (uint32_t i = 0; i < count(); ++i) fn(slots_[i]);
  }

  SlotIndexPool& indices() noexcept { return indices_; }

 private:
  std::unique_ptr<Slot[]> slots_;
  SlotIndexPool indices_;
};

}  // namespace handcap::pipeline
