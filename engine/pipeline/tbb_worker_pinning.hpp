// Pinning TBB's worker threads to a set of CPUs (docs/pipeline.md, "Pinning
// the threads").
//
// Why: on a 2-core machine the pipeline's stage threads and the weighting
// arena's worker otherwise share cores at the scheduler's whim. Traced on
// the 2-core VM: the kernel put the stage thread that runs the refinement
// and the worker on the same core while the other core ran another process,
// and a frame then waited for the preempted worker's task.
//
// TBB's workers are process-wide threads that serve every arena, so they are
// placed once per run, before the first frame, and put back after the last:
// a temporary arena with a slot for every worker runs one task per slot, and
// each task waits at a barrier until all have started (so every worker holds
// exactly one), then a worker's task sets its thread's affinity. A worker
// that does not come within `timeout_ms` (busy elsewhere) is left as it is.
// (A task_scheduler_observer on the tracker's arena would do it lazily, but
// with oneTBB 2021.8 its proxy outlives observe(false) while a worker holds
// it, and LeakSanitizer reported it at exit.)
// Allocates (the temporary arena) and blocks for at most timeout_ms: start-up
// and shutdown only.
#pragma once

#include <span>

namespace handcap::pipeline {

struct WorkerPinning {
  int workers = 0;  // TBB's worker threads in the process
  int applied = 0;  // of them, how many now have the affinity asked for
};

// Restricts every TBB worker thread to `cpus` (0-based; must be allowed).
// Giving the workers back every CPU the process may use is the same call
// with platform::allowed_cpus() read before pinning.
WorkerPinning pin_tbb_workers(std::span<const int> cpus, int timeout_ms = 200);

}  // namespace handcap::pipeline
