// The untyped core of the pipeline: stage threads, the rings between them,
// the overload policy, the feedback loop and the sequential section, shutdown,
// timestamps and statistics. It moves slot indices only; the typed front end
// (pipeline.hpp) owns the payloads and adapts Stage<Payload> to StageHooks.
// See docs/pipeline.md for the architecture.
#pragma once

#include <atomic>
#include <chrono>
#include <condition_variable>
#include <cstdint>
#include <memory>
#include <mutex>
#include <optional>
#include <string>
#include <string_view>
#include <thread>
#include <vector>

#include <tbb/task_arena.h>

#include "engine/pipeline/evicting_spsc_ring.hpp"
#include "engine/pipeline/frame_pool.hpp"
#include "engine/pipeline/latency_histogram.hpp"
#include "engine/pipeline/stage.hpp"
#include "platform/thread/event_count.hpp"

namespace handcap::pipeline {

// What the source does when the first ring is full.
enum class OverloadPolicy : uint8_t {
  kReplay,  // the source waits (back-pressure); no frame is ever dropped (files, benchmarks)
  kLive,    // the oldest waiting frame is dropped and its slot reused (cameras); drops are counted
};

// One edge from a later stage back to an earlier one: every frame passes
// through stages to..from `iterations` times (the tracker's divide-and-conquer
// loop, e.g. resampling -> palm pose), unless `from` returns kLeaveLoop earlier.
struct FeedbackEdge {
  int from = 0;        // stage id that sends back (>= to)
  int to = 0;          // stage id that receives the frame again
  int iterations = 1;  // passes per frame, 1..65535
};

// Stages begin..end admit at most `window` frames at a time: with window 1,
// `begin` does not start frame k+1 before `end` has finished frame k (the
// tracker state flows frame to frame). Waiting costs a sleep, never a spin.
struct SequentialSection {
  int begin = 0;
  int end = 0;
  int window = 1;
};

struct PipelineConfig {
  OverloadPolicy policy = OverloadPolicy::kReplay;
  int ring_capacity = 2;                     // messages per forward ring
  std::optional<FeedbackEdge> feedback;      // needs a section around it (implicit: [to, from], window 1)
  std::optional<SequentialSection> section;
  int arena_threads = 1;                     // concurrency of the TBB arena (`--threads`)
  std::vector<int> cpu_affinity;             // per thread, [0] = source; -1 or missing = not pinned
  // While a frame is in the pipeline (captured, not yet output or dropped),
  // an idle stage first polls its inputs up to this long, yielding its core
  // to any runnable thread between polls (sched_yield), before it sleeps on
  // its futex; 0: sleep at once. The hand-offs of a frame in flight then
  // need no wake-up: on the 2-core VM a stage woken from its futex onto an
  // idle core started late (docs/pipeline.md, "Waiting"). Between frames
  // every stage sleeps.
  int64_t idle_spin_ns = 0;
  int64_t histogram_max_ns = LatencyHistogram::kDefaultMaxNs;
};

enum class RunStatus : uint8_t {
  kNotStarted,
  kRunning,
  kCompleted,  // the source reached its end; every frame was output
  kStopped,    // stop() was called; the frames in flight were output
  kFailed,     // a stage or the source failed; in-flight frames were discarded
};
std::string_view to_string(RunStatus status) noexcept;

struct StageReport {
  std::string name;
  uint64_t invocations = 0;     // process() calls (frames x passes); captures for the source
  LatencySummary service;       // duration of one process()/capture() call
  LatencySummary queue_wait;    // from the end of the previous step to the start of this one
};

struct PipelineReport {
  RunStatus status = RunStatus::kNotStarted;
  std::string failed_stage;     // when status == kFailed
  uint64_t frames_in = 0;       // captured
  uint64_t frames_out = 0;      // finished by the output stage
  uint64_t frames_dropped = 0;  // live policy: in == out + dropped after a run
  double seconds = 0.0;         // first capture to last output
  double frames_per_second = 0.0;
  LatencySummary end_to_end;    // capture_ns -> output_ns of every output frame
  std::vector<StageReport> stages;  // [0] = source, then stages 1..N
};
// Multi-line human-readable table (for stderr / logs).
std::string format_report(const PipelineReport& report);

// Live counters, readable from any thread while running; no allocation.
struct PipelineCounters {
  uint64_t frames_in = 0, frames_out = 0, frames_dropped = 0;
};

// Type-erased stage and source, implemented by the typed front end.
class StageHooks {
 public:
  virtual ~StageHooks() = default;
  virtual std::string_view name() const noexcept = 0;
  virtual StageStatus start() noexcept = 0;
  virtual StageStatus process(uint32_t slot, const FrameInfo& info, int iteration) noexcept = 0;
  virtual void stop() noexcept = 0;
};
class SourceHooks {
 public:
  virtual ~SourceHooks() = default;
  virtual std::string_view name() const noexcept = 0;
  virtual StageStatus start() noexcept = 0;
  virtual CaptureStatus capture(uint32_t slot, uint64_t sequence, int64_t& capture_ns) noexcept = 0;
  virtual void interrupt() noexcept = 0;
  virtual void stop() noexcept = 0;
};

inline int64_t steady_now_ns() noexcept {
  return std::chrono::duration_cast<std::chrono::nanoseconds>(
             std::chrono::steady_clock::now().time_since_epoch())
      .count();
}

class PipelineRuntime {
 public:
  using MessageRing = EvictingSpscRing<Message>;

