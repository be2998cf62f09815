// What a pipeline stage sees: the message that carries a frame slot between
// stage threads, the per-frame bookkeeping, and the Stage / Source interfaces
// the tracker's stages implement (capture -> edges -> palm pose -> particle
// weighting -> resampling -> output).
//
// Lifecycle of a stage (after libcamera-style apps: configure, start, run, stop):
//   configure(setup)  on the thread that calls Pipeline::configure. Size every
//                     buffer here (in the stage and in the frame slots via
//                     setup.for_each_payload); may allocate and throw.
//   start()           on the stage's own thread, once per run, before the first
//                     frame. May allocate (thread-local scratch); must not throw.
//   process(frame)    on the stage's thread, once per frame and feedback pass.
//                     Must not allocate, block on other stages, or throw;
//                     returns a status.
//   stop()            on the stage's thread after end of stream, stop() or a
//                     failure; flush files/sockets here.
// Virtual calls are per frame and stage, never per particle or pixel.
#pragma once

#include <array>
#include <cstdint>
#include <memory>
#include <string>
#include <string_view>
#include <type_traits>
#include <utility>

namespace handcap::pipeline {

// Stage 0 is the source; processing stages are 1..N; N is the output stage.
inline constexpr int kMaxStages = 16;

enum class MessageKind : uint8_t {
  kFrame = 0,        // `slot` holds a frame
  kEndOfStream = 1,  // no slot; every frame before it has been sent
};

// What travels through the rings: 8 bytes, so a ring slot is one atomic word.
// Ownership of the frame slot moves with the message.
struct Message {
  uint32_t slot = 0;
  uint16_t iteration = 0;  // pass through the feedback loop, 0-based
  MessageKind kind = MessageKind::kFrame;
  uint8_t reserved = 0;
};
static_assert(sizeof(Message) == 8);

// Per-frame bookkeeping kept by the pipeline beside each slot (steady-clock ns).
struct FrameInfo {
  uint64_t sequence = 0;   // capture order, 0-based; dropped frames use numbers too
  int64_t capture_ns = 0;  // when the frame became available (see docs/pipeline.md, "Latency")
  int64_t output_ns = 0;   // when the output stage finished it
  int64_t ready_ns = 0;    // when its last processing step ended (start of its queue wait)
  std::array<int64_t, kMaxStages> stage_end_ns{};  // end of the last pass of each stage
};

enum class StageStatus : uint8_t {
  kOk,
  kLeaveLoop,  // feedback source only: this frame is done iterating (e.g. converged)
  kFailed,     // stops the pipeline (RunStatus::kFailed); in-flight frames are discarded
};

enum class CaptureStatus : uint8_t {
  kFrame,        // the slot holds a new frame
  kEndOfStream,  // no more frames (also after interrupt()); the slot is unused
  kFailed,       // device/input error: stops the pipeline
};

// A frame as a stage sees it during one process() call. Every reference is
// borrowed for the call only.
template <typename Payload>
struct Frame {
  Payload& payload;       // the slot's buffers (owned by the pipeline's FramePool)
  const FrameInfo& info;  // sequence number and timestamps so far
  uint32_t slot;          // index of the slot (stable while the frame is in flight)
  int iteration;          // feedback pass, 0-based; 0 outside the loop
  int iterations;         // configured passes of the loop (1 when there is none)
};

// A frame slot as the source fills it.
template <typename Payload>
struct CaptureFrame {
  Payload& payload;
  uint64_t sequence;
  uint32_t slot;
  // Optional device timestamp already converted to the steady clock (ns). Left
  // at 0, the pipeline stamps the time capture() returned.
  int64_t capture_ns = 0;
};

template <typename Payload>
class StageSetup;

template <typename Payload>
class Stage {
 public:
  virtual ~Stage() = default;
  // Short name (thread name "hc-<name>", reports). Must stay valid.
  virtual std::string_view name() const noexcept = 0;
  virtual void configure(StageSetup<Payload>& setup) { (void)setup; }
  virtual StageStatus start() noexcept { return StageStatus::kOk; }
  virtual StageStatus process(Frame<Payload>& frame) noexcept = 0;
  virtual void stop() noexcept {}
};

template <typename Payload>
class Source {
 public:
  virtual ~Source() = default;
  virtual std::string_view name() const noexcept = 0;
  virtual void configure(StageSetup<Payload>& setup) { (void)setup; }
  virtual StageStatus start() noexcept { return StageStatus::kOk; }
  // Fills frame.payload with the next frame. May block until the device has
  // one (at most about a frame period); must not allocate or throw.
  virtual CaptureStatus capture(CaptureFrame<Payload>& frame) noexcept = 0;
  // Called from another thread by Pipeline::stop(): make a blocked capture()
  // return soon (kEndOfStream). Must not block. start() runs again before a
  // new run: clear the interrupted state there.
  virtual void interrupt() noexcept {}
  virtual void stop() noexcept {}
};

// A Stage made of a callable, for simple stages and tests. fn(Frame<Payload>&)
// returns StageStatus or void (= kOk); it runs inside a noexcept call.
// The callable is stored by value (no std::function, no allocation per call).
template <typename Payload, typename Fn>
class FunctionStage final : public Stage<Payload> {
 public:
  FunctionStage(std::string name, Fn fn) : name_(std::move(name)), fn_(std::move(fn)) {}
  std::string_view name() const noexcept override { return name_; }
  StageStatus process(Frame<Payload>& frame) noexcept override {
    if constexpr (std::is_void_v<std::invoke_result_t<Fn&, Frame<Payload>&>>) {
      fn_(frame);
      return StageStatus::kOk;
    } else {
      return fn_(frame);
    }
  }

 private:
  std::string name_;
  Fn fn_;
};

template <typename Payload, typename Fn>
std::unique_ptr<Stage<Payload>> make_stage(std::string name, Fn fn) {
  return std::make_unique<FunctionStage<Payload, Fn>>(std::move(name), std::move(fn));
}

}  // namespace handcap::pipeline
