// Tracker settings on the command line, shared by track, compare and bench.
#pragma once

#include <map>
#include <memory>
#include <string>

#include <CLI/CLI.hpp>
#include <fmt/format.h>

#include "engine/tracker/track_loop.hpp"
#include "engine/tracker/tracking_pipeline.hpp"
#include "engine/space/configuration_space.hpp"
#include "engine/tracker/tracker_config.hpp"
#include "engine/tracker/tracker_params.hpp"
#include "platform/sinks/mqtt_sink.hpp"
#include "platform/sinks/udp_sink.hpp"
#include "platform/sources/frame_source.hpp"

namespace handcap::app {

// The tracker's choices (engine/tracker/tracker_config.hpp) as options.
struct TrackerCliOptions : TrackerConfig {
  std::string space_path;

  // `every_method`: the command runs all three samplers (compare), so there
  // is no --method and --particles sets the manifold method's count only.
  // `refine_flag`: the command takes --no-refine from here (compare has its own).
  void add_to(CLI::App& sub, bool every_method = false, bool refine_flag = true) {
    if (!every_method)
      sub.add_option("--method", method, "Articulation sampler: manifold (the paper's), condensation, random")
          ->capture_default_str()->check(CLI::IsMember({"manifold", "condensation", "random"}));
    sub.add_option("--particles", particles,
                   every_method ? "Samples of the manifold method (default 60, per finger when factorised); the baselines keep the "
                                  "paper's (CONDENSATION 3000, random 5000)"
                                : "Samples per frame (default: manifold 60 per finger, condensation 3000, random 5000)")
        ->check(CLI::Range(1, kMaxParticles));
    sub.add_option("--threads", threads, "Threads for the particle weighting")->capture_default_str()->check(CLI::Range(1, kMaxThreads));
    sub.add_option("--seed", seed, "Random seed (same seed, same output, any thread count)")->capture_default_str();
    sub.add_option("--iterations", iterations, "Divide-and-conquer passes per frame")->capture_default_str()->check(CLI::Range(1, kMaxIterations));
    if (refine_flag)
      sub.add_flag("--no-refine", no_refine, "Skip the joint-space refinement (the paper's method alone)");
    sub.add_option("--space", space_path, "Configuration space (space.json from learn-space; default: the shipped one)");
    sub.add_option("--param", params, "Set a tracker parameter NAME=VALUE (repeatable; `handcap params` lists them)")
        ->check(CLI::Validator([](std::string& text) { return tracker_param_error(text); }, "NAME=VALUE"));
  }

  // The configuration space to track in (loaded once per run).
  const space::ConfigurationSpace& space() {
    if (space_path.empty()) return space::default_space();
    if (!loaded_space) loaded_space = std::make_shared<space::ConfigurationSpace>(space::read_space_json(space_path));
    return *loaded_space;
  }
  std::shared_ptr<space::ConfigurationSpace> loaded_space;  // shared by copies
};

// --spin-us of the pipelined commands (PipelineRunOptions::idle_spin_us).
inline void add_spin_option(CLI::App& sub, int& spin_us) {
  sub.add_option("--spin-us", spin_us,
                 "Idle pipeline stages poll this many microseconds before sleeping: -1 = two frame intervals "
                 "for a camera or paced replay, else 0 (low latency while frames keep coming); 0 = sleep at "
                 "once (least CPU)")
      ->capture_default_str()
      ->check(CLI::Range(-1, 10000000));
}

// --pin of the pipelined commands (PipelineRunOptions::pin).
inline void add_pin_option(CLI::App& sub, PinThreads& pin) {
  static const std::map<std::string, PinThreads> kChoices = {
      {"auto", PinThreads::kAuto}, {"on", PinThreads::kOn}, {"off", PinThreads::kOff}};
  sub.add_option("--pin", pin,
                 "Thread placement: on = every stage thread on the first allowed CPU and the weighting workers "
                 "on the others; off = left to the scheduler; auto = on for a camera or paced replay, off for "
                 "a file read as fast as it decodes")
      // The description names the choices: the default one would print the
      // enum's values, which are bytes (control characters).
      ->transform(CLI::CheckedTransformer(kChoices, CLI::ignore_case).description("{auto,on,off}"))
      ->default_str("auto");
}

// --udp's HOST:PORT checked while the command line is parsed (exit 2).
inline CLI::Validator udp_target_validator() {
  return CLI::Validator(
      [](std::string& text) {
        try {
          std::string host;
          uint16_t port = 0;
          platform::parse_udp_target(text, host, port);
          return std::string();
        } catch (const std::exception& e) {
          return std::string(e.what());
        }
      },
      "HOST:PORT");
}

// The edge stage's --param values checked against the frame size before
// anything runs (a usage error, exit 2, not the stage's std::invalid_argument).
inline void check_edge_params(const TrackOptions& options, int width, int height) {
  try {
    kernels::EdgeExtractor::check(width, height, edge_params_for(options));
  } catch (const std::invalid_argument& e) {
    throw CLI::ValidationError("--param", fmt::format("{} for {}x{} frames", e.what(), width, height));
  }
}

// --mqtt's HOST[:PORT]/TOPIC checked while the command line is parsed (exit 2).
inline CLI::Validator mqtt_target_validator() {
  return CLI::Validator(
      [](std::string& text) {
        try {
          platform::parse_mqtt_target(text);
          return std::string();
        } catch (const std::exception& e) {
          return std::string(e.what());
        }
      },
      "HOST[:PORT]/TOPIC");
}

// The frame sources' resource limits (platform::SourceOptions).
inline void add_source_limit_options(CLI::App& sub, platform::SourceOptions& o) {
  sub.add_option("--max-frame-pixels", o.max_frame_pixels,
                 "Refuse frames larger than this many pixels (exit 3) before allocating for them")
      ->capture_default_str()
      ->check(CLI::Range(256LL, platform::kMaxImagePixels));
  sub.add_option("--max-missing-frames", o.max_missing_frames,
                 "A numbered sequence ends (exit 3, rows so far written) after this many missing frame files in a "
                 "row; 0 = never")
      ->capture_default_str()
      ->check(CLI::Range(0LL, 10000000LL));
}

}  // namespace handcap::app
