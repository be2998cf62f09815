// Pipeline behaviour with simple stage functions: replay never drops, live
// drops the oldest, end of stream flushes, stop() is bounded, the feedback
// loop runs the configured passes, a stateful stage chain gives the same
// results as a plain loop, failures stop the run, bad configs are refused.
#include <chrono>
#include <cstdint>
#include <memory>
#include <thread>
#include <vector>

#include <gtest/gtest.h>

#include "engine/pipeline/pipeline.hpp"
#include "tests/unit/test_pipeline_support.hpp"

using namespace handcap::pipeline;
using namespace handcap::pipeline::testing;
using namespace std::chrono_literals;

namespace {

// source -> stages with the given delays -> RecordingSink; returns the sink.
RecordingSink* build(Pipeline<TestFrame>& p, std::unique_ptr<Source<TestFrame>> source,
                     const std::vector<std::chrono::microseconds>& delays, std::size_t records) {
  p.set_source(std::move(source));
  for (std::size_t i = 0; i < delays.size(); ++i) {
    const int id = static_cast<int>(i) + 1;
    p.add_stage(make_stage<TestFrame>("s" + std::to_string(id), counting_stage(id, delays[i])));
  }
  auto sink = std::make_unique<RecordingSink>(records);
  RecordingSink* raw = sink.get();
  p.add_stage(std::move(sink));
  return raw;
}

}  // namespace

