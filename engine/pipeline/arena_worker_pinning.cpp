#include "engine/pipeline/arena_worker_pinning.hpp"

#include <unistd.h>

#include <algorithm>
#include <span>
#include <stdexcept>
#include <utility>

#include "platform/thread/thread_util.hpp"

namespace handcap::pipeline {

namespace {
std::atomic<uint64_t> next_generation{1};
// The generation of the observer that last pinned this thread (0: none).
thread_local uint64_t pinned_generation = 0;
}  // namespace

ArenaWorkerPinning::ArenaWorkerPinning(tbb::task_arena& arena, std::vector<int> cpus)
    : tbb::task_scheduler_observer(arena),
      cpus_(std::move(cpus)),
      generation_(next_generation.fetch_add(1, std::memory_order_relaxed)) {
  if (cpus_.empty()) throw std::invalid_argument("ArenaWorkerPinning: no CPU given");
  CPU_ZERO(&original_);
  if (sched_getaffinity(0, sizeof(original_), &original_) != 0)
    throw std::runtime_error("ArenaWorkerPinning: cannot read the allowed CPUs");
  observe(true);
}

ArenaWorkerPinning::~ArenaWorkerPinning() {
  observe(false);
  const int n = std::min(pinned_.load(std::memory_order_acquire), kMaxWorkers);
  for (int i = 0; i < n; ++i) {
    const pid_t tid = workers_[static_cast<std::size_t>(i)].load(std::memory_order_acquire);
    if (tid > 0) sched_setaffinity(tid, sizeof(original_), &original_);  // a thread gone since: ESRCH, ignored
  }
}

void ArenaWorkerPinning::on_scheduler_entry(bool is_worker) {
  if (!is_worker || pinned_generation == generation_) return;
  pinned_generation = generation_;
  if (platform::pin_current_thread_to_cpus(std::span<const int>(cpus_)) != platform::ThreadStatus::kOk) {
    failed_.fetch_add(1, std::memory_order_relaxed);
    return;
  }
  // Slot first, then the tid; the destructor reads after observe(false),
  // which waits for the notifications in progress.
  const int i = pinned_.fetch_add(1, std::memory_order_acq_rel);
  if (i < kMaxWorkers) workers_[static_cast<std::size_t>(i)].store(gettid(), std::memory_order_release);
}

}  // namespace handcap::pipeline
