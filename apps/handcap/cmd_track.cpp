// handcap track: capture hand motion from a sequence folder or any source.
#include <algorithm>
#include <cstring>
#include <filesystem>

#include <fmt/format.h>
#include <spdlog/spdlog.h>

#include "apps/handcap/command.hpp"
#include "apps/handcap/debug_maps.hpp"
#include "apps/handcap/output_checks.hpp"
#include "apps/handcap/tracker_options.hpp"
#include "engine/space/configuration_space.hpp"
#include "engine/tracker/track_loop.hpp"
#include "engine/tracker/tracking_pipeline.hpp"
#include "platform/terminal/signals.hpp"
#include "platform/errors.hpp"
#include "platform/terminal/progress.hpp"
#include "platform/sinks/result_writer.hpp"

namespace handcap::app {
namespace {

struct TrackArgs {
  std::string input, source, hand, init, out = "-", overlay, pose_from, udp, mqtt;
  int mqtt_qos = 0;
  double replay_fps = 0;
  std::string debug_maps;
  int debug_every = 10;
  TrackerCliOptions tracker;
  bool sequential = false;
  double stall_timeout_s = 10.0;
  int spin_us = PipelineRunOptions::kAutoSpin;
  PinThreads pin = PinThreads::kAuto;
  std::string keypoints = "auto";
  bool stills = false;
  std::string landmark_model = "full";
  platform::SourceOptions source_options;
  bool live_out = false;
};

// --keypoints: "auto" is default_keypoint_use() (engine/tracker/track_input.hpp).
KeypointUse keypoint_use(const std::string& choice, const TrackInput& in) {
  if (choice == "on") return KeypointUse::kFull;
  if (choice == "init") return KeypointUse::kInit;
  if (choice == "off") return KeypointUse::kOff;
  return default_keypoint_use(in);
}

// The images of a folder of stills (or of a glob), sorted by name: their
// positions are the frame indices written (formats.md section 6).
std::vector<std::string> list_stills(const std::string& input) {
  namespace fs = std::filesystem;
  std::vector<std::string> files;
  std::error_code ec;
  const fs::path dir = input.rfind("dir:", 0) == 0 ? fs::path(input.substr(4)) : fs::path(input);
  if (!fs::is_directory(dir, ec)) throw InputError(input + ": --stills needs a folder of images");
  for (const auto& e : fs::directory_iterator(dir, ec)) {
    const std::string ext = e.path().extension().string();
    if (e.is_regular_file(ec) && (ext == ".png" || ext == ".jpg" || ext == ".jpeg" || ext == ".pgm" ||
                                   ext == ".ppm" || ext == ".bmp"))
      files.push_back(e.path().string());
  }
  if (ec) throw InputError(input + ": " + ec.message());
  std::sort(files.begin(), files.end());
  if (files.empty()) throw InputError(input + ": no images (.png, .jpg, .pgm, .ppm, .bmp)");
  return files;
}

// --stills: every image is its own one-frame input, started afresh.
int run_stills(TrackArgs& a, const std::string& input) {
  if (!a.overlay.empty() || !a.udp.empty() || !a.mqtt.empty() || a.replay_fps > 0)
    throw CLI::ValidationError("--stills", "takes none of --overlay, --udp, --mqtt, --replay-fps");
  const std::vector<std::string> files = list_stills(input);
  TrackOptions opts;
  a.tracker.apply(opts);
  opts.keypoints = keypoint_use(a.keypoints == "auto" ? "on" : a.keypoints, TrackInput{});
  opts.landmarker.lite = a.landmark_model == "lite";
  platform::SourceOptions colour = a.source_options;
  colour.layout = opts.keypoints != KeypointUse::kOff ? platform::FrameLayout::kRgb8 : platform::FrameLayout::kGrey8;
  std::vector<TrackInput> inputs;
  inputs.reserve(files.size());
  for (const std::string& f : files) {
    inputs.push_back(open_track_input("dir:" + f, a.hand, "auto", colour));
    check_edge_params(opts, inputs.back().info.width, inputs.back().info.height);
    check_outputs({{"--out", a.out}}, {{"hand model", inputs.back().hand_path}}, inputs.back().source.get());
  }
  if (!a.debug_maps.empty()) opts.inspect_maps = debug_maps_writer(a.debug_maps, 1);  // every still
  ResultWriter writer;
  writer.open(a.out, "", inputs[0].model, inputs[0].info.width, inputs[0].info.height, 1.0);
  platform::install_stop_signals();
  opts.stop_requested = [] { return platform::stop_signalled(); };
  platform::Progress progress("track", static_cast<long long>(files.size()));
  long long found = 0;
  for (size_t i = 0; i < inputs.size() && !platform::stop_signalled(); ++i) {
    opts.first_index = static_cast<long long>(i);
    const TrackSummary s = track_sequential(inputs[i], a.tracker.space(), opts, writer);
    if (!s.output_ok) throw OutputError(writer.error_message());
    found += s.ok + s.lost;
    progress.update(static_cast<long long>(i) + 1);
  }
  progress.finish();
  if (!writer.close()) throw OutputError(writer.error_message());
  spdlog::info("{} stills: a hand tracked in {}", files.size(), found);
  return platform::stop_signalled() ? exit_code::kInterrupted : exit_code::kOk;
}

// A broker that was away costs messages, not the run (mqtt_sink.hpp): the
// count of each fate, on one line.
void report_mqtt(const ResultWriter& writer) {
  const platform::MqttSinkStats m = writer.mqtt_stats();
  const std::string line =
      fmt::format("mqtt {}: {} of {} messages sent; not sent: {} offline, {} queue full, {} lost, {} failed; "
                  "{} connections, {} disconnections",
                  writer.mqtt_peer(), m.sent, m.published, m.dropped_offline, m.dropped_full, m.lost, m.failed,
                  m.connects, m.disconnects);
  if (m.not_sent() > 0)
    spdlog::warn("{}", line);
  else
    spdlog::info("{}", line);
}

int run_track(TrackArgs& a) {
  const std::string input = a.source.empty() ? a.input : a.source;
  if (input.empty()) throw CLI::ValidationError("SEQ_DIR", "give a sequence folder or --source SPEC");
  if (a.stills) return run_stills(a, input);
  // Everything is read and checked before any output is opened.
  const space::ConfigurationSpace& space = a.tracker.space();
  // The networks see colour: the source delivers it whenever they will run.
  platform::SourceOptions source_options = a.source_options;
  if (a.keypoints == "on" || a.keypoints == "init") source_options.layout = platform::FrameLayout::kRgb8;
  if (a.replay_fps > 0) {
    source_options.fps = a.replay_fps;
    source_options.paced = true;
  }
  TrackInput in = open_track_input(input, a.hand, a.init, source_options, a.keypoints == "auto");
  TrackOptions opts;
  a.tracker.apply(opts);
  opts.keypoints = keypoint_use(a.keypoints, in);
  opts.landmarker.lite = a.landmark_model == "lite";
  spdlog::debug("keypoints: {}", to_string(opts.keypoints));
  opts.stall_timeout_ms = static_cast<int>(a.stall_timeout_s * 1000.0 + 0.5);
  check_edge_params(opts, in.info.width, in.info.height);
  std::vector<PoseRecord> given;
  if (!a.pose_from.empty()) {
    given = read_pose_csv(a.pose_from);
    for (const PoseRecord& row : given) check_pose_in_view(row, in.model, in.info.width, in.info.height, a.pose_from);
    opts.given_poses = &given;
  }
  check_outputs({{"--out", a.out}, {"--overlay", a.overlay}},
                {{"sequence file", in.sequence_path},
                 {"hand model", in.hand_path},
                 {"init CSV", in.init_path},
                 {"--pose-from CSV", a.pose_from},
                 {"--space file", a.tracker.space_path},
                 {"truth CSV", in.truth_path}},
                in.source.get());
  if (a.live_out && a.out == "-") throw CLI::ValidationError("--live-out", "needs --out FILE");
  if (!a.debug_maps.empty()) {
    a.sequential = true;  // the pictures are taken between the stages of one thread
    opts.inspect_maps = debug_maps_writer(a.debug_maps, a.debug_every);
  }
  if (a.replay_fps > 0 && in.info.live) throw CLI::ValidationError("--replay-fps", "is for files; a camera sets its own pace");
  ResultWriter writer;
  writer.open(a.out, a.overlay, in.model, in.info.width, in.info.height, in.info.fps,
              a.live_out ? platform::OutputFile::Mode::kInPlace : platform::OutputFile::Mode::kReplace);
  if (!a.udp.empty()) {
    writer.add_udp(a.udp);
    spdlog::info("sending one JSON line per frame to udp {}", writer.udp_peer());
  }
  if (!a.mqtt.empty()) {
    platform::MqttOptions mqtt;
    mqtt.qos = a.mqtt_qos;
    writer.add_mqtt(a.mqtt, mqtt);
    if (writer.mqtt_stats().connects > 0)
      spdlog::info("publishing one JSON message per frame to mqtt {} (QoS {})", writer.mqtt_peer(), a.mqtt_qos);
    else
      spdlog::warn("mqtt {}: broker not reached yet, retrying in the background (frames until then are not sent)",
                   writer.mqtt_peer());
  }
  platform::Progress progress("track", in.info.frame_count > 0 ? in.info.frame_count : 0);
  opts.progress = [&](long long done, long long) { progress.update(done); };
  platform::install_stop_signals();
  opts.stop_requested = [] { return platform::stop_signalled(); };
  TrackSummary s;
  long long dropped = 0;
  if (a.sequential) {
    s = track_sequential(in, space, opts, writer);
  } else {
    PipelineRunOptions run;
    run.writer = &writer;
    run.policy = in.info.live ? pipeline::OverloadPolicy::kLive : pipeline::OverloadPolicy::kReplay;
    run.idle_spin_us = a.spin_us;
    run.pin = a.pin;
    const PipelineRunResult r = track_pipelined(in, space, opts, run);
    s = r.summary;
    dropped = static_cast<long long>(r.report.frames_dropped);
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
  if (!a.mqtt.empty()) report_mqtt(writer);
  spdlog::info("{} frames: {} ok, {} lost, {} no hand, {} searching, {} pose failed, {} bad; {:.2f} ms per frame (max {:.2f}), {:.1f} s",
               s.frames, s.ok, s.lost, s.no_hand, s.searching, s.pose_failed, s.bad, s.track_ms_mean, s.track_ms_max,
               s.wall_seconds);
  if (s.bad > 0) spdlog::warn("{} bad frames (status bad_frame in the CSV)", s.bad);
  if (!s.output_ok || !closed) throw OutputError(writer.error_message());
  if (s.interrupted) return exit_code::kInterrupted;
  if (const std::string why = in.source->early_end(); !why.empty()) throw InputError(why);
  // Every row read before is written and flushed (writer.close() above); the
  // device failure is still the run's outcome.
  if (s.device_lost)
    throw DeviceError(fmt::format("{}: device lost after {} frames captured ({} tracked, their rows are written; {} "
                                  "dropped)",
                                  input, s.frames + dropped, s.frames, dropped));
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
      sub.add_flag("--live-out", a->live_out,
                     "Write --out in place, each row flushed whole as it is tracked, for a program that follows "
                     "the file (default: a temporary file renamed onto --out when the run ends)");
      sub.add_option("--udp", a->udp,
                     "Also send each row as one JSON line per UDP datagram to HOST:PORT (PORT alone: 127.0.0.1)")
          ->check(udp_target_validator());
      sub.add_option("--mqtt", a->mqtt,
                     "Also publish each row as one JSON message to an MQTT broker, HOST[:PORT]/TOPIC (port 1883); "
                     "a broker away costs messages (counted at the end), not the run")
          ->check(mqtt_target_validator());
      sub.add_option("--mqtt-qos", a->mqtt_qos,
                     "MQTT delivery: 0 = at most once (dropped while the broker is away), 1 = at least once "
                     "(queued, up to 64, and resent after reconnecting)")
          ->capture_default_str()->check(CLI::IsMember({0, 1}));
      sub.add_option("--debug-maps", a->debug_maps,
                     "Write pictures of what the tracker sees (frame, hand probability, silhouette, edges) into this "
                     "folder, one PNG per --debug-every frames (runs --sequential)");
      sub.add_option("--debug-every", a->debug_every, "--debug-maps: a picture every N frames")
          ->capture_default_str()->check(CLI::Range(1, 1000000));
      sub.add_option("--replay-fps", a->replay_fps,
                     "Deliver a sequence or video file's frames at this rate, like a camera (latency and live-sink "
                     "tests); default: as fast as they decode")
          ->check(CLI::Range(0.1, 1000.0));
      add_source_limit_options(sub, a->source_options);
      sub.add_option("--stall-timeout", a->stall_timeout_s,
                     "Live sources: end the run (exit 4) after this many seconds without a frame; 0 = wait forever")
          ->capture_default_str()->check(CLI::Range(0.0, 86400.0));
      add_spin_option(sub, a->spin_us);
      add_pin_option(sub, a->pin);
      sub.add_flag("--sequential", a->sequential, "Run the stages one after another on one thread (reference mode)");
      sub.add_option("--keypoints", a->keypoints,
                     "Learned hand keypoints (MediaPipe Hands networks) as observations: on = start, palm pose and "
                     "likelihood; init = only to start and recover; off = the paper's tracker alone; auto = on "
                     "unless an initial state is given")
          ->capture_default_str()->check(CLI::IsMember({"auto", "on", "init", "off"}));
      sub.add_option("--landmark-model", a->landmark_model, "Hand networks: full or lite")
          ->capture_default_str()->check(CLI::IsMember({"full", "lite"}));
      sub.add_flag("--stills", a->stills,
                   "SEQ_DIR is a folder of independent images (sizes may differ): each is tracked on its own, "
                   "its position in the sorted folder is its frame index");
      sub.add_option("--pose-from", a->pose_from, "Take the global pose of each frame from this pose CSV (articulation only)");
      a->tracker.add_to(sub);
      return [a] { return run_track(*a); };
    },
    20);

}  // namespace
}  // namespace handcap::app