TEST(PipelineReplay, SlowStageFastSourceOutputsEveryFrameInOrder) {
  constexpr uint64_t kFrames = 60;
  Pipeline<TestFrame> p;
  RecordingSink* sink = build(p, std::make_unique<CountingSource>(kFrames), {0us, 1000us, 0us}, kFrames);
  PipelineConfig c;
  c.policy = OverloadPolicy::kReplay;
  c.ring_capacity = 2;
  p.configure(c);
  p.start();
  ASSERT_TRUE(p.wait_for(30s));
  EXPECT_EQ(p.status(), RunStatus::kCompleted);
  const auto& out = sink->records();
  ASSERT_EQ(out.size(), kFrames);
  for (uint64_t i = 0; i < kFrames; ++i) {
    EXPECT_EQ(out[i].sequence, i);
    EXPECT_EQ(out[i].errors, 0u);
  }
  const PipelineReport r = p.report();
  EXPECT_EQ(r.frames_in, kFrames);
  EXPECT_EQ(r.frames_out, kFrames);
  EXPECT_EQ(r.frames_dropped, 0u);
  // The fast source was blocked by back-pressure: 60 frames through a ring
  // of 2 in front of a 1 ms stage. (The longest wait, not the median: on a
  // loaded machine a descheduled source finds the ring free more often.)
  EXPECT_GT(r.stages[0].queue_wait.max_ns, 100'000);
}

TEST(PipelineLive, DropsTheOldestWaitingFramesAndCountsThem) {
  constexpr uint64_t kFrames = 150;
  Pipeline<TestFrame> p;
  // A camera at 5000 fps in front of a 2 ms stage.
  RecordingSink* sink = build(p, std::make_unique<CountingSource>(kFrames, 200us), {2000us}, kFrames);
  PipelineConfig c;
  c.policy = OverloadPolicy::kLive;
  c.ring_capacity = 2;
  p.configure(c);
  p.start();
  ASSERT_TRUE(p.wait_for(30s));
  EXPECT_EQ(p.status(), RunStatus::kCompleted);
  const PipelineReport r = p.report();
  const auto& out = sink->records();
  EXPECT_EQ(r.frames_in, kFrames);
  EXPECT_EQ(r.frames_out, out.size());
  EXPECT_EQ(r.frames_dropped, r.frames_in - r.frames_out);
  EXPECT_GT(r.frames_dropped, kFrames / 2) << "the stage is 10x slower than the camera";
  for (std::size_t i = 1; i < out.size(); ++i) EXPECT_LT(out[i - 1].sequence, out[i].sequence);
  // Drop-oldest keeps the newest: the last ring_capacity frames captured are
  // never evicted (a drop-newest policy would lose exactly these).
  ASSERT_GE(out.size(), 2u);
  EXPECT_EQ(out[out.size() - 1].sequence, kFrames - 1);
  EXPECT_EQ(out[out.size() - 2].sequence, kFrames - 2);
}

TEST(PipelineEndOfStream, FlushesEveryStageBeforeItStops) {
  constexpr uint64_t kFrames = 200;
  struct Tally {
    std::array<uint64_t, kMaxStages> processed{};
    std::array<uint64_t, kMaxStages> processed_at_stop{};
  };
  Tally tally;
  class TallyStage final : public Stage<TestFrame> {
   public:
    TallyStage(int id, Tally& t) : id_(id), t_(t) {}
    std::string_view name() const noexcept override { return "tally"; }
    StageStatus process(Frame<TestFrame>& f) noexcept override {
      ++t_.processed[static_cast<std::size_t>(id_)];
      f.payload.value += static_cast<uint64_t>(id_);
      if (f.payload.sequence % 7 == static_cast<uint64_t>(id_)) std::this_thread::sleep_for(100us);
      return StageStatus::kOk;
    }
    void stop() noexcept override { t_.processed_at_stop[static_cast<std::size_t>(id_)] = t_.processed[static_cast<std::size_t>(id_)]; }

   private:
    int id_;
    Tally& t_;
  };
  Pipeline<TestFrame> p;
  p.set_source(std::make_unique<CountingSource>(kFrames));
  for (int id = 1; id <= 4; ++id) p.add_stage(std::make_unique<TallyStage>(id, tally));
  auto sink = std::make_unique<RecordingSink>(kFrames);
  RecordingSink* out = sink.get();
  p.add_stage(std::move(sink));
  p.configure(PipelineConfig{});
  p.start();
  ASSERT_TRUE(p.wait_for(30s));
  EXPECT_EQ(p.status(), RunStatus::kCompleted);
  for (int id = 1; id <= 4; ++id) {
    EXPECT_EQ(tally.processed[static_cast<std::size_t>(id)], kFrames) << "stage " << id;
    EXPECT_EQ(tally.processed_at_stop[static_cast<std::size_t>(id)], kFrames) << "stop() before the last frame, stage " << id;
  }
  ASSERT_EQ(out->records().size(), kFrames);
  EXPECT_EQ(out->stops(), 1);
  for (uint64_t i = 0; i < kFrames; ++i) EXPECT_EQ(out->records()[i].value, 1u + 2 + 3 + 4);
}

TEST(PipelineStop, MidStreamEndsWithinABoundAndOutputsWhatWasInFlight) {
  // Idle stages asleep, and idle stages polling while frames are in flight.
  for (const int64_t idle_spin_ns : {int64_t{0}, int64_t{3'600'000'000'000}}) {
    SCOPED_TRACE(idle_spin_ns);
    Pipeline<TestFrame> p;
    RecordingSink* sink = build(p, std::make_unique<CountingSource>(0 /* endless */), {0us, 2000us, 0us}, 100000);
    PipelineConfig c;
    c.idle_spin_ns = idle_spin_ns;
    p.configure(c);
    p.start();
    std::this_thread::sleep_for(50ms);
    const auto t0 = std::chrono::steady_clock::now();
    p.stop();
    ASSERT_TRUE(p.wait_for(10s)) << "stop() did not end the run";
    const double seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
    EXPECT_EQ(p.status(), RunStatus::kStopped);
    const PipelineReport r = p.report();
    EXPECT_GT(r.frames_out, 0u);
    EXPECT_EQ(r.frames_out, r.frames_in) << "replay: every captured frame is flushed to the output";
    EXPECT_EQ(sink->records().size(), r.frames_out);
    // In flight at most: every ring full and every stage busy (a few frames) x 2 ms.
    EXPECT_LT(seconds, 1.0);
  }
}

TEST(PipelineStop, InterruptsACaptureBlockedOnTheDevice) {
  // With no frame in flight, polling stages sleep too: stop() must wake them.
  for (const int64_t idle_spin_ns : {int64_t{0}, int64_t{3'600'000'000'000}}) {
    SCOPED_TRACE(idle_spin_ns);
    Pipeline<TestFrame> p;
    build(p, std::make_unique<BlockedSource>(), {0us}, 16);
    PipelineConfig c;
    c.idle_spin_ns = idle_spin_ns;
    p.configure(c);
    p.start();
    std::this_thread::sleep_for(20ms);
    EXPECT_FALSE(p.wait_for(1ms));
    p.stop();
    ASSERT_TRUE(p.wait_for(10s));
    EXPECT_EQ(p.status(), RunStatus::kStopped);
    EXPECT_EQ(p.report().frames_in, 0u);
  }
}

TEST(PipelineFeedback, RunsTheConfiguredPassesPerFrame) {
  for (int window : {1, 3}) {
    constexpr uint64_t kFrames = 120;
    constexpr int kIterations = 3;
    Pipeline<TestFrame> p;
    // ids: 1 edges, 2 pose, 3 weighting, 4 resampling, 5 output; loop 4 -> 2.
    RecordingSink* sink = build(p, std::make_unique<CountingSource>(kFrames), {0us, 50us, 0us, 20us}, kFrames);
    PipelineConfig c;
    c.feedback = FeedbackEdge{4, 2, kIterations};
    if (window > 1) c.section = SequentialSection{2, 4, window};
    p.configure(c);
    p.start();
    ASSERT_TRUE(p.wait_for(30s));
    EXPECT_EQ(p.status(), RunStatus::kCompleted);
    const auto& out = sink->records();
    ASSERT_EQ(out.size(), kFrames) << "window " << window;
    for (uint64_t i = 0; i < kFrames; ++i) {
      EXPECT_EQ(out[i].sequence, i) << "fixed passes keep the order";
      EXPECT_EQ(out[i].errors, 0u) << "iteration numbers 0, 1, 2 in order";
      EXPECT_EQ(out[i].passes[1], 1);
      EXPECT_EQ(out[i].passes[2], kIterations);
      EXPECT_EQ(out[i].passes[3], kIterations);
      EXPECT_EQ(out[i].passes[4], kIterations);
    }
    const PipelineReport r = p.report();
    EXPECT_EQ(r.stages[2].invocations, kFrames * kIterations);
    EXPECT_EQ(r.stages[5].invocations, kFrames);
  }
}

TEST(PipelineFeedback, LoopSourceMayLeaveEarly) {
  constexpr uint64_t kFrames = 50;
  Pipeline<TestFrame> p;
  p.set_source(std::make_unique<CountingSource>(kFrames));
  p.add_stage(make_stage<TestFrame>("pose", counting_stage(1)));
  // Converges after 2 passes on even frames, uses all 4 on odd ones.
  p.add_stage(make_stage<TestFrame>("resample", [](Frame<TestFrame>& f) {
    counting_stage(2)(f);
    return (f.payload.sequence % 2 == 0 && f.iteration == 1) ? StageStatus::kLeaveLoop : StageStatus::kOk;
  }));
  auto sink = std::make_unique<RecordingSink>(kFrames);
  RecordingSink* out = sink.get();
  p.add_stage(std::move(sink));
  PipelineConfig c;
  c.feedback = FeedbackEdge{2, 1, 4};
  p.configure(c);
  p.start();
  ASSERT_TRUE(p.wait_for(30s));
  ASSERT_EQ(out->records().size(), kFrames);
  for (const OutputRecord& r : out->records()) {
    const int want = r.sequence % 2 == 0 ? 2 : 4;
    EXPECT_EQ(r.passes[1], want) << r.sequence;
    EXPECT_EQ(r.passes[2], want) << r.sequence;
  }
}

// The tracker's shape: pose (2) reads the filter state that resampling (4)
// wrote for the previous frame; weighting (3) keeps its own state; two passes
// per frame. Through the pipeline the results must equal a plain loop calling
// the same functions in frame order.
namespace {
struct TrackerLikeState {
  uint64_t prior = 0x9e3779b97f4a7c15ull;  // "particle set" written by resampling, read by pose
  uint64_t weighting_memory = 1;           // weighting's private running state
};
uint64_t mix(uint64_t x) {
  x ^= x >> 33;
  x *= 0xff51afd7ed558ccdull;
  x ^= x >> 33;
  return x;
}
void edges_fn(TestFrame& f) { f.value = mix(f.sequence + 1); }
void pose_fn(TestFrame& f, int it, const TrackerLikeState& s) { f.value = mix(f.value ^ s.prior) + static_cast<uint64_t>(it); }
void weighting_fn(TestFrame& f, TrackerLikeState& s) {
  s.weighting_memory = mix(s.weighting_memory + f.value);
  f.value ^= s.weighting_memory;
}
void resample_fn(TestFrame& f, int it, TrackerLikeState& s) {
  s.prior = mix(s.prior ^ f.value ^ static_cast<uint64_t>(it));
  f.value += s.prior;
}
}  // namespace

TEST(PipelineSection, StatefulChainMatchesAPlainLoop) {
  constexpr uint64_t kFrames = 300;
  constexpr int kIterations = 2;
  // Reference: one thread, frame after frame.
  std::vector<uint64_t> expected;
  {
    TrackerLikeState s;
    for (uint64_t seq = 0; seq < kFrames; ++seq) {
      TestFrame f;
      f.sequence = seq;
      edges_fn(f);
      for (int it = 0; it < kIterations; ++it) {
        pose_fn(f, it, s);
        weighting_fn(f, s);
        resample_fn(f, it, s);
      }
      expected.push_back(f.value);
    }
  }
  // Stages that sleep at once when idle, and stages that poll first
  // (PipelineConfig::idle_spin_ns): the same results either way.
  for (const int64_t idle_spin_ns : {int64_t{0}, int64_t{2'000'000}}) {
    SCOPED_TRACE(idle_spin_ns);
    TrackerLikeState state;  // shared by the pose and resampling threads; the section orders them
    Pipeline<TestFrame> p;
    p.set_source(std::make_unique<CountingSource>(kFrames));
    p.add_stage(make_stage<TestFrame>("edges", [](Frame<TestFrame>& f) { edges_fn(f.payload); }));
    const int pose = p.add_stage(make_stage<TestFrame>("pose", [&](Frame<TestFrame>& f) { pose_fn(f.payload, f.iteration, state); }));
    p.add_stage(make_stage<TestFrame>("weighting", [&](Frame<TestFrame>& f) { weighting_fn(f.payload, state); }));
    const int resample = p.add_stage(
        make_stage<TestFrame>("resample", [&](Frame<TestFrame>& f) { resample_fn(f.payload, f.iteration, state); }));
    auto sink = std::make_unique<RecordingSink>(kFrames);
    RecordingSink* out = sink.get();
    p.add_stage(std::move(sink));
    PipelineConfig c;
    c.feedback = FeedbackEdge{resample, pose, kIterations};
    c.section = SequentialSection{pose, resample, 1};
    c.ring_capacity = 3;
    c.idle_spin_ns = idle_spin_ns;
    p.configure(c);
    for (int run = 0; run < 2; ++run) {  // a finished pipeline can run again
      state = TrackerLikeState{};
      p.start();
      ASSERT_TRUE(p.wait_for(30s));
      ASSERT_EQ(p.status(), RunStatus::kCompleted);
      ASSERT_EQ(out->records().size(), kFrames);
      for (uint64_t i = 0; i < kFrames; ++i) ASSERT_EQ(out->records()[i].value, expected[i]) << "frame " << i << " run " << run;
      EXPECT_EQ(p.report().frames_out, kFrames) << "counters reset between runs";
    }
  }
}

TEST(PipelineFailure, AFailingStageEndsTheRunAndNamesTheStage) {
  Pipeline<TestFrame> p;
  p.set_source(std::make_unique<CountingSource>(0 /* endless */));
  p.add_stage(make_stage<TestFrame>("fine", counting_stage(1)));
  p.add_stage(make_stage<TestFrame>("broken", [](Frame<TestFrame>& f) {
    return f.payload.sequence == 10 ? StageStatus::kFailed : StageStatus::kOk;
  }));
  auto sink = std::make_unique<RecordingSink>(100);
  RecordingSink* out = sink.get();
  p.add_stage(std::move(sink));
  p.configure(PipelineConfig{});
  p.start();
  ASSERT_TRUE(p.wait_for(10s));
  EXPECT_EQ(p.status(), RunStatus::kFailed);
  const PipelineReport r = p.report();
  EXPECT_EQ(r.failed_stage, "broken");
  EXPECT_LE(r.frames_out, 10u);
  EXPECT_EQ(out->stops(), 1) << "stop() runs after a failure too";
}

TEST(PipelineConfigCheck, RefusesInconsistentConfigurations) {
  const auto configure = [](const PipelineConfig& c) {
    Pipeline<TestFrame> p;
    build(p, std::make_unique<CountingSource>(1), {0us, 0us, 0us}, 1);  // stages 1..4
    p.configure(c);
  };
  PipelineConfig ok;
  EXPECT_NO_THROW(configure(ok));
  PipelineConfig c = ok;
  c.ring_capacity = 0;
  EXPECT_THROW(configure(c), std::invalid_argument);
  c = ok;
  c.feedback = FeedbackEdge{2, 3, 2};  // forward, not back
  EXPECT_THROW(configure(c), std::invalid_argument);
  c = ok;
  c.feedback = FeedbackEdge{3, 2, 0};
  EXPECT_THROW(configure(c), std::invalid_argument);
  c = ok;
  c.feedback = FeedbackEdge{4, 2, 2};
  c.section = SequentialSection{3, 4, 1};  // does not contain the loop
  EXPECT_THROW(configure(c), std::invalid_argument);
  c = ok;
  c.section = SequentialSection{2, 9, 1};
  EXPECT_THROW(configure(c), std::invalid_argument);
  c = ok;
  c.arena_threads = 0;
  EXPECT_THROW(configure(c), std::invalid_argument);
  Pipeline<TestFrame> no_source;
  no_source.add_stage(make_stage<TestFrame>("x", counting_stage(1)));
  EXPECT_THROW(no_source.configure(ok), std::invalid_argument);
}

TEST(PipelineReportCheck, TimestampsHistogramsAndCountsAgree) {
  constexpr uint64_t kFrames = 80;
  Pipeline<TestFrame> p;
  RecordingSink* sink = build(p, std::make_unique<CountingSource>(kFrames, 100us), {0us, 200us, 0us, 0us}, kFrames);
  p.configure(PipelineConfig{});
  p.start();
  ASSERT_TRUE(p.wait_for(30s));
  const PipelineReport r = p.report();
  ASSERT_EQ(r.stages.size(), 6u);
  EXPECT_EQ(r.stages[0].name, "capture");
  EXPECT_EQ(r.stages[5].name, "output");
  for (const StageReport& s : r.stages) EXPECT_EQ(s.invocations, kFrames) << s.name;
  EXPECT_EQ(r.end_to_end.count, kFrames);
  // Stage 2 sleeps 200 us per frame: its service time and the end-to-end latency reflect it.
  EXPECT_GE(r.stages[2].service.p50_ns, 200'000);
  EXPECT_GE(r.end_to_end.min_ns, r.stages[2].service.min_ns);
  EXPECT_LE(r.end_to_end.p50_ns, r.end_to_end.p99_ns);
  EXPECT_LE(r.end_to_end.p99_ns, r.end_to_end.max_ns);
  EXPECT_GT(r.frames_per_second, 0.0);
  EXPECT_LT(r.frames_per_second, 1e6 / 200.0 * 1.01) << "cannot beat the slowest stage";
  for (const OutputRecord& o : sink->records()) EXPECT_TRUE(o.stamps_ordered) << o.sequence;
  const std::string text = format_report(r);
  EXPECT_NE(text.find("capture"), std::string::npos);
  EXPECT_NE(text.find("s2"), std::string::npos);
  EXPECT_NE(text.find("end-to-end"), std::string::npos);
}
