// Pipeline<Payload>: the typed front end of the streaming engine. It owns the
// source, the stages, the frame pool (one Payload per slot) and the runtime
// (threads, rings, statistics: pipeline_runtime.hpp). Architecture, ownership,
// policies and the latency definition: docs/pipeline.md.
//
//   Pipeline<TrackerFrame> p;
//   p.set_source(std::make_unique<SequenceSource>(...));
//   const int pose = p.add_stage(std::make_unique<PoseStage>(...));   // ids 1, 2, ...
//   ...
//   PipelineConfig c;  c.feedback = FeedbackEdge{resample, pose, 2};
//   p.configure(c);    // allocates everything
//   p.start();  ...  p.wait();   // or p.stop() from another thread
//   spdlog::info("{}", format_report(p.report()));
//
// Calls that allocate: set_source, add_stage, configure, start (threads),
// report. Calls that block: wait, wait_for. Nothing allocates or blocks on a
// lock while frames flow.
#pragma once

#include <chrono>
#include <memory>
#include <stdexcept>
#include <utility>
#include <vector>

#include <tbb/task_arena.h>

#include "engine/pipeline/frame_pool.hpp"
#include "engine/pipeline/pipeline_runtime.hpp"
#include "engine/pipeline/stage.hpp"

namespace handcap::pipeline {

// Handed to Stage::configure / Source::configure. Borrowed for the call; the
// references it returns stay valid until the pipeline is destroyed or
// reconfigured.
template <typename Payload>
class StageSetup {
 public:
  StageSetup(FramePool<Payload>& pool, PipelineRuntime& runtime, const PipelineConfig& config, int stage_id)
      : pool_(pool), runtime_(runtime), config_(config), stage_id_(stage_id) {}

  int stage_id() const noexcept { return stage_id_; }  // 0 = source
  const PipelineConfig& config() const noexcept { return config_; }
  uint32_t slot_count() const noexcept { return pool_.count(); }
  // Feedback passes per frame seen by stages inside the loop (1: no loop).
  int iterations() const noexcept { return runtime_.iterations(); }

  // Calls fn(Payload&) on every frame slot: size the buffers this stage writes.
  template <typename Fn>
  void for_each_payload(Fn&& fn) {
    pool_.for_each(std::forward<Fn>(fn));
  }

  // The pipeline's TBB arena (concurrency PipelineConfig::arena_threads), for
  // data-parallel work inside process(): arena.execute([&]{ tbb::parallel_for(...); }).
  // Asking for it also warms the arena up on this stage's thread before start().
  tbb::task_arena& arena() noexcept {
    runtime_.mark_arena_user(stage_id_);
    return runtime_.arena();
  }

 private:
  FramePool<Payload>& pool_;
  PipelineRuntime& runtime_;
  const PipelineConfig& config_;
  int stage_id_;
};

template <typename Payload>
class Pipeline {
 public:
  Pipeline() = default;
  ~Pipeline() = default;  // runtime_ is destroyed first: it stops and joins the threads
  Pipeline(const Pipeline&) = delete;
  Pipeline& operator=(const Pipeline&) = delete;

  // Takes ownership. Before configure.
  void set_source(std::unique_ptr<Source<Payload>> source) { source_ = std::move(source); }
  // Takes ownership; returns the stage id (1, 2, ...) used by FeedbackEdge and
  // SequentialSection. The last stage added is the output stage.
  int add_stage(std::unique_ptr<Stage<Payload>> stage) {
    if (!stage) throw std::invalid_argument("pipeline: null stage");
    stages_.push_back(std::move(stage));
    return static_cast<int>(stages_.size());
  }

