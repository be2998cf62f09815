// Zero allocations per frame in steady state, for the whole pipeline (every
// thread, rings, pool, histograms, feedback loop, TBB arena), measured with a
// counting allocator.
//
// Plain builds: this translation unit replaces the global operator new/delete
// of the whole test binary (all forms) with malloc-backed versions that count
// calls in a thread-safe counter, and interposes glibc's malloc / calloc /
// realloc / memalign family (forwarding to __libc_*), so C-level allocations
// are counted too. Sanitizer builds: the sanitizer runtime owns malloc and
// operator new, so the count comes from its allocation hook instead (which
// sees both). Not seen either way: memory that TBB's scalable allocator
// (libtbbmalloc, mmap-backed) hands to TBB's own task pools.
#include <algorithm>
#include <atomic>
#include <cerrno>
#include <cstdint>
#include <cstdlib>
#include <memory>
#include <new>
#include <vector>

#include <gtest/gtest.h>
#include <tbb/blocked_range.h>
#include <tbb/parallel_for.h>

#include "engine/pipeline/pipeline.hpp"

namespace {
constinit std::atomic<uint64_t> g_new_calls{0};     // operator new (plain builds) or every allocation (sanitizers)
constinit std::atomic<uint64_t> g_malloc_calls{0};  // malloc family (plain glibc builds)
}  // namespace

#if defined(__SANITIZE_ADDRESS__) || defined(__SANITIZE_THREAD__)
// From sanitizer_common (exported by libasan/libtsan; GCC ships no header for it).
extern "C" int __sanitizer_install_malloc_and_free_hooks(void (*malloc_hook)(const volatile void*, std::size_t),
                                                         void (*free_hook)(const volatile void*));
namespace {
void count_allocation(const volatile void*, std::size_t) { g_new_calls.fetch_add(1, std::memory_order_relaxed); }
void ignore_free(const volatile void*) {}
const int g_hooks_installed = __sanitizer_install_malloc_and_free_hooks(count_allocation, ignore_free);
}  // namespace
#else
#if defined(__GLIBC__)
#define HANDCAP_COUNT_MALLOC 1
extern "C" {
void* __libc_malloc(std::size_t);
void* __libc_calloc(std::size_t, std::size_t);
void* __libc_realloc(void*, std::size_t);
void* __libc_memalign(std::size_t, std::size_t);

void* malloc(std::size_t n) {
  g_malloc_calls.fetch_add(1, std::memory_order_relaxed);
  return __libc_malloc(n);
}
void* calloc(std::size_t count, std::size_t n) {
  g_malloc_calls.fetch_add(1, std::memory_order_relaxed);
  return __libc_calloc(count, n);
}
void* realloc(void* p, std::size_t n) {
  g_malloc_calls.fetch_add(1, std::memory_order_relaxed);
  return __libc_realloc(p, n);
}
void* memalign(std::size_t alignment, std::size_t n) {
  g_malloc_calls.fetch_add(1, std::memory_order_relaxed);
  return __libc_memalign(alignment, n);
}
void* aligned_alloc(std::size_t alignment, std::size_t n) {
  g_malloc_calls.fetch_add(1, std::memory_order_relaxed);
  return __libc_memalign(alignment, n);
}
int posix_memalign(void** out, std::size_t alignment, std::size_t n) {
  if (alignment < sizeof(void*) || (alignment & (alignment - 1)) != 0) return EINVAL;
  g_malloc_calls.fetch_add(1, std::memory_order_relaxed);
  void* p = __libc_memalign(alignment, n);
  if (p == nullptr) return ENOMEM;
  *out = p;
  return 0;
}
}  // extern "C"
#endif  // __GLIBC__

namespace {
void* counted_new(std::size_t n) noexcept {
  g_new_calls.fetch_add(1, std::memory_order_relaxed);
  return std::malloc(n == 0 ? 1 : n);
}
void* counted_new_aligned(std::size_t n, std::align_val_t alignment) noexcept {
  g_new_calls.fetch_add(1, std::memory_order_relaxed);
  void* p = nullptr;
  const auto a = std::max(static_cast<std::size_t>(alignment), sizeof(void*));
  return posix_memalign(&p, a, n == 0 ? 1 : n) == 0 ? p : nullptr;
}
}  // namespace

