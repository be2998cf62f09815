// handcap track: capture hand motion from a sequence folder or any source.
#include <cstring>

#include <fmt/format.h>
#include <spdlog/spdlog.h>

#include "apps/handcap/command.hpp"
#include "apps/handcap/tracker_options.hpp"
#include "engine/space/configuration_space.hpp"
#include "engine/tracker/track_loop.hpp"
#include "engine/tracker/tracking_pipeline.hpp"
#include "platform/terminal/signals.hpp"
#include "platform/errors.hpp"
#include "platform/terminal/progress.hpp"

namespace handcap::app {
namespace {

struct TrackArgs {
  std::string input, source, hand, init, out = "-", overlay, pose_from, udp;
  TrackerCliOptions tracker;
  bool sequential = false;
  double stall_timeout_s = 10.0;
  int spin_us = PipelineRunOptions::kAutoSpin;
  PinThreads pin = PinThreads::kAuto;
};

int run_track(TrackArgs& a) {
  const std::string input = a.source.empty() ? a.input : a.source;
  if (input.empty()) throw CLI::ValidationError("SEQ_DIR", "give a sequence folder or --source SPEC");
  TrackInput in = open_track_input(input, a.hand, a.init);
  TrackOptions opts;
  a.tracker.apply(opts);
  opts.stall_timeout_ms = static_cast<int>(a.stall_timeout_s * 1000.0 + 0.5);
  std::vector<PoseRecord> given;
  if (!a.pose_from.empty()) {
    given = read_pose_csv(a.pose_from);
    opts.given_poses = &given;
  }
  ResultWriter writer;
  writer.open(a.out, a.overlay, in.model, in.info.width, in.info.height, in.info.fps);
  if (!a.udp.empty()) {
    writer.add_udp(a.udp);
    spdlog::info("sending one JSON line per frame to udp {}", writer.udp_peer());
  }
  platform::Progress progress("track", in.info.frame_count > 0 ? in.info.frame_count : 0);
  opts.progress = [&](long long done, long long) { progress.update(done); };
  platform::install_stop_signals();
  opts.stop_requested = [] { return platform::stop_signalled(); };
  TrackSummary s;
  if (a.sequential) {
    s = track_sequential(in, a.tracker.space(), opts, writer);
  } else {
    PipelineRunOptions run;
    run.writer = &writer;
    run.policy = in.info.live ? pipeline::OverloadPolicy::kLive : pipeline::OverloadPolicy::kReplay;
    run.idle_spin_us = a.spin_us;
    run.pin = a.pin;
    const PipelineRunResult r = track_pipelined(in, a.tracker.space(), opts, run);
    s = r.summary;
    if (r.report.frames_dropped > 0) spdlog::warn("{} frames dropped (live source faster than the tracker)", r.report.frames_dropped);
    spdlog::debug("\n{}", pipeline::format_report(r.report));
  }
  progress.finish();
  const bool closed = writer.close();
  if (!a.udp.empty()) {
    const auto& u = writer.udp_stats();
    // Lost datagrams are the consumer's loss, not an output error (udp_sink.hpp).
    if (u.failed + u.oversized > 0)
      spdlog::warn("udp {}: {} datagrams sent, {} not sent{}", writer.udp_peer(), u.sent, u.failed + u.oversized,
                   u.failed > 0 ? std::string(" (last: ") + std::strerror(u.last_errno) + ")" : std::string());
    else
      spdlog::debug("udp {}: {} datagrams sent", writer.udp_peer(), u.sent);
  }
  spdlog::info("{} frames: {} ok, {} lost, {} no hand, {} bad; {:.2f} ms per frame (max {:.2f}), {:.1f} s", s.frames,
               s.ok, s.lost, s.no_hand, s.bad, s.track_ms_mean, s.track_ms_max, s.wall_seconds);
  if (!s.output_ok || !closed) throw OutputError(writer.error_message());
  if (s.interrupted) return exit_code::kInterrupted;
  // Every row read before is written and flushed (writer.close() above); the
  // device failure is still the run's outcome.
  if (s.device_lost)
    throw DeviceError(fmt::format("{}: device lost after {} frames (their rows are written)", input, s.frames));
  if (s.stalled)
    throw DeviceError(fmt::format("{}: no frame for {:g} s, gave up after {} frames (their rows are written)", input,
                                  a.stall_timeout_s, s.frames));
  return exit_code::kOk;
}

const RegisterCommand reg(
    "track", "Track hand pose and finger joint angles through a sequence or a camera",
    [](CLI::App& sub) -> RunFn {
      auto a = std::make_shared<TrackArgs>();
      sub.add_option("SEQ_DIR", a->input, "Sequence folder (sequence.json)");
      sub.add_option("--source", a->source, "Source spec instead: dir:PATTERN, file:VIDEO, v4l2:/dev/videoN, libcamera[:ID]");
      sub.add_option("--hand", a->hand, "hand.json (default: the sequence's, else the built-in model)");
      sub.add_option("--init", a->init, "Initial state CSV (default: the sequence's init.csv; 'auto': automatic)");
      sub.add_option("--out", a->out, "Pose CSV to write, - for stdout")->capture_default_str();
      sub.add_option("--overlay", a->overlay, "Write the model drawn over the frames to this video (.mp4)");
      sub.add_option("--udp", a->udp,
                     "Also send each row as one JSON line per UDP datagram to HOST:PORT (PORT alone: 127.0.0.1)");
      sub.add_option("--stall-timeout", a->stall_timeout_s,
                     "Live sources: end the run (exit 4) after this many seconds without a frame; 0 = wait forever")
          ->capture_default_str()->check(CLI::Range(0.0, 86400.0));
      add_spin_option(sub, a->spin_us);
      add_pin_option(sub, a->pin);
      sub.add_flag("--sequential", a->sequential, "Run the stages one after another on one thread (reference mode)");
      sub.add_option("--pose-from", a->pose_from, "Take the global pose of each frame from this pose CSV (articulation only)");
      a->tracker.add_to(sub);
      return [a] { return run_track(*a); };
    },
    20);

}  // namespace
}  // namespace handcap::app
