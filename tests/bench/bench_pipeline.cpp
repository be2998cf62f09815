// Pipeline machinery benchmarks: ring push/pop throughput between two threads
// (spinning and sleeping variants) and the round-trip latency of one frame
// through a 5-stage pipeline with trivial stages.
//   handcap_microbench --benchmark_filter='Ring|Pipeline' --benchmark_repetitions=3
#include <atomic>
#include <chrono>
#include <cstdint>
#include <memory>
#include <thread>

#include <benchmark/benchmark.h>

#include "engine/pipeline/evicting_spsc_ring.hpp"
#include "engine/pipeline/pipeline.hpp"
#include "engine/pipeline/spsc_ring.hpp"
#include "platform/thread/event_count.hpp"

using namespace handcap::pipeline;

namespace {

// One push and one pop on the same thread: the uncontended cost of a call pair.
template <typename Ring>
void BM_RingPushPopSameThread(benchmark::State& state) {
  Ring ring(64);
  uint64_t v = 0, out = 0;
  for (auto _ : state) {
    ring.try_push(v++);
    ring.try_pop(out);
    benchmark::DoNotOptimize(out);
  }
  state.SetItemsProcessed(state.iterations());
}
BENCHMARK_TEMPLATE(BM_RingPushPopSameThread, SpscRing<uint64_t>);
BENCHMARK_TEMPLATE(BM_RingPushPopSameThread, EvictingSpscRing<uint64_t>);

// Producer thread try_push (yield when full), benchmark thread try_pop (yield
// when empty). Items per second = ring throughput between two cores.
template <typename Ring>
void BM_RingTwoThreadTry(benchmark::State& state) {
  const auto capacity = static_cast<std::size_t>(state.range(0));
  constexpr uint64_t kBatch = 1 << 16;
  for (auto _ : state) {
    Ring ring(capacity);
    std::thread producer([&] {
      for (uint64_t i = 0; i < kBatch;)
        if (ring.try_push(i)) ++i;
        else std::this_thread::yield();
    });
    uint64_t v = 0;
    for (uint64_t n = 0; n < kBatch;)
      if (ring.try_pop(v)) ++n;
      else std::this_thread::yield();
    producer.join();
    benchmark::DoNotOptimize(v);
  }
  state.SetItemsProcessed(state.iterations() * kBatch);
}
BENCHMARK_TEMPLATE(BM_RingTwoThreadTry, SpscRing<uint64_t>)->Arg(2)->Arg(64)->Arg(1024)->UseRealTime();
BENCHMARK_TEMPLATE(BM_RingTwoThreadTry, EvictingSpscRing<uint64_t>)->Arg(64)->UseRealTime();

// Blocking push_wait / pop_wait: the threads sleep on the EventCount instead of spinning.
void BM_SpscRingTwoThreadBlocking(benchmark::State& state) {
  const auto capacity = static_cast<std::size_t>(state.range(0));
  constexpr uint64_t kBatch = 1 << 16;
  for (auto _ : state) {
    SpscRing<uint64_t> ring(capacity);
    std::thread producer([&] {
      for (uint64_t i = 0; i < kBatch; ++i) ring.push_wait(i);
    });
    uint64_t v = 0;
    for (uint64_t n = 0; n < kBatch; ++n) ring.pop_wait(v);
    producer.join();
    benchmark::DoNotOptimize(v);
  }
  state.SetItemsProcessed(state.iterations() * kBatch);
}
BENCHMARK(BM_SpscRingTwoThreadBlocking)->Arg(2)->Arg(64)->Arg(1024)->UseRealTime();

struct BenchFrame {
  uint64_t value = 0;
};

// A source that releases one frame each time the benchmark asks for one.
class GatedSource final : public Source<BenchFrame> {
 public:
  std::string_view name() const noexcept override { return "capture"; }
  CaptureStatus capture(CaptureFrame<BenchFrame>& f) noexcept override {
    gate_.await([&] { return interrupted_.load(std::memory_order_seq_cst) || tickets_.load(std::memory_order_seq_cst) > taken_; });
    if (interrupted_.load(std::memory_order_seq_cst)) return CaptureStatus::kEndOfStream;
    ++taken_;
    f.payload.value = taken_;
    return CaptureStatus::kFrame;
  }
  void interrupt() noexcept override {
    interrupted_.store(true, std::memory_order_seq_cst);
    gate_.notify_all();
  }
  void release_one() noexcept {
    tickets_.fetch_add(1, std::memory_order_seq_cst);
    gate_.notify_all();
  }

