// handcap calibrate: fit the cardboard model's palm size and finger segment
// lengths and widths to a user's open hand seen in several frames
// (engine/calibration/hand_calibration.hpp, docs/calibration.md).
#include <algorithm>
#include <filesystem>
#include <set>

#include <spdlog/spdlog.h>

#include "apps/handcap/command.hpp"
#include "apps/handcap/output_checks.hpp"
#include "apps/handcap/tracker_options.hpp"
#include "engine/calibration/hand_calibration.hpp"
#include "engine/calibration/keypoint_calibration.hpp"
#include "engine/tracker/track_loop.hpp"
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
  std::string method = "auto";
  calibration::CalibrationParams params;
  platform::SourceOptions source_options;
};

// The frames calibration reads: spread evenly over a sequence of known length
// (always including the init CSV's frame), else every live_stride-th frame.
class WantedFrames {
 public:
  WantedFrames(long long count, long long init_frame, int frames, int live_stride)
      : count_(count), init_frame_(init_frame), stride_(live_stride) {
    if (count > 0) {
      const long long n = std::min<long long>(frames, count);
      for (long long i = 0; i < n; ++i) wanted_.insert(n > 1 ? i * (count - 1) / (n - 1) : 0);
      if (init_frame >= 0 && init_frame < count && !wanted_.count(init_frame)) {
        wanted_.erase(std::prev(wanted_.end()));
        wanted_.insert(init_frame);
      }
    }
  }
  bool operator()(long long index) const {
    if (count_ > 0) return wanted_.count(index) > 0;
    return index == init_frame_ || index % stride_ == 0;
  }
  // True once a sequence of known length is past its last wanted frame.
  bool done(long long index) const { return count_ > 0 && index >= *wanted_.rbegin(); }

 private:
  long long count_, init_frame_;
  int stride_;
  std::set<long long> wanted_;
};

// From the hand networks' keypoints, any posture
// (engine/calibration/keypoint_calibration.hpp). Returns false when fewer
// than 3 frames had a confident hand (the caller may try the silhouette).
// `in` delivers colour frames.
bool calibrate_from_keypoints(const CalibrateArgs& a, TrackInput& in, const HandModel& start) {
  const int w = in.info.width, h = in.info.height;
  const WantedFrames wanted(in.info.frame_count, in.init ? in.init->frame : -1, a.frames, a.live_stride);
  KeypointFrontEnd front;
  front.configure(w, h, LandmarkerParams{});
  std::vector<uint8_t> rgb(in.info.frame_bytes()), grey(static_cast<size_t>(w) * static_cast<size_t>(h));
  calibration::KeypointCalibration cal;
  cal.reset(start);
  KeypointObservation kp;
  platform::FrameMeta meta;
  platform::Progress progress("calibrate: keypoints", a.frames);
  in.source->start();
  while (cal.frames() < std::min(a.frames, calibration::KeypointCalibration::kCapacity)) {
    if (platform::stop_signalled()) break;
    const platform::FrameStatus st = in.source->read(rgb.data(), meta);
    if (st == platform::FrameStatus::kEndOfStream || st == platform::FrameStatus::kDeviceLost) break;
    if (st != platform::FrameStatus::kOk) continue;
    // Every frame goes through the networks (they follow the hand); the wanted ones count.
    front.process(rgb.data(), grey.data(), kp);
    if (wanted(meta.index) && cal.add(kp)) progress.update(cal.frames());
    if (wanted.done(meta.index)) break;
  }
  in.source->stop();
  progress.finish();
  if (platform::stop_signalled()) return true;
  if (cal.frames() < 3) {
    spdlog::info("keypoints: a confident hand in {} frames only", cal.frames());
    return false;
  }
  const HandModel m = cal.fit();
  write_hand_json(a.out, m);
  spdlog::info("calibrated on the keypoints of {} frames", cal.frames());
  for (int f = 0; f < kFingers; ++f) {
    const auto& fm = m.fingers[f];
    spdlog::info("{:>6}: base ({:.1f}, {:.1f}) mm, lengths {:.1f} {:.1f} {:.1f} mm", kFingerNames[f], fm.base.x(),
                 fm.base.y(), fm.lengths[0], fm.lengths[1], fm.lengths[2]);
  }
  spdlog::info("wrote {}", a.out);
  return true;
}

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
  // Colour for the hand networks (--method keypoints or auto).
  platform::SourceOptions source_options = a.source_options;
  if (a.method != "silhouette") source_options.layout = platform::FrameLayout::kRgb8;
  TrackInput in = open_track_input(a.source, a.hand, a.init, source_options);
  check_outputs({{"--out", a.out}},
                {{"sequence file", in.sequence_path},
                 {"hand model", in.hand_path},
                 {"sequence's hand model", in.sequence ? in.sequence->path_of(in.sequence->hand) : std::string()},
                 {"init CSV", in.init_path}},
                in.source.get());
  const HandModel start = a.hand.empty() ? default_hand_model() : in.model;
  platform::install_stop_signals();
  if (a.method != "silhouette") {
    if (calibrate_from_keypoints(a, in, start)) return platform::stop_signalled() ? exit_code::kInterrupted : exit_code::kOk;
    if (a.method == "keypoints") throw InputError(a.source + ": the hand networks found no hand to calibrate on");
    spdlog::info("no hand for the networks: calibrating on the silhouette of an open hand");
    in = open_track_input(a.source, a.hand, a.init, a.source_options);  // grey frames, from the start again
  }
  const int w = in.info.width, h = in.info.height;

  const WantedFrames is_wanted(in.info.frame_count, in.init ? in.init->frame : -1, a.frames, a.live_stride);
  const long long count = in.info.frame_count;
  const long long init_frame = in.init ? in.init->frame : -1;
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
      if (is_wanted.done(meta.index)) break;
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
      sub.add_option("--method", a->method,
                     "keypoints: from the hand networks, any posture (palm points and segment lengths); "
                     "silhouette: from an open hand's silhouette (palm, lengths and widths); auto: keypoints, "
                     "else the silhouette")
          ->capture_default_str()->check(CLI::IsMember({"auto", "keypoints", "silhouette"}));
      add_source_limit_options(sub, a->source_options);
      sub.add_flag("!--no-widths", a->params.fit_widths, "Keep the start model's widths");
      sub.add_flag("!--no-palm", a->params.fit_palm, "Keep the start model's palm");
      return [a] { return run_calibrate(*a); };
    },
    25);

}  // namespace
}  // namespace handcap::app
