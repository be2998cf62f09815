#include "engine/pipeline/pipeline_runtime.hpp"

#include <algorithm>
#include <cstring>
#include <stdexcept>
#include <thread>

#include <fmt/format.h>
#include <spdlog/spdlog.h>
#include <tbb/blocked_range.h>
#include <tbb/parallel_for.h>

#include "platform/thread/thread_util.hpp"

namespace handcap::pipeline {

// Everything the pipeline keeps per stage. Fields above the marker are set in
// configure and read-only while running; the histograms and counters are
// written by the stage's own thread only; `inbox` is shared.
struct alignas(kCacheLine) PipelineRuntime::StageState {
  int id = 0;
  StageHooks* hooks = nullptr;  // null for the source (stage 0)
  std::string name;
  char thread_name[16] = {};
  int cpu = -1;
  bool uses_arena = false;
  MessageRing* input = nullptr;           // links_[id - 1]
  MessageRing* feedback_input = nullptr;  // feedback ring, at feedback.to
  MessageRing* output = nullptr;          // links_[id]; null at the output stage
  bool is_section_begin = false;
  bool is_section_end = false;
  bool is_loop_target = false;   // feedback.to
  bool is_loop_source = false;   // feedback.from
  bool keeps_iteration = false;  // to <= id < from: forwards the pass number
  // ---- written while running
  // Wakes this stage's thread: an input ring got a message, the section's end
  // finished a frame, a frame left the loop, or the run was aborted.
  platform::EventCount inbox;
  LatencyHistogram service;
  LatencyHistogram queue_wait;
  std::atomic<uint64_t> invocations{0};
  // Stage thread only.
  bool held = false;  // a forward message taken from `input` but not yet admitted
  Message held_message{};
  uint64_t section_entered = 0;  // frames admitted (section begin)
  uint64_t loop_entered = 0;     // frames that started their first pass (loop target)
};

std::string_view to_string(RunStatus status) noexcept {
  switch (status) {
    case RunStatus::kNotStarted: return "not started";
    case RunStatus::kRunning: return "running";
    case RunStatus::kCompleted: return "completed";
    case RunStatus::kStopped: return "stopped";
    case RunStatus::kFailed: return "failed";
  }
  return "unknown";
}

PipelineRuntime::PipelineRuntime() = default;

PipelineRuntime::~PipelineRuntime() {
  if (!threads_.empty()) {
    stop();
    wait();
  }
}

uint32_t PipelineRuntime::slots_needed(const PipelineConfig& config, int stage_count) {
  if (stage_count < 1) throw std::invalid_argument("pipeline: at least one stage after the source");
  if (stage_count + 1 > kMaxStages)
    throw std::invalid_argument(fmt::format("pipeline: {} stages, at most {} with the source", stage_count + 1, kMaxStages));
  if (config.ring_capacity < 1) throw std::invalid_argument("pipeline: ring_capacity must be at least 1");
  if (config.arena_threads < 1) throw std::invalid_argument("pipeline: arena_threads must be at least 1");
  if (config.histogram_max_ns <= 0) throw std::invalid_argument("pipeline: histogram_max_ns must be positive");
  if (config.cpu_affinity.size() > static_cast<std::size_t>(stage_count + 1))
    throw std::invalid_argument("pipeline: cpu_affinity has more entries than threads");
  int window = 0;
  if (config.section) {
    const SequentialSection& s = *config.section;
    if (s.begin < 1 || s.end < s.begin || s.end > stage_count)
      throw std::invalid_argument(fmt::format("pipeline: section [{}, {}] outside stages 1..{}", s.begin, s.end, stage_count));
    if (s.window < 1) throw std::invalid_argument("pipeline: section window must be at least 1");
    window = s.window;
  }
  if (config.feedback) {
    const FeedbackEdge& f = *config.feedback;
    if (f.to < 1 || f.from < f.to || f.from > stage_count)
      throw std::invalid_argument(fmt::format("pipeline: feedback {} -> {} must go from a later stage back to an earlier one (1..{})",
                                              f.from, f.to, stage_count));
    if (f.iterations < 1 || f.iterations > 65535)
      throw std::invalid_argument("pipeline: feedback iterations must be in 1..65535");
    if (config.section && (config.section->begin > f.to || config.section->end < f.from))
      throw std::invalid_argument("pipeline: the section must contain the feedback loop");
    if (!config.section) window = 1;  // implicit section [to, from]
  }
  // Every forward ring full, the feedback ring full (at most `window` frames
  // are inside the section), every stage busy with one frame, the loop target
  // holding one more frame waiting for admission, and the source's own slot.
  const auto n = static_cast<uint32_t>(stage_count);
  return n * static_cast<uint32_t>(config.ring_capacity) + static_cast<uint32_t>(window) + n + 2;
}

void PipelineRuntime::configure(const PipelineConfig& config, SourceHooks& source,
                                const std::vector<StageHooks*>& stages, SlotIndexPool& pool) {
  if (!threads_.empty()) {
    {
      std::lock_guard lock(done_mutex_);
      if (running_threads_ > 0) throw std::logic_error("pipeline: configure while running");
    }
    wait();  // join the finished run
  }
  const int n = static_cast<int>(stages.size());
  const uint32_t needed = slots_needed(config, n);
  if (pool.count() < needed)
    throw std::invalid_argument(fmt::format("pipeline: the frame pool has {} slots, {} needed", pool.count(), needed));

  config_ = config;
  stage_count_ = n;
  source_ = &source;
  pool_ = &pool;
  feedback_ = config.feedback.value_or(FeedbackEdge{0, 0, 1});
  if (config.section) {
    section_ = *config.section;
  } else if (config.feedback) {
    section_ = SequentialSection{feedback_.to, feedback_.from, 1};
  } else {
    section_ = SequentialSection{0, 0, 1};
  }

  stages_ = std::make_unique<StageState[]>(static_cast<std::size_t>(n) + 1);
  links_ = std::make_unique<MessageRing[]>(static_cast<std::size_t>(n));
  for (int i = 0; i < n; ++i) links_[i].configure(static_cast<std::size_t>(config.ring_capacity));
  if (config.feedback) feedback_ring_.configure(static_cast<std::size_t>(section_.window));

  for (int id = 0; id <= n; ++id) {
    StageState& s = stages_[id];
    s.id = id;
    s.hooks = id == 0 ? nullptr : stages[static_cast<std::size_t>(id - 1)];
    if (id > 0 && s.hooks == nullptr) throw std::invalid_argument("pipeline: null stage");
    s.name = std::string(id == 0 ? source.name() : s.hooks->name());
    const std::string thread_name = "hc-" + s.name;
    std::strncpy(s.thread_name, thread_name.c_str(), sizeof(s.thread_name) - 1);
    s.cpu = static_cast<std::size_t>(id) < config.cpu_affinity.size() ? config.cpu_affinity[static_cast<std::size_t>(id)] : -1;
    s.uses_arena = false;
    s.output = id < n ? &links_[id] : nullptr;
    if (id > 0) {
      s.input = &links_[id - 1];
      s.input->bind_data_event(s.inbox);
    }
    s.is_section_begin = section_.begin > 0 && id == section_.begin;
    s.is_section_end = section_.begin > 0 && id == section_.end;
    s.is_loop_target = config.feedback && id == feedback_.to;
    s.is_loop_source = config.feedback && id == feedback_.from;
    s.keeps_iteration = config.feedback && id >= feedback_.to && id < feedback_.from;
    if (s.is_loop_target) {
      s.feedback_input = &feedback_ring_;
      feedback_ring_.bind_data_event(s.inbox);
    }
    s.service.configure(config.histogram_max_ns);
    s.queue_wait.configure(config.histogram_max_ns);
  }
  end_to_end_.configure(config.histogram_max_ns);
  infos_.assign(pool.count(), FrameInfo{});

  // The arena and its worker threads are created here, not on the first frame.
  arena_ = std::make_unique<tbb::task_arena>(config.arena_threads);
  arena_->initialize();
  arena_->execute([&] {
    tbb::parallel_for(tbb::blocked_range<int>(0, 64 * config.arena_threads, 1), [](const tbb::blocked_range<int>&) {});
  });

  threads_.reserve(static_cast<std::size_t>(n) + 1);
  configured_ = true;
  std::lock_guard lock(done_mutex_);
  status_ = RunStatus::kNotStarted;
}

void PipelineRuntime::mark_arena_user(int stage_id) noexcept {
  if (stages_ && stage_id >= 0 && stage_id <= stage_count_) stages_[stage_id].uses_arena = true;
}

void PipelineRuntime::start() {
  if (!configured_) throw std::logic_error("pipeline: start before configure");
  if (!threads_.empty()) {
    std::unique_lock lock(done_mutex_);
    if (running_threads_ > 0) throw std::logic_error("pipeline: start while running");
    lock.unlock();
    wait();  // join the previous run
  }
  // Reset everything a previous run touched (no thread runs now).
  for (int i = 0; i < stage_count_; ++i) links_[i].reset();
  if (config_.feedback) feedback_ring_.reset();
  pool_->reset();
  std::fill(infos_.begin(), infos_.end(), FrameInfo{});
  for (int id = 0; id <= stage_count_; ++id) {
    StageState& s = stages_[id];
    s.service.reset();
    s.queue_wait.reset();
    s.invocations.store(0, std::memory_order_relaxed);
    s.held = false;
    s.section_entered = 0;
    s.loop_entered = 0;
  }
  end_to_end_.reset();
  section_completed_.store(0, std::memory_order_seq_cst);
  loop_left_.store(0, std::memory_order_seq_cst);
  stop_requested_.store(false, std::memory_order_seq_cst);
  aborted_.store(false, std::memory_order_seq_cst);
  failed_stage_.store(-1, std::memory_order_seq_cst);
  frames_in_.store(0, std::memory_order_relaxed);
  frames_dropped_.store(0, std::memory_order_relaxed);
  frames_out_.store(0, std::memory_order_relaxed);
  first_capture_ns_.store(0, std::memory_order_relaxed);
  last_output_ns_.store(0, std::memory_order_relaxed);
  {
    std::lock_guard lock(done_mutex_);
    status_ = RunStatus::kRunning;
    running_threads_ = stage_count_ + 1;
  }
  int created = 0;
  try {
    // Downstream first, so each consumer exists before its producer.
    for (int id = stage_count_; id >= 1; --id) {
      threads_.emplace_back([this, id] { run_stage(id); });
      ++created;
    }
    threads_.emplace_back([this] { run_source(); });
    ++created;
  } catch (...) {
    fail(0);
    {
      std::lock_guard lock(done_mutex_);
      running_threads_ -= stage_count_ + 1 - created;
    }
    wait();
    throw;
  }
}

void PipelineRuntime::stop() noexcept {
  stop_requested_.store(true, std::memory_order_seq_cst);
  if (source_ != nullptr) source_->interrupt();
}

RunStatus PipelineRuntime::wait() {
  {
    std::unique_lock lock(done_mutex_);
    done_cv_.wait(lock, [&] { return running_threads_ == 0; });
  }
  for (std::thread& t : threads_)
    if (t.joinable()) t.join();
  threads_.clear();
  return status();
}

bool PipelineRuntime::wait_for(std::chrono::nanoseconds timeout) {
  {
    std::unique_lock lock(done_mutex_);
    if (!done_cv_.wait_for(lock, timeout, [&] { return running_threads_ == 0; })) return false;
  }
  wait();
  return true;
}

RunStatus PipelineRuntime::status() const noexcept {
  std::lock_guard lock(done_mutex_);
  return status_;
}

PipelineCounters PipelineRuntime::counters() const noexcept {
  return {frames_in_.load(std::memory_order_relaxed), frames_out_.load(std::memory_order_relaxed),
          frames_dropped_.load(std::memory_order_relaxed)};
}

void PipelineRuntime::thread_exit() noexcept {
  std::lock_guard lock(done_mutex_);
  if (--running_threads_ == 0) {
    status_ = aborted() ? RunStatus::kFailed
              : stop_requested_.load(std::memory_order_seq_cst) ? RunStatus::kStopped
                                                                 : RunStatus::kCompleted;
    done_cv_.notify_all();
  }
}

void PipelineRuntime::fail(int stage_id) noexcept {
  int expected = -1;
  failed_stage_.compare_exchange_strong(expected, stage_id);
  aborted_.store(true, std::memory_order_seq_cst);
  // Wake every thread wherever it sleeps: ring waits, slot waits, inboxes.
  for (int i = 0; i < stage_count_; ++i) links_[i].request_stop();
  if (config_.feedback) feedback_ring_.request_stop();
  pool_->request_stop();
  for (int id = 0; id <= stage_count_; ++id) stages_[id].inbox.notify_all();
  source_->interrupt();
}

void PipelineRuntime::thread_prologue(int id) noexcept {
  StageState& s = stages_[id];
  platform::set_current_thread_name(s.thread_name);
  if (s.cpu >= 0 && platform::pin_current_thread_to_cpu(s.cpu) != platform::ThreadStatus::kOk)
    spdlog::warn("pipeline: cannot pin thread {} to CPU {}; it runs unpinned", s.thread_name, s.cpu);
  if (s.uses_arena) {
    // Registers this thread with the arena now (TBB allocates per-thread data
    // on first use), so the first frame does not pay for it.
    arena_->execute([] {
      tbb::parallel_for(tbb::blocked_range<int>(0, 256, 1), [](const tbb::blocked_range<int>&) {});
    });
  }
}

// ---------------------------------------------------------------- source

bool PipelineRuntime::acquire_source_slot(uint32_t& slot, int64_t& spare) noexcept {
  if (spare >= 0) {
    slot = static_cast<uint32_t>(spare);
    spare = -1;
    return true;
  }
  if (pool_->try_acquire(slot)) return true;
  // Not reached with a pool of slots_needed() slots; kept so a smaller pool
  // degrades to "live drops / replay waits" instead of failing.
  if (config_.policy == OverloadPolicy::kLive) {
    Message evicted;
    if (links_[0].try_evict_oldest(evicted)) {
      slot = evicted.slot;
      bump(frames_dropped_);
      return true;
    }
  }
  return pool_->acquire_wait(slot) == WaitStatus::kOk;
}

void PipelineRuntime::run_source() noexcept {
  thread_prologue(0);
  StageState& s = stages_[0];
  MessageRing& out = links_[0];
  if (source_->start() != StageStatus::kOk) {
    fail(0);
  } else {
    const bool live = config_.policy == OverloadPolicy::kLive;
    int64_t spare = -1;  // a slot the source owns but has not filled (unused or evicted)
    uint64_t sequence = 0;
    while (!stop_requested_.load(std::memory_order_relaxed) && !aborted()) {
      uint32_t slot = 0;
      if (!acquire_source_slot(slot, spare)) break;
      FrameInfo& info = infos_[slot];
      info = FrameInfo{};
      info.sequence = sequence;
      int64_t capture_ns = 0;
      const int64_t t0 = steady_now_ns();
      const CaptureStatus captured = source_->capture(slot, sequence, capture_ns);
      const int64_t t1 = steady_now_ns();
      if (captured != CaptureStatus::kFrame) {
        spare = slot;
        if (captured == CaptureStatus::kFailed) fail(0);
        break;
      }
      s.service.record(t1 - t0);
      bump(s.invocations);
      info.capture_ns = capture_ns != 0 ? capture_ns : t1;
      info.ready_ns = t1;
      info.stage_end_ns[0] = t1;
      if (sequence == 0) first_capture_ns_.store(info.capture_ns, std::memory_order_relaxed);
      ++sequence;
      bump(frames_in_);
      const Message message{slot, 0, MessageKind::kFrame, 0};
      if (live) {
        Message evicted;
        if (out.push_evicting(message, evicted)) {
          spare = evicted.slot;
          bump(frames_dropped_);
        }
      } else {
        if (out.push_wait(message) == WaitStatus::kStopped) break;
        s.queue_wait.record(steady_now_ns() - t1);  // back-pressure: time spent waiting for room
      }
    }
    // End of stream: every frame pushed before it reaches the output first.
    if (!aborted()) out.push_wait(Message{0, 0, MessageKind::kEndOfStream, 0});
  }
  source_->stop();
  thread_exit();
}

// ---------------------------------------------------------------- stages

bool PipelineRuntime::held_ready(const StageState& s) const noexcept {
  if (s.held_message.kind == MessageKind::kEndOfStream) {
    // The loop target forwards end of stream only when no frame is left in
    // the loop; otherwise a frame coming back would arrive after it.
    return !s.is_loop_target || loop_left_.load(std::memory_order_seq_cst) == s.loop_entered;
  }
  return !s.is_section_begin ||
         s.section_entered - section_completed_.load(std::memory_order_seq_cst) <
             static_cast<uint64_t>(section_.window);
}

bool PipelineRuntime::next_work(StageState& s, Message& out) noexcept {
  for (;;) {
    if (aborted()) return false;
    // Frames coming back for another pass go first: they are older and
    // already admitted, and serving them first bounds the loop's latency.
    if (s.feedback_input != nullptr && s.feedback_input->try_pop(out)) return true;
    if (!s.held && s.input->try_pop(s.held_message)) s.held = true;
    if (s.held && held_ready(s)) {
      out = s.held_message;
      s.held = false;
      if (out.kind == MessageKind::kFrame) {
        if (s.is_section_begin) ++s.section_entered;
        if (s.is_loop_target) ++s.loop_entered;
      }
      return true;
    }
    // Nothing can run: sleep until an input, the section credit, the loop
    // drain or an abort changes. Every one of those notifies s.inbox.
    const auto runnable = [&] {
      return aborted() || (s.feedback_input != nullptr && !s.feedback_input->empty()) ||
             (!s.held && !s.input->empty()) || (s.held && held_ready(s));
    };
    if (config_.idle_spin_ns > 0 && !runnable() && frame_in_flight()) {
      // Poll first (PipelineConfig::idle_spin_ns) while a frame is on its
      // way: sched_yield hands the core to any runnable thread, so a poller
      // never holds up a working stage.
      const int64_t until = steady_now_ns() + config_.idle_spin_ns;
      while (!runnable() && frame_in_flight() && steady_now_ns() < until) std::this_thread::yield();
    }
    s.inbox.await(runnable);
  }
}

bool PipelineRuntime::process_frame(StageState& s, const Message& m) noexcept {
  FrameInfo& info = infos_[m.slot];
  const int64_t t0 = steady_now_ns();
  s.queue_wait.record(t0 - info.ready_ns);
  const StageStatus status = s.hooks->process(m.slot, info, m.iteration);
  const int64_t t1 = steady_now_ns();
  s.service.record(t1 - t0);
  bump(s.invocations);
  info.stage_end_ns[static_cast<std::size_t>(s.id)] = t1;
  info.ready_ns = t1;
  if (status == StageStatus::kFailed) {
    fail(s.id);
    return false;
  }
  if (s.is_loop_source) {
    if (status != StageStatus::kLeaveLoop && m.iteration + 1 < feedback_.iterations) {
      const Message again{m.slot, static_cast<uint16_t>(m.iteration + 1), MessageKind::kFrame, 0};
      // Never waits in practice: the ring holds `window` messages and at most
      // `window` frames are inside the section.
      return feedback_ring_.push_wait(again) == WaitStatus::kOk;
    }
    bump(loop_left_);
    stages_[feedback_.to].inbox.notify_all();
  }
  if (s.is_section_end) {
    // Whatever this stage wrote for the next frame (tracker state) happens-
    // before the section begin's admission check that reads this counter.
    bump(section_completed_);
    stages_[section_.begin].inbox.notify_all();
  }
  if (s.output == nullptr) {  // the output stage: the frame is done
    info.output_ns = t1;
    end_to_end_.record(t1 - info.capture_ns);
    last_output_ns_.store(t1, std::memory_order_relaxed);
    bump(frames_out_);
    pool_->release(m.slot);
    return true;
  }
  const Message next{m.slot, s.keeps_iteration ? m.iteration : uint16_t{0}, MessageKind::kFrame, 0};
  return s.output->push_wait(next) == WaitStatus::kOk;
}

void PipelineRuntime::run_stage(int id) noexcept {
  thread_prologue(id);
  StageState& s = stages_[id];
  bool ok = s.hooks->start() == StageStatus::kOk;
  if (!ok) fail(id);
  Message m;
  while (ok && next_work(s, m)) {
    if (m.kind == MessageKind::kEndOfStream) {
      if (s.output != nullptr) s.output->push_wait(m);
      break;
    }
    ok = process_frame(s, m);
  }
  s.hooks->stop();
  thread_exit();
}

// ---------------------------------------------------------------- report

PipelineReport PipelineRuntime::report() const {
  PipelineReport r;
  r.status = status();
  const int failed = failed_stage_.load(std::memory_order_seq_cst);
  if (failed >= 0 && stages_) r.failed_stage = stages_[failed].name;
  const PipelineCounters c = counters();
  r.frames_in = c.frames_in;
  r.frames_out = c.frames_out;
  r.frames_dropped = c.frames_dropped;
  const int64_t first = first_capture_ns_.load(std::memory_order_relaxed);
  const int64_t last = last_output_ns_.load(std::memory_order_relaxed);
  if (r.frames_out > 0 && last > first) {
    r.seconds = static_cast<double>(last - first) * 1e-9;
    r.frames_per_second = static_cast<double>(r.frames_out) / r.seconds;
  }
  r.end_to_end = end_to_end_.summary();
  for (int id = 0; stages_ && id <= stage_count_; ++id) {
    const StageState& s = stages_[id];
    r.stages.push_back(StageReport{s.name, s.invocations.load(std::memory_order_relaxed), s.service.summary(),
                                   s.queue_wait.summary()});
  }
  return r;
}

std::string format_report(const PipelineReport& r) {
  const auto ms = [](int64_t ns) { return static_cast<double>(ns) * 1e-6; };
  std::string out = fmt::format("pipeline {}: {} frames in, {} out, {} dropped, {:.3f} s, {:.1f} fps\n",
                                to_string(r.status), r.frames_in, r.frames_out, r.frames_dropped, r.seconds,
                                r.frames_per_second);
  if (!r.failed_stage.empty()) out += fmt::format("  failed stage: {}\n", r.failed_stage);
  const LatencySummary& e = r.end_to_end;
  out += fmt::format("  end-to-end latency ms: p50 {:.3f}  p99 {:.3f}  max {:.3f}  mean {:.3f}\n", ms(e.p50_ns),
                     ms(e.p99_ns), ms(e.max_ns), e.mean_ns * 1e-6);
  out += fmt::format("  {:<14} {:>9}  {:>26}  {:>26}\n", "stage", "calls", "service p50/p99/max ms",
                     "wait p50/p99/max ms");
  for (std::size_t i = 0; i < r.stages.size(); ++i) {
    const StageReport& s = r.stages[i];
    out += fmt::format("  {:<14} {:>9}  {:>8.3f} {:>8.3f} {:>8.3f}  {:>8.3f} {:>8.3f} {:>8.3f}\n",
                       fmt::format("{} {}", i, s.name), s.invocations, ms(s.service.p50_ns), ms(s.service.p99_ns),
                       ms(s.service.max_ns), ms(s.queue_wait.p50_ns), ms(s.queue_wait.p99_ns),
                       ms(s.queue_wait.max_ns));
  }
  return out;
}

}  // namespace handcap::pipeline
