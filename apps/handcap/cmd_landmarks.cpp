// handcap landmarks: the hand networks alone (MediaPipe's scheme, no model),
// their 21 keypoints as `frame,kp,u,v` (docs/formats.md section 6), for
// comparing the tracker's fused keypoints with the raw network's; with
// --joints also the built-in hand's pose and 20 angles read off each
// frame's keypoints alone (the fit the tracker starts from,
// engine/tracker/keypoint_fit.hpp), for comparing the angles' steadiness.
#include <cstdio>
#include <memory>

#include <fmt/format.h>
#include <spdlog/spdlog.h>

#include "apps/handcap/command.hpp"
#include "apps/handcap/output_checks.hpp"
#include "engine/io/pose_csv.hpp"
#include "engine/tracker/keypoint_fit.hpp"
#include "engine/tracker/track_input.hpp"
#include "engine/tracker/track_loop.hpp"
#include "platform/errors.hpp"
#include "platform/files/output_file.hpp"
#include "platform/terminal/progress.hpp"
#include "platform/terminal/signals.hpp"

namespace handcap::app {
namespace {

struct LandmarksArgs {
  std::string input, out = "-", model = "full", joints;
};

int run_landmarks(const LandmarksArgs& a) {
  platform::SourceOptions colour;
  colour.layout = platform::FrameLayout::kRgb8;
  TrackInput in = open_track_input(a.input, "", "auto", colour);
  check_outputs({{"--out", a.out}, {"--joints", a.joints}}, {{"sequence file", in.sequence_path}}, in.source.get());
  const HandModel& model = default_hand_model();
  std::vector<PoseRecord> fitted;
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
    if (!a.joints.empty()) {
      KeypointPose pose;
      if (pose_from_keypoints(model, kp, pose) == PoseStatus::kOk) {
        PoseRecord r;
        r.frame = static_cast<int>(meta.index);
        r.pose = pose.pose;
        r.joints = joints_from_keypoints(model, pose, kp);
        r.status = "ok";
        fitted.push_back(r);
      }
    }
    for (int k = 0; k < kKeypoints; ++k)
      fmt::format_to(std::back_inserter(rows), "{},{},{:.3f},{:.3f}\n", meta.index, k, kp.uv[static_cast<size_t>(k)].x(),
                     kp.uv[static_cast<size_t>(k)].y());
  }
  in.source->stop();
  progress.finish();
  platform::write_output_file(a.out, [&](std::FILE* f) { return std::fwrite(rows.data(), 1, rows.size(), f) == rows.size(); });
  if (!a.joints.empty()) {
    // Written beside the target and renamed onto it once complete.
    platform::OutputFile file;
    file.prepare(a.joints, platform::OutputFile::Mode::kReplace);
    write_pose_csv(file.write_path(), fitted);
    if (!file.commit()) throw OutputError(a.joints + ": cannot rename the finished file onto it");
  }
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
      sub.add_option("--joints", a->joints,
                     "Also write the built-in hand's pose and joint angles fitted to each frame's keypoints alone (a "
                     "pose CSV)");
      sub.add_option("--landmark-model", a->model, "Hand networks: full or lite")
          ->capture_default_str()->check(CLI::IsMember({"full", "lite"}));
      return [a] { return run_landmarks(*a); };
    },
    25);

}  // namespace
}  // namespace handcap::app