void* operator new(std::size_t n) {
  if (void* p = counted_new(n)) return p;
  throw std::bad_alloc();
}
void* operator new[](std::size_t n) {
  if (void* p = counted_new(n)) return p;
  throw std::bad_alloc();
}
void* operator new(std::size_t n, const std::nothrow_t&) noexcept { return counted_new(n); }
void* operator new[](std::size_t n, const std::nothrow_t&) noexcept { return counted_new(n); }
void* operator new(std::size_t n, std::align_val_t a) {
  if (void* p = counted_new_aligned(n, a)) return p;
  throw std::bad_alloc();
}
void* operator new[](std::size_t n, std::align_val_t a) {
  if (void* p = counted_new_aligned(n, a)) return p;
  throw std::bad_alloc();
}
void* operator new(std::size_t n, std::align_val_t a, const std::nothrow_t&) noexcept { return counted_new_aligned(n, a); }
void* operator new[](std::size_t n, std::align_val_t a, const std::nothrow_t&) noexcept { return counted_new_aligned(n, a); }
void operator delete(void* p) noexcept { std::free(p); }
void operator delete[](void* p) noexcept { std::free(p); }
void operator delete(void* p, std::size_t) noexcept { std::free(p); }
void operator delete[](void* p, std::size_t) noexcept { std::free(p); }
void operator delete(void* p, const std::nothrow_t&) noexcept { std::free(p); }
void operator delete[](void* p, const std::nothrow_t&) noexcept { std::free(p); }
void operator delete(void* p, std::align_val_t) noexcept { std::free(p); }
void operator delete[](void* p, std::align_val_t) noexcept { std::free(p); }
void operator delete(void* p, std::size_t, std::align_val_t) noexcept { std::free(p); }
void operator delete[](void* p, std::size_t, std::align_val_t) noexcept { std::free(p); }
void operator delete(void* p, std::align_val_t, const std::nothrow_t&) noexcept { std::free(p); }
void operator delete[](void* p, std::align_val_t, const std::nothrow_t&) noexcept { std::free(p); }
#endif  // sanitizers

using namespace handcap::pipeline;

namespace {

uint64_t allocations() {
  return g_new_calls.load(std::memory_order_relaxed) + g_malloc_calls.load(std::memory_order_relaxed);
}

void* volatile g_sink = nullptr;  // keeps the compiler from eliding the probe allocations

// Buffers sized in configure, as the tracker's frames will be.
struct AllocFrame {
  uint64_t sequence = 0;
  std::vector<float> image;    // "grey image"
  std::vector<float> edges;    // "edge maps"
  std::vector<double> weights; // "particle weights"
  double estimate = 0.0;
};
constexpr int kPixels = 64 * 48;
constexpr int kParticles = 2048;

class FillSource final : public Source<AllocFrame> {
 public:
  std::string_view name() const noexcept override { return "capture"; }
  CaptureStatus capture(CaptureFrame<AllocFrame>& f) noexcept override {
    f.payload.sequence = f.sequence;
    for (int i = 0; i < kPixels; ++i) f.payload.image[static_cast<std::size_t>(i)] = static_cast<float>((f.sequence + static_cast<uint64_t>(i)) % 251);
    f.payload.estimate = 0.0;
    return CaptureStatus::kFrame;
  }
};

class WeightingStage final : public Stage<AllocFrame> {
 public:
  std::string_view name() const noexcept override { return "weighting"; }
  void configure(StageSetup<AllocFrame>& setup) override { arena_ = &setup.arena(); }
  StageStatus process(Frame<AllocFrame>& f) noexcept override {
    AllocFrame& p = f.payload;
    arena_->execute([&] {
      tbb::parallel_for(tbb::blocked_range<int>(0, kParticles, 256), [&](const tbb::blocked_range<int>& r) {
        for (int i = r.begin(); i < r.end(); ++i)
          p.weights[static_cast<std::size_t>(i)] = p.edges[static_cast<std::size_t>(i % kPixels)] * (1.0 + p.estimate) + i;
      });
    });
    return StageStatus::kOk;
  }

