// SpscRing, EvictingSpscRing and the frame slot pool: single-thread semantics
// and two-thread stress (order and count preserved). These tests are also run
// under ThreadSanitizer (build with -DHANDCAP_SANITIZE=thread).
#include <atomic>
#include <chrono>
#include <cstdint>
#include <thread>
#include <vector>

#include <gtest/gtest.h>

#include "engine/pipeline/evicting_spsc_ring.hpp"
#include "engine/pipeline/frame_pool.hpp"
#include "engine/pipeline/spsc_ring.hpp"

using namespace handcap::pipeline;

namespace {
// Item counts: millions through the non-blocking paths; the blocking test
// sleeps and wakes up to once per item, so it moves fewer. Sanitizers are
// about 10x slower.
#if defined(__SANITIZE_THREAD__) || defined(__SANITIZE_ADDRESS__)
constexpr uint64_t kStressItems = 1'000'000;
constexpr uint64_t kBlockingItems = 20'000;
#else
constexpr uint64_t kStressItems = 2'000'000;
constexpr uint64_t kBlockingItems = 100'000;
#endif
}  // namespace

TEST(PipelineRing, CapacityIsExactAndOrderFifo) {
  for (std::size_t capacity : {1u, 3u, 4u, 5u}) {
    SpscRing<int> ring(capacity);
    EXPECT_EQ(ring.capacity(), capacity);
    EXPECT_TRUE(ring.empty());
    for (std::size_t i = 0; i < capacity; ++i) EXPECT_TRUE(ring.try_push(static_cast<int>(i))) << capacity;
    EXPECT_FALSE(ring.try_push(99)) << "a full ring refuses, capacity " << capacity;
    EXPECT_EQ(ring.size(), capacity);
    int v = -1;
    for (std::size_t i = 0; i < capacity; ++i) {
      ASSERT_TRUE(ring.try_pop(v));
      EXPECT_EQ(v, static_cast<int>(i));
    }
    EXPECT_FALSE(ring.try_pop(v));
    // Wrap around many times.
    for (int i = 0; i < 100; ++i) {
      ASSERT_TRUE(ring.try_push(i));
      ASSERT_TRUE(ring.try_pop(v));
      EXPECT_EQ(v, i);
    }
  }
}

TEST(PipelineRing, RejectsZeroCapacity) {
  SpscRing<int> ring;
  EXPECT_THROW(ring.configure(0), std::invalid_argument);
  EvictingSpscRing<uint64_t> evicting;
  EXPECT_THROW(evicting.configure(0), std::invalid_argument);
}

TEST(PipelineRing, PopWaitDrainsThenReportsStop) {
  SpscRing<int> ring(4);
  ASSERT_TRUE(ring.try_push(7));
  ring.request_stop();
  int v = 0;
  EXPECT_EQ(ring.pop_wait(v), WaitStatus::kOk);
  EXPECT_EQ(v, 7);
  EXPECT_EQ(ring.pop_wait(v), WaitStatus::kStopped);
  ring.reset();
  EXPECT_FALSE(ring.stop_requested());
}

TEST(PipelineRing, BlockedConsumerWakesOnPushAndOnStop) {
  SpscRing<int> ring(2);
  std::atomic<int> got{0};
  std::thread consumer([&] {
    int v = 0;
    while (ring.pop_wait(v) == WaitStatus::kOk) got.fetch_add(v);
  });
  std::this_thread::sleep_for(std::chrono::milliseconds(20));  // let it block
  ASSERT_EQ(ring.push_wait(5), WaitStatus::kOk);
  ASSERT_EQ(ring.push_wait(6), WaitStatus::kOk);
  ring.request_stop();
  consumer.join();  // would hang if the stop did not wake it
  EXPECT_EQ(got.load(), 11);
}

