// Where the tracker hands each frame's result: the one interface between the
// engine and its outputs. The engine calls it and never includes an output;
// the CSV, overlay video, UDP and MQTT outputs implement it in platform/sinks
// (platform/sinks/result_writer.hpp), a library's user may implement their own.
//
// Contract: write() is called once per frame, in frame order, from one thread
// at a time (the sequential loop's, or the pipeline's output stage), once per
// frame per pass through the input; `image` is the frame as tracked (grey),
// null when the frame was unusable. It must not block on a consumer, and it
// returns false once the sink has failed for good (a full disk, a closed
// pipe), which ends the run with an output error; losses a live consumer may
// have (a datagram not sent, a broker away) are the sink's to count, not a
// failure. flush() is called at the end of a pipelined run.
#pragma once

#include "engine/tracker/hand_tracker.hpp"
#include "kernels/image/grey_image.hpp"

namespace handcap {

class ResultSink {
 public:
  virtual ~ResultSink() = default;
  virtual bool write(const FrameResult& result, const kernels::GreyView* image, double latency_ms) noexcept = 0;
  virtual bool flush() noexcept { return true; }
};

}  // namespace handcap
