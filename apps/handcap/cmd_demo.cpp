// handcap demo: the main job on a built-in default, no camera needed:
// synthesise the default 200-frame sequence (paper section 6.1), track it
// with the paper's method and print the accuracy table.
#include <cstdio>
#include <filesystem>

#include <spdlog/spdlog.h>

#include "apps/handcap/command.hpp"
#include "apps/handcap/tracker_options.hpp"
#include "engine/eval/accuracy.hpp"
#include "engine/eval/plots.hpp"
#include "engine/synth/synth.hpp"
#include "platform/errors.hpp"
#include "platform/sinks/result_writer.hpp"
#include "platform/terminal/progress.hpp"

namespace handcap::app {
namespace {

struct DemoArgs {
  std::string dir = "handcap-demo";
  int frames = 200;
  uint64_t synth_seed = 1;
  bool plots = false;
  TrackerCliOptions tracker;
};

int run_demo(DemoArgs& a) {
  namespace fs = std::filesystem;
  const std::string seq = (fs::path(a.dir) / "sequence").string();
  synth::SynthOptions so;
  so.motion.frames = a.frames;
  so.motion.seed = a.synth_seed;
  {
    platform::Progress progress("synthesising", a.frames);
    synth::write_sequence(seq, default_hand_model(), so, [&](int done, int) { progress.update(done); });
  }
  TrackOptions opts;
  a.tracker.apply(opts);
  TrackInput in = open_track_input(seq, "", "");
  const std::string est = (fs::path(a.dir) / "estimate.csv").string();
  ResultWriter writer;
  writer.open(est, "", in.model, in.info.width, in.info.height, in.info.fps);
  TrackSummary s;
  {
    platform::Progress progress("tracking", a.frames);
    opts.progress = [&](long long done, long long) { progress.update(done); };
    s = track_sequential(in, a.tracker.space(), opts, writer);
  }
  if (!writer.close()) throw OutputError(est + ": write failed");
  const auto truth = read_pose_csv(in.truth_path);
  const auto estimate = read_pose_csv(est);
  const AccuracyReport report = evaluate_accuracy(in.model, truth, estimate);
  std::fputs(accuracy_table(report).c_str(), stdout);
  std::printf("tracking: %lld frames, %.2f ms per frame (%s, %d samples, %d threads)\n", s.frames, s.track_ms_mean,
              a.tracker.method.c_str(), opts.params.filter.particles, opts.threads);
  if (a.plots) {
    const std::string dir = (fs::path(a.dir) / "plots").string();
    auto files = write_figure4(dir, truth, estimate);
    const auto more = write_figure3(dir, *in.sequence, in.model, estimate);
    spdlog::info("wrote {} pictures to {}", files.size() + more.size(), dir);
  }
  spdlog::info("sequence, estimate and truth in {}", a.dir);
  return 0;
}

const RegisterCommand reg(
    "demo", "Synthesise the default sequence, track it and print the accuracy table (no camera needed)",
    [](CLI::App& sub) -> RunFn {
      auto a = std::make_shared<DemoArgs>();
      sub.add_option("--dir", a->dir, "Working folder (sequence, estimate, plots)")->capture_default_str();
      sub.add_option("--frames", a->frames, "Frames to synthesise")->capture_default_str()->check(CLI::Range(2, 100000));
      sub.add_option("--synth-seed", a->synth_seed, "Seed of the synthetic motion")->capture_default_str();
      sub.add_flag("--plots", a->plots, "Also write Figure 3/4 style pictures");
      a->tracker.add_to(sub);
      return [a] { return run_demo(*a); };
    },
    1);

}  // namespace
}  // namespace handcap::app
