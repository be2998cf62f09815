// handcap bench: end-to-end latency of the streaming pipeline on a synthetic
// 640x480 sequence pre-rendered into memory, or on real frames decoded into
// memory first (--source: a video or image folder, the learned keypoints in
// the pipeline), replayed at a camera's rate through every stage (no file
// decoding in the timed part).
#include <cstdio>

#include <fmt/format.h>
#include <fmt/ranges.h>
#include <nlohmann/json.hpp>
#include <spdlog/spdlog.h>

#include "apps/handcap/command.hpp"
#include "apps/handcap/tracker_options.hpp"
#include "engine/model/kinematics.hpp"
#include "engine/synth/synth.hpp"
#include "kernels/random/counter_rng.hpp"
#include "engine/tracker/tracking_pipeline.hpp"
#include "platform/clock/process_stats.hpp"
#include "platform/errors.hpp"
#include "platform/sources/memory_source.hpp"
#include "platform/terminal/progress.hpp"
#include "platform/terminal/signals.hpp"

namespace handcap::app {
namespace {

struct BenchArgs {
  long long frames = 1300;
  int rendered = 600;  // distinct frames rendered; longer runs play them back and forth
  double fps = 30.0;
  std::string policy = "replay";
  bool json = false;
  uint64_t synth_seed = 1;
  int spin_us = PipelineRunOptions::kAutoSpin;
  PinThreads pin = PinThreads::kAuto;
  std::string source;  // real frames instead of the synthetic render
  TrackerCliOptions tracker;
};

// --source: up to `rendered` frames of SPEC decoded into memory in colour;
// the pipeline then runs the learned keypoints from an automatic start.
std::unique_ptr<platform::MemorySource> preload_real(const BenchArgs& a, int rendered) {
  platform::SourceOptions so;
  so.layout = platform::FrameLayout::kRgb8;
  std::unique_ptr<platform::FrameSource> src = platform::open_source(a.source, so);
  spdlog::info("decoding up to {} frames of {} into memory", rendered, a.source);
  auto mem = platform::MemorySource::preload(*src, rendered);
  if (mem->size() < 2) throw InputError(a.source + ": bench needs at least 2 frames");
  return mem;
}

double ms(int64_t ns) { return static_cast<double>(ns) * 1e-6; }

int run_bench(BenchArgs& a) {
  int width = 640, height = 480;
  int rendered = static_cast<int>(std::min<long long>(a.frames, std::max(2, a.rendered)));
  const HandModel& model = default_hand_model();
  std::vector<PoseRecord> truth;
  std::unique_ptr<platform::MemorySource> source;
  // From here on SIGINT/SIGTERM stop the run (also during the pre-render).
  platform::install_stop_signals();
  if (!a.source.empty()) {
    source = preload_real(a, rendered);
    rendered = static_cast<int>(source->size());
    width = source->width();
    height = source->height();
  } else {
    synth::MotionOptions mo;
    mo.frames = rendered;
    mo.seed = a.synth_seed;
    truth = synth::make_motion(model, mo);
    source = std::make_unique<platform::MemorySource>(width, height, a.fps > 0 ? a.fps : 30.0);
    platform::Progress progress("rendering", rendered);
    synth::FrameRenderer renderer(model, width, height, synth::RenderOptions{});
    for (int f = 0; f < rendered; ++f) {
      if (platform::stop_signalled()) return exit_code::kInterrupted;
      const cv::Mat img = renderer.render(truth[static_cast<size_t>(f)], kernels::stream_key(mo.seed, f, 0x6e6f697365ull));
      source->add_frame(img.data);
      progress.update(f + 1);
    }
  }
  source->set_fps(a.fps);
  source->set_paced(a.fps > 0);
  source->set_ping_pong(true);
  source->set_repeat((a.frames + rendered - 1) / rendered);
  const platform::SourceInfo info = source->configure();

  TrackOptions opts;
  a.tracker.apply(opts);
  // Real frames: the learned keypoints start and guide the tracker, as
  // `handcap track` runs a video (--keypoints auto without an initial state).
  if (!a.source.empty()) opts.keypoints = KeypointUse::kFull;
  opts.stop_requested = [] { return platform::stop_signalled(); };
  // Stop after exactly a.frames frames: the source plays whole repeats.
  std::atomic<long long> done{0};
  opts.progress = [&](long long n, long long) { done = n; };
  auto stop_at = [&, base = opts.stop_requested] { return base() || done.load() >= a.frames; };
  opts.stop_requested = stop_at;
  PipelineRunOptions run;
  // Replay (default): a slow tracker delays the frames, none is dropped, so
  // latency includes queueing; live: the oldest waiting frame is dropped, as
  // with a camera.
  run.policy = a.policy == "live" ? pipeline::OverloadPolicy::kLive : pipeline::OverloadPolicy::kReplay;
  run.idle_spin_us = a.spin_us;
  run.pin = a.pin;
  std::optional<PoseRecord> init;
  if (!truth.empty()) init = truth.front();
  const double rss_start = platform::resident_mib();
  const double cpu_start = platform::process_cpu_seconds();
  spdlog::info("replaying {} frames ({} distinct) at {} through the pipeline, {} particles", a.frames, rendered,
               a.fps > 0 ? fmt::format("{} fps", a.fps) : "full speed", opts.params.filter.particles);
  const PipelineRunResult r = track_pipelined(*source, info, model, init, a.tracker.space(), opts, run);
  const double rss_end = platform::resident_mib();
  // CPU of every thread from the tracker's configuration to the end of the
  // replay, per second of the replay's wall time: 2.0 = both cores busy.
  const double cpu_seconds = platform::process_cpu_seconds() - cpu_start;
  const double cpu_load = r.summary.wall_seconds > 0 ? cpu_seconds / r.summary.wall_seconds : 0.0;
  const auto& rep = r.report;
  if (a.json) {
    nlohmann::ordered_json j;
    j["frames"] = rep.frames_out;
    j["fps"] = rep.frames_per_second;
    j["p50_ms"] = ms(rep.end_to_end.p50_ns);
    j["p99_ms"] = ms(rep.end_to_end.p99_ns);
    j["max_ms"] = ms(rep.end_to_end.max_ns);
    j["mean_ms"] = rep.end_to_end.mean_ns * 1e-6;
    j["dropped"] = rep.frames_dropped;
    j["source"] = a.source.empty() ? std::string("synthetic") : a.source;
    j["policy"] = a.policy;
    j["paced_fps"] = a.fps;
    j["method"] = a.tracker.method;
    j["particles"] = opts.params.filter.particles;
    j["threads"] = opts.threads;
    j["ok_frames"] = r.summary.ok;
    j["rss_start_mib"] = rss_start;
    j["rss_end_mib"] = rss_end;
    j["rss_peak_mib"] = platform::peak_resident_mib();
    j["spin_us"] = a.spin_us;
    j["pin"] = to_string(a.pin);
    j["pinned"] = r.layout.pinned;
    if (r.layout.pinned) {
      j["stage_cpu"] = r.layout.stage_cpu;
      j["worker_cpus"] = r.layout.worker_cpus;
    }
    j["cpu_seconds"] = cpu_seconds;
    j["cpu_cores_busy"] = cpu_load;
    for (const auto& st : rep.stages)
      j["stages"][st.name] = {{"p50_ms", ms(st.service.p50_ns)}, {"p99_ms", ms(st.service.p99_ns)},
                              {"max_ms", ms(st.service.max_ns)}, {"calls", st.invocations}};
    std::printf("%s\n", j.dump(2).c_str());
  } else {
    std::printf("%s", pipeline::format_report(rep).c_str());
    std::printf("end to end: p50 %.2f ms, p99 %.2f ms, max %.2f ms; %.1f fps; %llu dropped; %lld of %llu frames ok\n",
                ms(rep.end_to_end.p50_ns), ms(rep.end_to_end.p99_ns), ms(rep.end_to_end.max_ns), rep.frames_per_second,
                static_cast<unsigned long long>(rep.frames_dropped), r.summary.ok,
                static_cast<unsigned long long>(rep.frames_out));
    std::printf("overload policy: %s\n", a.policy == "live" ? "live (the oldest waiting frame is dropped)"
                                                            : "replay (frames wait, none is dropped; --policy live drops)");
    std::printf("resident memory: %.1f MiB at start, %.1f MiB at end\n", rss_start, rss_end);
    std::printf("cpu: %.1f s for the replay, %.2f cores busy on average\n", cpu_seconds, cpu_load);
    if (r.layout.pinned)
      std::printf("threads: stages on CPU %d, weighting workers on CPU(s) %s\n", r.layout.stage_cpu,
                  fmt::format("{}", fmt::join(r.layout.worker_cpus, ",")).c_str());
    else
      std::printf("threads: not pinned\n");
  }
  // The figures of an interrupted run are printed (they cover the frames
  // replayed so far), and the exit code says it was cut short.
  if (platform::stop_signalled()) {
    spdlog::warn("interrupted after {} of {} frames", rep.frames_out, a.frames);
    return exit_code::kInterrupted;
  }
  return exit_code::kOk;
}

const RegisterCommand reg(
    "bench", "Latency of the whole pipeline on a pre-rendered synthetic sequence or real frames (p50/p99/max, fps, drops)",
    [](CLI::App& sub) -> RunFn {
      auto a = std::make_shared<BenchArgs>();
      sub.add_option("--frames", a->frames, "Frames to replay")->capture_default_str()->check(CLI::Range(2LL, 100000000LL));
      sub.add_option("--rendered", a->rendered, "Distinct frames rendered (played back and forth)")
          ->capture_default_str()->check(CLI::Range(2, 20000));
      sub.add_option("--fps", a->fps, "Replay rate like a camera; 0 = as fast as possible (latency then includes queueing)")
          ->capture_default_str()->check(CLI::Range(0.0, 10000.0));
      sub.add_option("--policy", a->policy,
                     "Overload policy: replay = frames wait for the tracker, none dropped; live = the oldest waiting "
                     "frame is dropped, as from a camera")
          ->capture_default_str()
          ->check(CLI::IsMember({"replay", "live"}));
      sub.add_flag("--json", a->json, "One JSON object on stdout");
      sub.add_option("--synth-seed", a->synth_seed, "Seed of the synthetic motion")->capture_default_str();
      sub.add_option("--source", a->source,
                     "Real frames instead (file:VIDEO or dir:PATTERN): up to --rendered of them decoded into memory "
                     "first, tracked with the learned keypoints from an automatic start");
      add_spin_option(sub, a->spin_us);
      add_pin_option(sub, a->pin);
      a->tracker.add_to(sub);
      return [a] { return run_bench(*a); };
    },
    50);

}  // namespace
}  // namespace handcap::app