TEST(PipelineRing, BlockedProducerWakesOnPopAndOnStop) {
  SpscRing<int> ring(1);
  ASSERT_TRUE(ring.try_push(1));
  std::atomic<bool> pushed{false};
  std::thread producer([&] {
    EXPECT_EQ(ring.push_wait(2), WaitStatus::kOk);  // blocks: full
    pushed = true;
    EXPECT_EQ(ring.push_wait(3), WaitStatus::kStopped);  // blocks until stop
  });
  std::this_thread::sleep_for(std::chrono::milliseconds(20));
  EXPECT_FALSE(pushed.load());
  int v = 0;
  ASSERT_TRUE(ring.try_pop(v));
  EXPECT_EQ(v, 1);
  while (!pushed.load()) std::this_thread::yield();
  std::this_thread::sleep_for(std::chrono::milliseconds(20));
  ring.request_stop();
  producer.join();
  ASSERT_TRUE(ring.try_pop(v));
  EXPECT_EQ(v, 2);
  EXPECT_FALSE(ring.try_pop(v));
}

// Non-blocking calls in both threads (yielding when full/empty): every value
// arrives once, in order.
TEST(PipelineRing, TwoThreadStressTryPushPopPreservesOrderAndCount) {
  SpscRing<uint64_t> ring(1000);
  std::thread producer([&] {
    for (uint64_t i = 0; i < kStressItems;) {
      if (ring.try_push(i)) ++i;
      else std::this_thread::yield();
    }
  });
  uint64_t expected = 0, mismatches = 0;
  while (expected < kStressItems) {
    uint64_t v;
    if (ring.try_pop(v)) {
      mismatches += v != expected;
      ++expected;
    } else {
      std::this_thread::yield();
    }
  }
  producer.join();
  EXPECT_EQ(mismatches, 0u);
  EXPECT_TRUE(ring.empty());
}

// Blocking calls on a tiny ring: both threads sleep and wake constantly (each
// hand-off may cost a futex wake, so fewer items).
TEST(PipelineRing, TwoThreadStressBlockingPreservesOrderAndCount) {
  SpscRing<uint64_t> ring(3);
  const uint64_t n = kBlockingItems;
  std::thread producer([&] {
    for (uint64_t i = 0; i < n; ++i) ASSERT_EQ(ring.push_wait(i), WaitStatus::kOk);
  });
  uint64_t mismatches = 0;
  for (uint64_t expected = 0; expected < n; ++expected) {
    uint64_t v = 0;
    ASSERT_EQ(ring.pop_wait(v), WaitStatus::kOk);
    mismatches += v != expected;
  }
  producer.join();
  EXPECT_EQ(mismatches, 0u);
}

TEST(PipelineEvictingRing, ProducerEvictsTheOldest) {
  EvictingSpscRing<uint64_t> ring(3);
  uint64_t evicted = 0;
  std::vector<uint64_t> evictions;
  for (uint64_t i = 0; i < 5; ++i)
    if (ring.push_evicting(i, evicted)) evictions.push_back(evicted);
  EXPECT_EQ(evictions, (std::vector<uint64_t>{0, 1}));
  uint64_t v = 0;
  std::vector<uint64_t> popped;
  while (ring.try_pop(v)) popped.push_back(v);
  EXPECT_EQ(popped, (std::vector<uint64_t>{2, 3, 4}));
  EXPECT_FALSE(ring.try_evict_oldest(v)) << "nothing to evict in an empty ring";
}

