#include "engine/pipeline/tbb_worker_pinning.hpp"

#include <atomic>
#include <thread>

#include <sched.h>

#include <tbb/info.h>
#include <tbb/parallel_for.h>
#include <tbb/task_arena.h>

#include "platform/clock/monotonic_clock.hpp"

namespace handcap::pipeline {

namespace {

WorkerPinning set_tbb_worker_affinity(const cpu_set_t& mask, int timeout_ms) {
  WorkerPinning out;
  const int slots = tbb::info::default_concurrency();  // the workers + this thread
  out.workers = slots - 1;
  if (out.workers < 1) return out;
  tbb::task_arena arena(slots);  // slot 0 is this thread's; workers take the others
  std::atomic<int> arrived{0};
  std::atomic<int> applied{0};
  const int64_t until = platform::steady_now_ns() + int64_t{timeout_ms} * 1'000'000;
  arena.execute([&] {
    tbb::parallel_for(
        tbb::blocked_range<int>(0, slots, 1),
        [&](const tbb::blocked_range<int>& r) {
          for (int i = r.begin(); i < r.end(); ++i) {
            // Hold this thread until every slot's task has started: then no
            // thread runs two of them, so each worker runs exactly one.
            arrived.fetch_add(1, std::memory_order_acq_rel);
            while (arrived.load(std::memory_order_acquire) < slots && platform::steady_now_ns() < until)
              std::this_thread::yield();
            if (tbb::this_task_arena::current_thread_index() > 0 &&
                sched_setaffinity(0, sizeof(mask), &mask) == 0)
              applied.fetch_add(1, std::memory_order_relaxed);
          }
        },
        tbb::simple_partitioner());
  });
  out.applied = applied.load();
  return out;
}

}  // namespace

WorkerPinning pin_tbb_workers(std::span<const int> cpus, int timeout_ms) {
  cpu_set_t mask;
  CPU_ZERO(&mask);
  for (const int cpu : cpus)
    if (cpu >= 0 && cpu < CPU_SETSIZE) CPU_SET(cpu, &mask);
  if (CPU_COUNT(&mask) == 0) return WorkerPinning{};
  return set_tbb_worker_affinity(mask, timeout_ms);
}

}  // namespace handcap::pipeline
