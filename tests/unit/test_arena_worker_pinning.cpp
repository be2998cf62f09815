// engine/pipeline/arena_worker_pinning.hpp: the TBB workers that join an
// arena run on the CPUs given, the calling thread is left alone, and the
// workers get their CPUs back when the observer goes.
#include <atomic>
#include <chrono>
#include <mutex>
#include <set>
#include <vector>

#include <sched.h>
#include <unistd.h>

#include <gtest/gtest.h>
#include <tbb/parallel_for.h>
#include <tbb/task_arena.h>

#include "engine/pipeline/arena_worker_pinning.hpp"
#include "platform/thread/thread_util.hpp"

namespace handcap::pipeline {
namespace {

struct Seen {
  std::mutex mutex;
  std::vector<std::vector<int>> worker_masks;  // one entry per task a worker ran
  std::vector<int> caller_mask;
};

// Runs enough slow-ish tasks in `arena` that its worker takes some, and
// records the allowed CPUs of every thread that ran one.
void run_and_record(tbb::task_arena& arena, Seen& seen) {
  arena.execute([&] {
    tbb::parallel_for(0, 400, [&](int) {
      const auto until = std::chrono::steady_clock::now() + std::chrono::microseconds(200);
      while (std::chrono::steady_clock::now() < until) {
      }
      std::vector<int> mask = platform::allowed_cpus();
      std::lock_guard<std::mutex> lock(seen.mutex);
      if (tbb::this_task_arena::current_thread_index() > 0)
        seen.worker_masks.push_back(std::move(mask));
      else
        seen.caller_mask = std::move(mask);
    });
  });
}

TEST(ArenaWorkerPinning, WorkersRunOnTheGivenCpusAndGetTheirCpusBackAfterwards) {
  const std::vector<int> cpus = platform::allowed_cpus();
  if (cpus.size() < 2) GTEST_SKIP() << "one CPU: no worker to pin";
  const std::vector<int> target = {cpus.back()};
  tbb::task_arena arena(2);
  arena.initialize();
  Seen pinned;
  {
    ArenaWorkerPinning pinning(arena, target);
    run_and_record(arena, pinned);
    if (pinned.worker_masks.empty()) GTEST_SKIP() << "no worker joined the arena";
    for (const auto& m : pinned.worker_masks) EXPECT_EQ(m, target);
    EXPECT_GE(pinning.workers_pinned(), 1);
    EXPECT_EQ(pinning.workers_failed(), 0);
  }
  EXPECT_EQ(pinned.caller_mask, cpus) << "the calling thread is the pipeline's to place";
  // The observer is gone: workers are restored to what the constructing
  // thread was allowed, and are not pinned again.
  Seen after;
  run_and_record(arena, after);
  for (const auto& m : after.worker_masks) EXPECT_EQ(m, cpus);
}

TEST(ArenaWorkerPinning, RefusesAnEmptyCpuList) {
  tbb::task_arena arena(1);
  arena.initialize();
  EXPECT_THROW(ArenaWorkerPinning(arena, {}), std::invalid_argument);
}

}  // namespace
}  // namespace handcap::pipeline
