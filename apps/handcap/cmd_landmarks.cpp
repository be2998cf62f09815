// handcap landmarks: the hand networks alone (MediaPipe's scheme, no model),
// their 21 keypoints as `frame,kp,u,v` (docs/formats.md section 6), for
// comparing the tracker's fused keypoints with the raw network's.
#include <cstdio>
#include <memory>

#include <fmt/format.h>
#include <spdlog/spdlog.h>

#include "apps/handcap/command.hpp"
#include "apps/handcap/output_checks.hpp"
#include "engine/tracker/track_input.hpp"
#include "engine/tracker/track_loop.hpp"
#include "platform/errors.hpp"
#include "platform/files/output_file.hpp"
#include "platform/terminal/progress.hpp"
#include "platform/terminal/signals.hpp"

namespace handcap::app {
namespace {

struct LandmarksArgs {
  std::string input, out = "-", model = "full";
};

int run_landmarks(const LandmarksArgs& a) {
  platform::SourceOptions colour;
  colour.layout = platform::FrameLayout::kRgb8;
  TrackInput in = open_track_input(a.input, "", "auto", colour);
  check_outputs({{"--out", a.out}}, {{"sequence file", in.sequence_path}}, in.source.get());
  const int w = in.info.width, h = in.info.height;
  LandmarkerParams params;
  params.lite = a.model == "lite";
  KeypointFrontEnd front;
  front.configure(w, h, params);
  std::vector<uint8_t> rgb(in.info.frame_bytes());
  std::vector<uint8_t> grey(static_cast<size_t>(w) * static_cast<size_t>(h));
  KeypointObservation kp;
  // Rows are kept until the end: the file is replaced whole (output_file.hpp).
  std::string rows = "frame,kp,u,v\n";
  platform::Progress progress("landmarks", in.info.frame_count > 0 ? in.info.frame_count : 0);
  platform::install_stop_signals();
  in.source->start();
  platform::FrameMeta meta;
  long long frames = 0, hands = 0;
  for (;;) {
    if (platform::stop_signalled()) break;
    const platform::FrameStatus st = in.source->read(rgb.data(), meta);
    if (st == platform::FrameStatus::kEndOfStream || st == platform::FrameStatus::kDeviceLost) break;
    if (st == platform::FrameStatus::kTimeout) continue;
    ++frames;
    progress.update(frames);
    if (st != platform::FrameStatus::kOk) continue;
    front.process(rgb.data(), grey.data(), kp);
    if (!kp.hand) continue;
    ++hands;
    for (int k = 0; k < kKeypoints; ++k)
      fmt::format_to(std::back_inserter(rows), "{},{},{:.3f},{:.3f}\n", meta.index, k, kp.uv[static_cast<size_t>(k)].x(),
                     kp.uv[static_cast<size_t>(k)].y());
  }
  in.source->stop();
  progress.finish();
  platform::write_output_file(a.out, [&](std::FILE* f) { return std::fwrite(rows.data(), 1, rows.size(), f) == rows.size(); });
  spdlog::info("{} frames, a hand in {}", frames, hands);
  return platform::stop_signalled() ? exit_code::kInterrupted : exit_code::kOk;
}

const RegisterCommand reg(
    "landmarks", "The hand networks alone: their 21 keypoints per frame as frame,kp,u,v",
    [](CLI::App& sub) -> RunFn {
      auto a = std::make_shared<LandmarksArgs>();
      sub.add_option("INPUT", a->input, "Sequence folder or source spec (dir:PATTERN, file:VIDEO, v4l2:..., libcamera)")
          ->required();
      sub.add_option("--out", a->out, "CSV to write, - for stdout")->capture_default_str();
      sub.add_option("--landmark-model", a->model, "Hand networks: full or lite")
          ->capture_default_str()->check(CLI::IsMember({"full", "lite"}));
      return [a] { return run_landmarks(*a); };
    },
    25);

}  // namespace
}  // namespace handcap::app