 private:
  tbb::task_arena* arena_ = nullptr;  // borrowed from the pipeline
};

// Output stage: reads the allocation counter at two output counts.
class MeteringSink final : public Stage<AllocFrame> {
 public:
  MeteringSink(uint64_t warmup, uint64_t measured) : warmup_(warmup), measured_(measured) {}
  std::string_view name() const noexcept override { return "output"; }
  StageStatus process(Frame<AllocFrame>& f) noexcept override {
    checksum_ += f.payload.estimate;
    if (outputs_ == warmup_) at_begin_ = allocations();
    if (outputs_ == warmup_ + measured_) at_end_ = allocations();
    ++outputs_;
    return StageStatus::kOk;
  }
  uint64_t outputs_ = 0, at_begin_ = 0, at_end_ = 0;
  double checksum_ = 0;

 private:
  uint64_t warmup_, measured_;
};

}  // namespace

TEST(PipelineAlloc, CounterSeesAllocations) {
#if defined(__SANITIZE_ADDRESS__) || defined(__SANITIZE_THREAD__)
  ASSERT_NE(g_hooks_installed, 0) << "the sanitizer refused the allocation hook";
#endif
  const uint64_t before = g_new_calls.load();
  g_sink = ::operator new(24);
  ::operator delete(g_sink);
  g_sink = new std::vector<int>(100);
  delete static_cast<std::vector<int>*>(g_sink);
  EXPECT_GE(g_new_calls.load() - before, 3u);
#ifdef HANDCAP_COUNT_MALLOC
  const uint64_t before_malloc = g_malloc_calls.load();
  g_sink = std::malloc(40);
  std::free(g_sink);
  EXPECT_GE(g_malloc_calls.load() - before_malloc, 1u);
#endif
}

TEST(PipelineAlloc, ZeroAllocationsPerFrameInSteadyState) {
  constexpr uint64_t kWarmup = 50, kMeasured = 500;
  for (OverloadPolicy policy : {OverloadPolicy::kReplay, OverloadPolicy::kLive}) {
    Pipeline<AllocFrame> p;
    p.set_source(std::make_unique<FillSource>());
    p.add_stage(make_stage<AllocFrame>("edges", [](Frame<AllocFrame>& f) {
      for (int i = 0; i < kPixels; ++i)
        f.payload.edges[static_cast<std::size_t>(i)] = f.payload.image[static_cast<std::size_t>(i)] * 0.5f + static_cast<float>(i % 7);
    }));
    const int pose = p.add_stage(make_stage<AllocFrame>("pose", [](Frame<AllocFrame>& f) {
      f.payload.estimate += f.payload.edges[static_cast<std::size_t>(f.iteration)] * 1e-3;
    }));
    p.add_stage(std::make_unique<WeightingStage>());
    const int resample = p.add_stage(make_stage<AllocFrame>("resample", [](Frame<AllocFrame>& f) {
      double sum = 0;
      for (double w : f.payload.weights) sum += w;
      f.payload.estimate = sum / kParticles * 1e-6;
    }));
    auto sink = std::make_unique<MeteringSink>(kWarmup, kMeasured);
    MeteringSink* meter = sink.get();
    p.add_stage(std::move(sink));
    PipelineConfig c;
    c.policy = policy;
    c.feedback = FeedbackEdge{resample, pose, 2};
#if defined(__SANITIZE_THREAD__)
    c.arena_threads = 1;  // TBB is not instrumented: its workers' hand-offs look like races to TSan
#else
    c.arena_threads = 2;
#endif
    p.configure(c, [](AllocFrame& f) {
      f.image.assign(kPixels, 0.f);
      f.edges.assign(kPixels, 0.f);
      f.weights.assign(kParticles, 0.0);
    });
    // Run until the measurement window is over, then stop (flushes).
    p.start();
    while (p.counters().frames_out <= kWarmup + kMeasured) std::this_thread::sleep_for(std::chrono::milliseconds(2));
    p.stop();
    ASSERT_TRUE(p.wait_for(std::chrono::seconds(30)));
    ASSERT_EQ(p.status(), RunStatus::kStopped);
    ASSERT_GT(meter->outputs_, kWarmup + kMeasured);
    EXPECT_EQ(meter->at_end_ - meter->at_begin_, 0u)
        << (policy == OverloadPolicy::kLive ? "live" : "replay") << ": allocations during " << kMeasured << " frames";
    if (policy == OverloadPolicy::kReplay) {
      EXPECT_EQ(p.report().frames_dropped, 0u);
    }
  }
}
