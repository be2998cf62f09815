// ArenaWorkerPinning: restricts the TBB worker threads that join one arena to
// a set of CPUs (docs/pipeline.md, "Pinning the threads").
//
// Why: on a 2-core machine the pipeline's stage threads and the weighting
// arena's worker otherwise share cores at the scheduler's whim. Traced on
// the 2-core VM: the kernel put the stage thread that runs the refinement
// and the worker on the same core while the other core ran another process,
// and a frame then waited for the preempted worker's task.
//
// TBB calls on_scheduler_entry each time a thread starts taking part in the
// arena's work; a worker is pinned on its first entry only (one thread_local
// comparison on every later one). The calling threads (is_worker == false)
// are left alone: the pipeline pins its stage threads itself. TBB's workers
// are process-wide, so the destructor gives every worker it pinned back the
// CPUs the constructing thread was allowed.
// Construction allocates (the CPU list) and registers with TBB: start-up only.
#pragma once

#include <array>
#include <atomic>
#include <cstdint>
#include <vector>

#include <sched.h>
#include <sys/types.h>

#include <tbb/task_arena.h>
#include <tbb/task_scheduler_observer.h>

namespace handcap::pipeline {

class ArenaWorkerPinning final : public tbb::task_scheduler_observer {
 public:
  // Starts observing `arena` (borrowed: must outlive this object). `cpus`
  // must not be empty.
  ArenaWorkerPinning(tbb::task_arena& arena, std::vector<int> cpus);
  ~ArenaWorkerPinning() override;
  ArenaWorkerPinning(const ArenaWorkerPinning&) = delete;
  ArenaWorkerPinning& operator=(const ArenaWorkerPinning&) = delete;

  void on_scheduler_entry(bool is_worker) override;

  const std::vector<int>& cpus() const noexcept { return cpus_; }
  int workers_pinned() const noexcept { return pinned_.load(std::memory_order_relaxed); }
  int workers_failed() const noexcept { return failed_.load(std::memory_order_relaxed); }

 private:
  static constexpr int kMaxWorkers = 64;  // workers restored by the destructor
  std::vector<int> cpus_;
  cpu_set_t original_{};  // the constructing thread's allowed CPUs
  uint64_t generation_;   // tells this observer's pinning from an earlier one's on a reused thread
  std::array<std::atomic<pid_t>, kMaxWorkers> workers_{};
  std::atomic<int> pinned_{0};
  std::atomic<int> failed_{0};
};

}  // namespace handcap::pipeline