 private:
  handcap::platform::EventCount gate_;
  std::atomic<uint64_t> tickets_{0};
  uint64_t taken_ = 0;  // source thread only
  std::atomic<bool> interrupted_{false};
};

// The output stage signals the benchmark thread.
class SignallingSink final : public Stage<BenchFrame> {
 public:
  std::string_view name() const noexcept override { return "output"; }
  StageStatus process(Frame<BenchFrame>& f) noexcept override {
    done_.store(f.payload.value, std::memory_order_seq_cst);
    event_.notify_all();
    return StageStatus::kOk;
  }
  void wait_for_frame(uint64_t value) noexcept {
    event_.await([&] { return done_.load(std::memory_order_seq_cst) >= value; });
  }

 private:
  handcap::platform::EventCount event_;
  std::atomic<uint64_t> done_{0};
};

// One frame at a time through capture + 4 trivial stages + output: the
// pipeline's own overhead per frame (5 thread hand-offs, each a futex wake on
// this 2-core machine). Counters: the pipeline's end-to-end p50/p99.
void BM_PipelineRoundTrip5Stages(benchmark::State& state) {
  Pipeline<BenchFrame> p;
  auto source = std::make_unique<GatedSource>();
  GatedSource* gate = source.get();
  p.set_source(std::move(source));
  for (int i = 0; i < 3; ++i)
    p.add_stage(make_stage<BenchFrame>("s" + std::to_string(i + 1), [](Frame<BenchFrame>& f) { f.payload.value += 0; }));
  auto sink = std::make_unique<SignallingSink>();
  SignallingSink* out = sink.get();
  p.add_stage(std::move(sink));
  p.configure(PipelineConfig{});
  p.start();
  uint64_t frame = 0;
  for (auto _ : state) {
    gate->release_one();
    out->wait_for_frame(++frame);
  }
  p.stop();
  p.wait();
  const PipelineReport r = p.report();
  state.counters["e2e_p50_us"] = static_cast<double>(r.end_to_end.p50_ns) * 1e-3;
  state.counters["e2e_p99_us"] = static_cast<double>(r.end_to_end.p99_ns) * 1e-3;
  state.SetItemsProcessed(state.iterations());
}
BENCHMARK(BM_PipelineRoundTrip5Stages)->UseRealTime();

// Replay throughput: a source that is never the bottleneck, trivial stages.
class FastSource final : public Source<BenchFrame> {
 public:
  explicit FastSource(uint64_t frames) : frames_(frames) {}
  std::string_view name() const noexcept override { return "capture"; }
  StageStatus start() noexcept override {
    next_ = 0;
    return StageStatus::kOk;
  }
  CaptureStatus capture(CaptureFrame<BenchFrame>& f) noexcept override {
    if (next_ == frames_) return CaptureStatus::kEndOfStream;
    f.payload.value = next_++;
    return CaptureStatus::kFrame;
  }

 private:
  uint64_t frames_, next_ = 0;
};

void BM_PipelineThroughput5Stages(benchmark::State& state) {
  constexpr uint64_t kFrames = 20000;
  Pipeline<BenchFrame> p;
  p.set_source(std::make_unique<FastSource>(kFrames));
  for (int i = 0; i < 4; ++i)
    p.add_stage(make_stage<BenchFrame>("s" + std::to_string(i + 1), [](Frame<BenchFrame>& f) { f.payload.value += 1; }));
  PipelineConfig c;
  c.ring_capacity = static_cast<int>(state.range(0));
  p.configure(c);
  for (auto _ : state) {
    p.start();
    p.wait();
  }
  state.SetItemsProcessed(state.iterations() * kFrames);
}
BENCHMARK(BM_PipelineThroughput5Stages)->Arg(2)->Arg(16)->UseRealTime()->Unit(benchmark::kMillisecond);

}  // namespace