// Producer pushes 0..n-1 with eviction while the consumer pops: the consumer
// sees a strictly increasing subsequence, the evicted values are the rest,
// nothing is lost or duplicated.
TEST(PipelineEvictingRing, TwoThreadStressEvictionConservesItems) {
  EvictingSpscRing<uint64_t> ring(4);
  const uint64_t n = kStressItems;
  std::vector<uint8_t> seen(n, 0);  // 1 = popped, 2 = evicted (each element written by one thread)
  std::vector<uint64_t> evicted_values;
  evicted_values.reserve(n);
  std::thread producer([&] {
    uint64_t evicted = 0;
    for (uint64_t i = 0; i < n; ++i)
      if (ring.push_evicting(i, evicted)) evicted_values.push_back(evicted);
    const uint64_t end_marker = n;
    ASSERT_EQ(ring.push_wait(end_marker), WaitStatus::kOk);
  });
  uint64_t popped = 0, out_of_order = 0, last = 0;
  bool first = true;
  for (;;) {
    uint64_t v = 0;
    if (!ring.try_pop(v)) {
      std::this_thread::yield();
      continue;
    }
    if (v == n) break;
    out_of_order += !first && v <= last;
    first = false;
    last = v;
    seen[v] = 1;
    ++popped;
  }
  producer.join();
  uint64_t duplicates = 0;
  for (uint64_t v : evicted_values) {
    duplicates += seen[v] != 0;
    seen[v] = 2;
  }
  uint64_t missing = 0;
  for (uint8_t s : seen) missing += s == 0;
  EXPECT_EQ(out_of_order, 0u);
  EXPECT_EQ(duplicates, 0u);
  EXPECT_EQ(missing, 0u);
  EXPECT_EQ(popped + evicted_values.size(), n);
}

TEST(PipelinePool, AcquireEverySlotOnceThenRelease) {
  FramePool<std::vector<int>> pool;
  pool.configure(5, [](std::vector<int>& v) { v.assign(16, 0); });
  ASSERT_EQ(pool.count(), 5u);
  std::vector<bool> taken(5, false);
  uint32_t index = 0;
  for (int i = 0; i < 5; ++i) {
    ASSERT_TRUE(pool.try_acquire(index));
    ASSERT_LT(index, 5u);
    EXPECT_FALSE(taken[index]) << "slot handed out twice";
    taken[index] = true;
    EXPECT_EQ(pool[index].size(), 16u) << "init ran on every slot";
  }
  EXPECT_FALSE(pool.try_acquire(index)) << "no sixth slot";
  pool.release(3);
  ASSERT_TRUE(pool.try_acquire(index));
  EXPECT_EQ(index, 3u);
}

// The acquirer writes a pattern into each slot it owns and hands the index to
// the releaser thread, which checks the pattern and releases the slot. A slot
// owned twice at once, a lost index or a torn hand-off fails the test (and
// TSan reports the race).
TEST(PipelinePool, TwoThreadStressOwnershipMovesWithTheIndex) {
  struct Slot {
    uint64_t sequence = 0;
    uint64_t check = 0;
  };
  constexpr uint32_t kSlots = 32;
  FramePool<Slot> pool;
  pool.configure(kSlots);
  SpscRing<uint32_t> handoff(kSlots);
  std::vector<std::atomic<int>> owners(kSlots);
  const uint64_t n = kStressItems / 2;
  std::atomic<uint64_t> double_owned{0};
  std::thread acquirer([&] {
    for (uint64_t i = 0; i < n; ++i) {
      uint32_t index = 0;
      // Blocking acquire every 256th item, yielding when empty otherwise.
      if (i % 256 == 0) {
        ASSERT_EQ(pool.acquire_wait(index), WaitStatus::kOk);
      } else {
        while (!pool.try_acquire(index)) std::this_thread::yield();
      }
      if (owners[index].exchange(1, std::memory_order_relaxed) != 0) double_owned.fetch_add(1);
      pool[index].sequence = i;
      pool[index].check = i * 2654435761u + 1;
      while (!handoff.try_push(index)) std::this_thread::yield();
    }
  });
  uint64_t bad = 0;
  for (uint64_t i = 0; i < n; ++i) {
    uint32_t index = 0;
    while (!handoff.try_pop(index)) std::this_thread::yield();
    const Slot& s = pool[index];
    bad += s.sequence != i || s.check != i * 2654435761u + 1;
    owners[index].store(0, std::memory_order_relaxed);
    pool.release(index);
  }
  acquirer.join();
  EXPECT_EQ(bad, 0u);
  EXPECT_EQ(double_owned.load(), 0u);
  EXPECT_EQ(pool.indices().free_count(), kSlots);
}