  // Allocates the frame slots (init_slot(Payload&) on each), rings,
  // histograms and the arena, then calls every stage's configure (source
  // first). Throws std::invalid_argument on a bad configuration and whatever
  // a stage's configure throws.
  template <typename InitSlot>
  void configure(const PipelineConfig& config, InitSlot&& init_slot) {
    if (!source_) throw std::invalid_argument("pipeline: no source");
    const int n = static_cast<int>(stages_.size());
    const uint32_t slots = PipelineRuntime::slots_needed(config, n);
    config_ = config;
    pool_.configure(slots, std::forward<InitSlot>(init_slot));
    source_adapter_ = std::make_unique<SourceAdapter>(*source_, pool_);
    stage_adapters_.clear();
    std::vector<StageHooks*> hooks;
    for (auto& stage : stages_) {
      stage_adapters_.push_back(std::make_unique<StageAdapter>(*stage, pool_, runtime_));
      hooks.push_back(stage_adapters_.back().get());
    }
    runtime_.configure(config_, *source_adapter_, hooks, pool_.indices());
    StageSetup<Payload> source_setup(pool_, runtime_, config_, 0);
    source_->configure(source_setup);
    for (int id = 1; id <= n; ++id) {
      StageSetup<Payload> setup(pool_, runtime_, config_, id);
      stages_[static_cast<std::size_t>(id - 1)]->configure(setup);
    }
  }
  void configure(const PipelineConfig& config) {
    configure(config, [](Payload&) {});
  }

  // See PipelineRuntime for the semantics of each call.
  void start() { runtime_.start(); }
  void stop() noexcept { runtime_.stop(); }
  RunStatus wait() { return runtime_.wait(); }
  bool wait_for(std::chrono::nanoseconds timeout) { return runtime_.wait_for(timeout); }
  RunStatus status() const noexcept { return runtime_.status(); }
  PipelineCounters counters() const noexcept { return runtime_.counters(); }
  PipelineReport report() const { return runtime_.report(); }

  FramePool<Payload>& pool() noexcept { return pool_; }
  tbb::task_arena& arena() noexcept { return runtime_.arena(); }
  Source<Payload>& source() noexcept { return *source_; }
  Stage<Payload>& stage(int id) noexcept { return *stages_[static_cast<std::size_t>(id - 1)]; }
  int stage_count() const noexcept { return static_cast<int>(stages_.size()); }

 private:
  class SourceAdapter final : public SourceHooks {
   public:
    SourceAdapter(Source<Payload>& source, FramePool<Payload>& pool) : source_(source), pool_(pool) {}
    std::string_view name() const noexcept override { return source_.name(); }
    StageStatus start() noexcept override { return source_.start(); }
    CaptureStatus capture(uint32_t slot, uint64_t sequence, int64_t& capture_ns) noexcept override {
      CaptureFrame<Payload> frame{pool_[slot], sequence, slot, 0};
      const CaptureStatus status = source_.capture(frame);
      capture_ns = frame.capture_ns;
      return status;
    }
    void interrupt() noexcept override { source_.interrupt(); }
    void stop() noexcept override { source_.stop(); }

   private:
    Source<Payload>& source_;
    FramePool<Payload>& pool_;
  };

  class StageAdapter final : public StageHooks {
   public:
    StageAdapter(Stage<Payload>& stage, FramePool<Payload>& pool, const PipelineRuntime& runtime)
        : stage_(stage), pool_(pool), runtime_(runtime) {}
    std::string_view name() const noexcept override { return stage_.name(); }
    StageStatus start() noexcept override { return stage_.start(); }
    StageStatus process(uint32_t slot, const FrameInfo& info, int iteration) noexcept override {
      Frame<Payload> frame{pool_[slot], info, slot, iteration, runtime_.iterations()};
      return stage_.process(frame);
    }
    void stop() noexcept override { stage_.stop(); }

   private:
    Stage<Payload>& stage_;
    FramePool<Payload>& pool_;
    const PipelineRuntime& runtime_;
  };

  PipelineConfig config_;
  std::unique_ptr<Source<Payload>> source_;
  std::vector<std::unique_ptr<Stage<Payload>>> stages_;
  FramePool<Payload> pool_;
  std::unique_ptr<SourceAdapter> source_adapter_;
  std::vector<std::unique_ptr<StageAdapter>> stage_adapters_;
  PipelineRuntime runtime_;  // declared last: destroyed (threads joined) first
};

}  // namespace handcap::pipeline
