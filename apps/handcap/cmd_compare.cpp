// handcap compare: the three articulation samplers of the paper's section 6.2
// (random search 5000, CONDENSATION 3000, the manifold method) on one
// sequence, each both without and with the joint-space refinement (beyond
// the paper), side by side: accuracy figures and milliseconds per frame, so
// the table says what the sampler and what the refinement contributes.
//
// The baselines are the paper's schemes for the local motion: random search
// and CONDENSATION in the configuration space, their estimate taken as the
// finger articulation ("since it makes use of no constraints", section 6.2:
// without the refinement they are the paper's baselines as described). The
// manifold method runs as the tracker is configured (FilterParams: factorised
// by default). --no-refine runs the three without the refinement only.
#include <algorithm>
#include <cerrno>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <filesystem>
#include <optional>
#include <string_view>

#include <fmt/format.h>
#include <nlohmann/json.hpp>
#include <spdlog/spdlog.h>

#include "apps/handcap/command.hpp"
#include "apps/handcap/tracker_options.hpp"
#include "engine/eval/accuracy.hpp"
#include "engine/io/pose_csv.hpp"
#include "platform/errors.hpp"
#include "platform/sinks/result_writer.hpp"
#include "platform/terminal/progress.hpp"

namespace handcap::app {
namespace {

// A fresh folder under the system temp dir, removed with what it holds.
class ScratchDir {
 public:
  ScratchDir() {
    std::error_code ec;
    const std::filesystem::path tmp = std::filesystem::temp_directory_path(ec);
    if (ec) throw OutputError("no temporary folder for the pose files (TMPDIR: " + ec.message() + "); give --out-dir");
    std::string templ = (tmp / "handcap-compare-XXXXXX").string();
    if (!::mkdtemp(templ.data()))
      throw OutputError(templ + ": cannot create a temporary folder: " + std::strerror(errno) + "; give --out-dir");
    path_ = templ;
  }
  ~ScratchDir() {
    std::error_code ec;
    std::filesystem::remove_all(path_, ec);
  }
  ScratchDir(const ScratchDir&) = delete;
  ScratchDir& operator=(const ScratchDir&) = delete;
  const std::string& path() const { return path_; }

 private:
  std::string path_;
};

struct CompareArgs {
  std::string sequence, out_dir;
  TrackerCliOptions tracker;
  bool json = false;
  bool no_refine = false;
};

struct MethodRun {
  std::string name;
  int particles = 0;
  int samples = 0;  // likelihood evaluations per frame and pass (ArticulationFilter::samples_per_step)
  bool refined = false;
  AccuracyReport accuracy;
  TrackSummary summary;
};

int run_compare(CompareArgs& a) {
  std::vector<MethodRun> runs;
  // Without --out-dir the pose files go to a folder of this run's own
  // (removed at the end), so that two runs at once cannot mix their files.
  std::string dir = a.out_dir;
  std::optional<ScratchDir> scratch;
  if (dir.empty()) dir = scratch.emplace().path();
  std::filesystem::create_directories(dir);
  for (const bool refine : {false, true}) {
    if (refine && a.no_refine) break;
    for (const char* method : {"random", "condensation", "manifold"}) {
      TrackerCliOptions cli = a.tracker;
      cli.method = method;
      cli.no_refine = !refine;
      // The baselines at the paper's sample counts, the manifold method at
      // --particles (or its default).
      const bool baseline = std::string_view(method) != "manifold";
      if (baseline) cli.particles = 0;
      TrackOptions opts;
      cli.apply(opts);
      TrackInput in = open_track_input(a.sequence, "", "");
      if (in.truth_path.empty()) throw InputError(a.sequence + ": the sequence has no ground truth to compare against");
      const std::string name = std::string(method) + (refine ? "-refined" : "");
      const std::string out = (std::filesystem::path(dir) / (name + ".csv")).string();
      ResultWriter writer;
      writer.open(out, "", in.model, in.info.width, in.info.height, in.info.fps);
      platform::Progress progress(fmt::format("compare {} ({} samples{})", method, opts.params.filter.particles,
                                              refine ? ", refined" : ""),
                                  in.info.frame_count > 0 ? in.info.frame_count : 0);
      opts.progress = [&](long long done, long long) { progress.update(done); };
      MethodRun run;
      run.name = method;
      run.particles = opts.params.filter.particles;
      run.samples = opts.params.filter.particles;
      if (opts.params.filter.method == ArticulationMethod::kManifold && opts.params.filter.factorised)
        run.samples = kFingers * opts.params.filter.particles * std::max(1, opts.params.filter.sweeps);
      run.refined = opts.params.refine.enabled;
      run.summary = track_sequential(in, a.tracker.space(), opts, writer);
      progress.finish();
      if (!writer.close()) throw OutputError(out + ": write failed");
      run.accuracy = evaluate_accuracy(in.model, read_pose_csv(in.truth_path), read_pose_csv(out));
      runs.push_back(run);
    }
  }
  if (a.json) {
    nlohmann::ordered_json j = nlohmann::ordered_json::array();
    for (const auto& r : runs)
      j.push_back({{"method", r.name},
                   {"particles", r.particles},
                   {"samples", r.samples},
                   {"refined", r.refined},
                   {"ms_per_frame", r.summary.track_ms_mean},
                   {"accuracy", nlohmann::ordered_json::parse(accuracy_json(r.accuracy))}});
    std::printf("%s\n", j.dump(2).c_str());
    return 0;
  }
  std::string t = fmt::format("{:<28}", "method (particles)");
  for (const auto& r : runs) t += fmt::format(" {:>18}", fmt::format("{} ({})", r.name, r.particles));
  t += "\n";
  t += fmt::format("{:<28}", "samples per pass");
  for (const auto& r : runs) t += fmt::format(" {:>18}", r.samples);
  t += "\n";
  t += fmt::format("{:<28}", "joint refinement");
  for (const auto& r : runs) t += fmt::format(" {:>18}", r.refined ? "yes" : "no");
  t += "\n";
  auto row = [&](std::string_view name, auto value) {
    t += fmt::format("{:<28}", name);
    for (const auto& r : runs) t += fmt::format(" {:>18.2f}", value(r));
    t += "\n";
  };
  for (size_t k = 0; k < 6; ++k)
    row(runs[0].accuracy.paper_six()[k].name, [k](const MethodRun& r) { return r.accuracy.paper_six()[k].value; });
  row("3-D rotation (deg)", [](const MethodRun& r) { return r.accuracy.rotation3d; });
  row("21 keypoints (px)", [](const MethodRun& r) { return r.accuracy.keypoints; });
  row("all joints, mean (deg)", [](const MethodRun& r) { return r.accuracy.joints_mean; });
  row("ms per frame", [](const MethodRun& r) { return r.summary.track_ms_mean; });
  std::fputs(t.c_str(), stdout);
  return 0;
}

const RegisterCommand reg(
    "compare", "Compare random search (5000), CONDENSATION (3000) and the manifold method, without and with refinement",
    [](CLI::App& sub) -> RunFn {
      auto a = std::make_shared<CompareArgs>();
      sub.add_option("SEQ_DIR", a->sequence, "Sequence folder with ground truth")->required();
      sub.add_option("--out-dir", a->out_dir, "Keep each method's pose CSV here");
      sub.add_flag("--json", a->json, "Print JSON instead of the table");
      a->tracker.add_to(sub, true, false);
      sub.add_flag("--no-refine", a->no_refine, "Run the three samplers without the joint-space refinement only");
      return [a] { return run_compare(*a); };
    },
    45);

}  // namespace
}  // namespace handcap::app
