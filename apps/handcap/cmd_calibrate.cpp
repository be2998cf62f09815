// handcap calibrate: fit the cardboard model's palm size and finger segment
// lengths and widths to a user's open hand seen in several frames
// (engine/calibration/hand_calibration.hpp, docs/calibration.md).
#include <algorithm>
#include <filesystem>
#include <set>

#include <spdlog/spdlog.h>

#include "apps/handcap/command.hpp"
#include "engine/calibration/hand_calibration.hpp"
#include "engine/io/hand_json.hpp"
#include "engine/tracker/track_input.hpp"
#include "kernels/edges/edge_extractor.hpp"
#include "kernels/image/grey_image.hpp"
#include "platform/errors.hpp"
#include "platform/terminal/progress.hpp"
#include "platform/terminal/signals.hpp"

namespace handcap::app {
namespace {

struct CalibrateArgs {
  std::string source, out, hand, init;
  int frames = 12;
  int live_stride = 10;
  calibration::CalibrationParams params;
};

int run_calibrate(CalibrateArgs& a) {
  {
    // Refuse an output that cannot be written before the work, not after.
    std::error_code ec;
    const std::filesystem::path parent = std::filesystem::path(a.out).parent_path();
    if (!parent.empty() && !std::filesystem::is_directory(parent, ec))
      throw OutputError(a.out + ": no such folder");
  }
  // The start model is --hand or the built-in one, never the sequence's own
  // hand.json (that is what is being measured).
  TrackInput in = open_track_input(a.source, a.hand, a.init);
  const HandModel start = a.hand.empty() ? default_hand_model() : in.model;
  const int w = in.info.width, h = in.info.height;

  // Frames to use: spread evenly over a sequence of known length (always
  // including the init CSV's frame), else every live_stride-th frame.
  const long long count = in.info.frame_count;
  const long long init_frame = in.init ? in.init->frame : -1;
  std::set<long long> wanted;
  if (count > 0) {
    const long long n = std::min<long long>(a.frames, count);
    for (long long i = 0; i < n; ++i) wanted.insert(n > 1 ? i * (count - 1) / (n - 1) : 0);
    if (init_frame >= 0 && init_frame < count && !wanted.count(init_frame)) {
      wanted.erase(std::prev(wanted.end()));
      wanted.insert(init_frame);
    }
  }
  auto is_wanted = [&](long long index) {
    if (count > 0) return wanted.count(index) > 0;
    return index == init_frame || index % a.live_stride == 0;
  };

  kernels::EdgeExtractor extractor;
  kernels::EdgeParams ep;
  ep.distance_transform = false;
  extractor.configure(w, h, ep);
  kernels::EdgeMaps maps;
  extractor.prepare(maps);
  kernels::GreyImage frame;
  frame.allocate(w, h);
  calibration::HandCalibrator cal;
  cal.configure(start, w, h, a.params);

  platform::install_stop_signals();
  int used = 0, refused = 0;
  {
    platform::Progress progress("calibrate: reading", a.frames);
    platform::FrameMeta meta;
    in.source->start();
    while (used < a.frames) {
      if (platform::stop_signalled()) {
        in.source->stop();
        return exit_code::kInterrupted;
      }
      const platform::FrameStatus st = in.source->read(frame.data(), meta);
      if (st == platform::FrameStatus::kEndOfStream || st == platform::FrameStatus::kDeviceLost) break;
      if (st == platform::FrameStatus::kTimeout) continue;
      if (!is_wanted(meta.index)) continue;
      if (st == platform::FrameStatus::kBadFrame) {
        spdlog::warn("frame {}: {} (skipped)", meta.index, meta.reason);
        ++refused;
        continue;
      }
      extractor.process(frame.view(), maps);
      const bool known = in.init && meta.index == init_frame;
      const calibration::FrameVerdict v = cal.add_frame(maps, meta.index, known ? &*in.init : nullptr);
      if (v == calibration::FrameVerdict::kAccepted) {
        ++used;
        progress.update(used);
      } else {
        ++refused;
        spdlog::warn("frame {}: {} (skipped)", meta.index, calibration::to_string(v));
      }
      if (count > 0 && meta.index >= *wanted.rbegin()) break;
    }
    in.source->stop();
    progress.finish();
  }
  if (cal.frame_count() == 0) throw InputError(a.source + ": no frame shows an open hand to calibrate on");
  if (in.init && init_frame >= 0 && count > 0 && init_frame >= count)
    spdlog::warn("init frame {} is beyond the sequence; the size comes from the start model", init_frame);
  spdlog::info("calibrating on {} frames ({} skipped)", used, refused);

  platform::Progress progress("calibrate: fitting", a.params.max_sweeps);
  const calibration::CalibrationResult r = cal.solve([&](const calibration::CalibrationProgress& p) {
    progress.update(p.sweep);
    spdlog::debug("sweep {}: mean IoU {:.4f}, disagreement {:.1f} px per frame", p.sweep, p.iou_mean,
                  p.disagreement_px);
  });
  progress.finish();
  for (const long long f : r.dropped) spdlog::warn("frame {}: fitted hand explains it poorly (dropped)", f);

  write_hand_json(a.out, r.model);
  spdlog::info("{} frames, mean IoU {:.4f} (min {:.4f}), {} sweeps, {} evaluations, {:.2f} s", r.frames.size(),
               r.iou_mean, r.iou_min, r.sweeps, r.evaluations, r.seconds);
  spdlog::info("size x{:.3f} of the start model ({}), palm width x{:.3f}, length x{:.3f}", r.size_factor,
               r.scale_from_pose ? "from the init pose's scale" : "not observable without an init pose: kept",
               r.palm_width_factor, r.palm_length_factor);
  for (int f = 0; f < kFingers; ++f) {
    const auto& m = r.model.fingers[f];
    spdlog::info("{:>6}: lengths {:.1f} {:.1f} {:.1f} mm, widths {:.1f} {:.1f} {:.1f} mm", kFingerNames[f],
                 m.lengths[0], m.lengths[1], m.lengths[2], m.widths[0], m.widths[1], m.widths[2]);
  }
  spdlog::info("wrote {}", a.out);
  return exit_code::kOk;
}

const RegisterCommand reg(
    "calibrate", "Fit the hand model's palm size and finger segment lengths/widths to an open hand",
    [](CLI::App& sub) -> RunFn {
      auto a = std::make_shared<CalibrateArgs>();
      sub.add_option("--source", a->source,
                     "Sequence folder, or source spec: dir:PATTERN, file:VIDEO, v4l2:/dev/videoN, libcamera[:ID]")
          ->required();
      sub.add_option("--out", a->out, "hand.json to write")->required();
      sub.add_option("--hand", a->hand, "Start model hand.json (default: the built-in model)")->check(CLI::ExistingFile);
      sub.add_option("--init", a->init,
                     "Pose CSV whose first row is a frame's known pose: its scale fixes the size in mm "
                     "(default: the sequence's init.csv; 'auto': automatic, size kept from the start model)");
      sub.add_option("--frames", a->frames, "Frames to fit on (spread over the sequence)")
          ->capture_default_str()->check(CLI::Range(1, 200));
      sub.add_option("--live-stride", a->live_stride, "Sources of unknown length: use every Nth frame")
          ->capture_default_str()->check(CLI::Range(1, 1000));
      sub.add_option("--sweeps", a->params.max_sweeps, "Most sweeps of the shape search")
          ->capture_default_str()->check(CLI::Range(1, 1000));
      sub.add_flag("!--no-widths", a->params.fit_widths, "Keep the start model's widths");
      sub.add_flag("!--no-palm", a->params.fit_palm, "Keep the start model's palm");
      return [a] { return run_calibrate(*a); };
    },
    25);

}  // namespace
}  // namespace handcap::app
