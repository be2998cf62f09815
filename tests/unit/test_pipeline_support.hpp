// Simple stages for the pipeline tests (header only; not a test source itself).
#pragma once

#include <array>
#include <atomic>
#include <chrono>
#include <cstdint>
#include <thread>
#include <vector>

#include "engine/pipeline/pipeline.hpp"
#include "platform/thread/event_count.hpp"

namespace handcap::pipeline::testing {

// The test payload: fixed size, so the frame path never allocates.
struct TestFrame {
  uint64_t sequence = 0;  // written by the source
  uint64_t value = 0;     // transformed by the stages
  std::array<uint16_t, kMaxStages> passes{};  // process() calls per stage id for this frame
  uint32_t errors = 0;  // a stage saw an unexpected Frame::iteration or sequence
};

// N frames (0 = endless), optionally one per `period` (a paced camera).
class CountingSource final : public Source<TestFrame> {
 public:
  explicit CountingSource(uint64_t frames, std::chrono::microseconds period = std::chrono::microseconds(0))
      : frames_(frames), period_(period) {}
  std::string_view name() const noexcept override { return "capture"; }
  StageStatus start() noexcept override {
    next_ = 0;
    return StageStatus::kOk;
  }
  CaptureStatus capture(CaptureFrame<TestFrame>& frame) noexcept override {
    if (frames_ != 0 && next_ >= frames_) return CaptureStatus::kEndOfStream;
    if (period_.count() > 0) std::this_thread::sleep_for(period_);
    frame.payload = TestFrame{};
    frame.payload.sequence = next_++;
    if (frame.sequence != frame.payload.sequence) ++frame.payload.errors;  // pipeline and source count alike
    return CaptureStatus::kFrame;
  }
  uint64_t produced() const noexcept { return next_; }

 private:
  uint64_t frames_;
  std::chrono::microseconds period_;
  uint64_t next_ = 0;
};

// A device that never delivers a frame until interrupted.
class BlockedSource final : public Source<TestFrame> {
 public:
  std::string_view name() const noexcept override { return "blocked"; }
  CaptureStatus capture(CaptureFrame<TestFrame>&) noexcept override {
    wake_.await([&] { return interrupted_.load(std::memory_order_seq_cst); });
    return CaptureStatus::kEndOfStream;
  }
  void interrupt() noexcept override {
    interrupted_.store(true, std::memory_order_seq_cst);
    wake_.notify_all();
  }

 private:
  std::atomic<bool> interrupted_{false};
  platform::EventCount wake_;
};

struct OutputRecord {
  uint64_t sequence = 0;
  uint64_t value = 0;
  std::array<uint16_t, kMaxStages> passes{};
  uint32_t errors = 0;
  bool stamps_ordered = false;  // capture <= stage ends (in pipeline order)
};

// Output stage: records every frame into a vector reserved in configure.
class RecordingSink final : public Stage<TestFrame> {
 public:
  explicit RecordingSink(std::size_t capacity) : capacity_(capacity) {}
  std::string_view name() const noexcept override { return "output"; }
  void configure(StageSetup<TestFrame>& setup) override {
    id_ = setup.stage_id();
    records_.reserve(capacity_);
  }
  StageStatus start() noexcept override {
    records_.clear();
    stops_ = 0;
    return StageStatus::kOk;
  }
  StageStatus process(Frame<TestFrame>& frame) noexcept override {
    frame.payload.passes[static_cast<std::size_t>(id_)]++;
    if (records_.size() == records_.capacity()) return StageStatus::kOk;  // never reallocate
    OutputRecord r{frame.payload.sequence, frame.payload.value, frame.payload.passes, frame.payload.errors,
                   true};
    int64_t previous = frame.info.capture_ns;
    for (int id = 1; id < id_; ++id) {
      const int64_t end = frame.info.stage_end_ns[static_cast<std::size_t>(id)];
      r.stamps_ordered = r.stamps_ordered && end >= previous;
      previous = end;
    }
    records_.push_back(r);
    return StageStatus::kOk;
  }
  void stop() noexcept override { ++stops_; }
  const std::vector<OutputRecord>& records() const { return records_; }
  int stops() const { return stops_; }

 private:
  std::size_t capacity_;
  int id_ = 0;
  std::vector<OutputRecord> records_;
  int stops_ = 0;
};

// Counts passes per stage id and checks Frame::iteration == pass number.
inline auto counting_stage(int id, std::chrono::microseconds delay = std::chrono::microseconds(0)) {
  return [id, delay](Frame<TestFrame>& f) {
    const uint16_t pass = f.payload.passes[static_cast<std::size_t>(id)]++;
    if (f.iteration != static_cast<int>(pass)) f.payload.errors++;
    f.payload.value = f.payload.value * 31 + static_cast<uint64_t>(id);
    if (delay.count() > 0) std::this_thread::sleep_for(delay);
  };
}

}  // namespace handcap::pipeline::testing