  PipelineRuntime();
  ~PipelineRuntime();  // stops and joins a running pipeline
  PipelineRuntime(const PipelineRuntime&) = delete;
  PipelineRuntime& operator=(const PipelineRuntime&) = delete;

  // Checks the config (std::invalid_argument naming the field) and returns
  // the number of frame slots the pool needs so that the source always finds
  // a free slot: every ring full, every stage busy, plus the source's own.
  static uint32_t slots_needed(const PipelineConfig& config, int stage_count);

  // Allocates the rings, histograms, per-slot bookkeeping and the TBB arena
  // (warmed up). `source`, `stages` and `pool` are borrowed and must outlive
  // this runtime; `pool` must hold slots_needed() slots. Throws on a bad config.
  void configure(const PipelineConfig& config, SourceHooks& source, const std::vector<StageHooks*>& stages,
                 SlotIndexPool& pool);

  // The arena for data-parallel work inside a stage (valid after configure,
  // until destruction). A stage that asks for it in configure gets the arena
  // warmed up on its own thread before start(), so its first frame does not
  // pay TBB's per-thread set-up.
  tbb::task_arena& arena() noexcept { return *arena_; }
  void mark_arena_user(int stage_id) noexcept;

  // Spawns the threads (allocates their stacks) and returns. A finished run
  // may be started again. Throws std::logic_error if not configured or running.
  void start();

  // Any thread: ends the run soon. The source captures no new frame, the
  // frames already captured are processed and output, then every thread
  // exits. Bounded by the in-flight frames' processing time plus the time a
  // blocked capture() needs to return after Source::interrupt(). Never blocks
  // or allocates. (Not async-signal-safe: call it from the thread that
  // handles SIGINT, e.g. a sigwait loop, not from the handler.)
  void stop() noexcept;

  // Blocks until every thread has exited and joins them; returns how the run ended.
  RunStatus wait();
  // Waits at most `timeout`; true (and joined) if the run has ended.
  bool wait_for(std::chrono::nanoseconds timeout);

  RunStatus status() const noexcept;
  PipelineCounters counters() const noexcept;
  // Allocates the report (names, vectors): call after wait(), or rarely.
  PipelineReport report() const;

  int stage_count() const noexcept { return stage_count_; }
  const FrameInfo& info(uint32_t slot) const noexcept { return infos_[slot]; }
  int iterations() const noexcept { return feedback_.iterations; }

 private:
  struct StageState;

  void run_source() noexcept;
  void run_stage(int id) noexcept;
  void thread_prologue(int id) noexcept;
  bool acquire_source_slot(uint32_t& slot, int64_t& spare) noexcept;
  bool next_work(StageState& s, Message& out) noexcept;
  bool held_ready(const StageState& s) const noexcept;
  bool process_frame(StageState& s, const Message& m) noexcept;
  void fail(int stage_id) noexcept;
  void thread_exit() noexcept;
  bool aborted() const noexcept { return aborted_.load(std::memory_order_seq_cst); }
  // Some frame is captured and neither output nor dropped (relaxed loads: a
  // polling heuristic, never a correctness condition).
  bool frame_in_flight() const noexcept {
    return frames_in_.load(std::memory_order_relaxed) >
           frames_out_.load(std::memory_order_relaxed) + frames_dropped_.load(std::memory_order_relaxed);
  }
  static void bump(std::atomic<uint64_t>& counter) noexcept {
    counter.store(counter.load(std::memory_order_relaxed) + 1, std::memory_order_seq_cst);
  }

  PipelineConfig config_;
  bool configured_ = false;
  int stage_count_ = 0;  // processing stages N (ids 1..N)
  SourceHooks* source_ = nullptr;
  SlotIndexPool* pool_ = nullptr;
  FeedbackEdge feedback_{};   // iterations == 1 and from == to == 0 when there is no loop
  SequentialSection section_{};  // begin == 0 when there is none

  std::unique_ptr<StageState[]> stages_;  // [0] = source, [1..N]
  std::unique_ptr<MessageRing[]> links_;  // links_[i]: stage i -> i + 1, i in 0..N-1
  MessageRing feedback_ring_;
  std::vector<FrameInfo> infos_;          // per slot
  std::unique_ptr<tbb::task_arena> arena_;

  // Cross-thread state (seq_cst where an EventCount waits on it).
  alignas(kCacheLine) std::atomic<uint64_t> section_completed_{0};  // written by section end
  alignas(kCacheLine) std::atomic<uint64_t> loop_left_{0};          // written by feedback.from
  alignas(kCacheLine) std::atomic<bool> stop_requested_{false};
  std::atomic<bool> aborted_{false};
  std::atomic<int> failed_stage_{-1};
  alignas(kCacheLine) std::atomic<uint64_t> frames_in_{0};       // written by the source
  std::atomic<uint64_t> frames_dropped_{0};                      // written by the source
  std::atomic<int64_t> first_capture_ns_{0};
  alignas(kCacheLine) std::atomic<uint64_t> frames_out_{0};      // written by the output stage
  std::atomic<int64_t> last_output_ns_{0};
  LatencyHistogram end_to_end_;                                  // written by the output stage

  std::vector<std::thread> threads_;
  mutable std::mutex done_mutex_;  // shutdown bookkeeping only, never on the frame path
  std::condition_variable done_cv_;
  int running_threads_ = 0;
  RunStatus status_ = RunStatus::kNotStarted;
};

}  // namespace handcap::pipeline
