// engine/pipeline/tbb_worker_pinning.hpp: every TBB worker thread runs on the
// CPUs given, the calling thread is left alone, and the workers get their
// CPUs back.
#include <atomic>
#include <chrono>
#include <mutex>
#include <thread>
#include <vector>

#include <gtest/gtest.h>
#include <tbb/parallel_for.h>
#include <tbb/task_arena.h>

#include "engine/pipeline/tbb_worker_pinning.hpp"
#include "platform/thread/thread_util.hpp"

namespace handcap::pipeline {
namespace {

struct Seen {
  std::mutex mutex;
  std::vector<std::vector<int>> worker_masks;  // one entry per task a worker ran
};

// Runs two tasks in a 2-thread arena (the tracker's shape), each held until
// both have started (at most 10 s: a loaded machine may be slow to lend the
// worker its core), so the worker runs one; records the worker's allowed CPUs.
void run_and_record(Seen& seen) {
  tbb::task_arena arena(2);
  std::atomic<int> started{0};
  const auto until = std::chrono::steady_clock::now() + std::chrono::seconds(10);
  arena.execute([&] {
    tbb::parallel_for(
        tbb::blocked_range<int>(0, 2, 1),
        [&](const tbb::blocked_range<int>&) {
          started.fetch_add(1);
          while (started.load() < 2 && std::chrono::steady_clock::now() < until) std::this_thread::yield();
          if (tbb::this_task_arena::current_thread_index() == 0) return;
          std::vector<int> mask = platform::allowed_cpus();
          std::lock_guard<std::mutex> lock(seen.mutex);
          seen.worker_masks.push_back(std::move(mask));
        },
        tbb::simple_partitioner());
  });
}

TEST(TbbWorkerPinning, EveryWorkerRunsOnTheGivenCpusUntilItsCpusAreGivenBack) {
  const std::vector<int> cpus = platform::allowed_cpus();
  if (cpus.size() < 2) GTEST_SKIP() << "one CPU: no worker to pin";
  const std::vector<int> target = {cpus.back()};

  const WorkerPinning pinned = pin_tbb_workers(target, 10000);  // a loaded machine is slow to lend the worker a core
  if (pinned.workers == 0) GTEST_SKIP() << "TBB has no worker thread here";
  EXPECT_EQ(pinned.applied, pinned.workers);
  EXPECT_EQ(platform::allowed_cpus(), cpus) << "the calling thread is the pipeline's to place";
  Seen during;
  run_and_record(during);
  ASSERT_FALSE(during.worker_masks.empty()) << "no worker joined the arena";
  for (const auto& m : during.worker_masks) EXPECT_EQ(m, target);

  const WorkerPinning restored = pin_tbb_workers(cpus, 10000);  // every allowed CPU back
  EXPECT_EQ(restored.applied, restored.workers);
  Seen after;
  run_and_record(after);
  ASSERT_FALSE(after.worker_masks.empty()) << "no worker joined the arena";
  for (const auto& m : after.worker_masks) EXPECT_EQ(m, cpus);
}

TEST(TbbWorkerPinning, NoCpuGivenPinsNothing) {
  const WorkerPinning w = pin_tbb_workers({});
  EXPECT_EQ(w.applied, 0);
  EXPECT_EQ(w.workers, 0);
}

}  // namespace
}  // namespace handcap::pipeline
