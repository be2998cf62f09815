// handcap synth: write a synthetic sequence folder with ground truth (paper 6.1).
#include <cstdio>
#include <regex>

#include <spdlog/spdlog.h>

#include "apps/handcap/command.hpp"
#include "apps/handcap/options.hpp"
#include "engine/io/hand_json.hpp"
#include "engine/synth/synth.hpp"
#include "platform/terminal/progress.hpp"

namespace handcap::app {
namespace {

struct SynthArgs {
  std::string out_dir;
  std::string hand;
  std::string size = "640x480";
  std::vector<std::string> blank;
  synth::SynthOptions options;
};

int run_synth(const SynthArgs& a) {
  synth::SynthOptions o = a.options;
  parse_size(a.size, o.motion.width, o.motion.height);
  for (const auto& b : a.blank) {
    int first = 0, count = 0;
    if (std::sscanf(b.c_str(), "%d:%d", &first, &count) != 2 || first < 0 || count <= 0)
      throw CLI::ValidationError("--blank", "expected FIRST:COUNT, got \"" + b + "\"");
    o.blank.emplace_back(first, count);
  }
  const HandModel model = a.hand.empty() ? default_hand_model() : read_hand_json(a.hand);
  platform::Progress progress("synth " + a.out_dir, o.motion.frames);
  synth::write_sequence(a.out_dir, model, o, [&](int done, int) { progress.update(done); });
  progress.finish();
  spdlog::info("wrote {} frames ({}x{}, seed {}) to {}", o.motion.frames, o.motion.width, o.motion.height,
               o.motion.seed, a.out_dir);
  return 0;
}

const RegisterCommand reg(
    "synth", "Write a synthetic sequence folder (frames, hand.json, init.csv, truth.csv)",
    [](CLI::App& sub) -> RunFn {
      auto a = std::make_shared<SynthArgs>();
      auto& m = a->options.motion;
      auto& r = a->options.render;
      sub.add_option("OUT_DIR", a->out_dir, "Folder to write (created)")->required();
      sub.add_option("--frames", m.frames, "Number of frames")->capture_default_str()->check(CLI::Range(1, 1000000));
      sub.add_option("--seed", m.seed, "Random seed (same seed, same sequence)")->capture_default_str();
      sub.add_option("--hand", a->hand, "hand.json to render (default: the built-in model)")->check(CLI::ExistingFile);
      sub.add_option("--noise", r.noise_sigma, "Sensor noise sigma, grey levels")->capture_default_str()->check(CLI::Range(0.0, 100.0));
      sub.add_option("--blur", r.blur_px, "Gaussian blur sigma, pixels")->capture_default_str()->check(CLI::Range(0.0, 20.0));
      sub.add_option("--size", a->size, "Frame size WxH")->capture_default_str();
      sub.add_option("--speed", m.speed, "Motion speed factor (2 = twice as fast)")->capture_default_str()->check(CLI::Range(0.05, 10.0));
      sub.add_flag("--rigid", m.rigid, "Hold the fingers still (open hand)");
      sub.add_flag("--random-start", m.random_start, "Start at a random place, turn and scale");
      sub.add_option("--translate", m.translate_x_px, "Horizontal translation amplitude, px")->capture_default_str();
      sub.add_option("--translate-y", m.translate_y_px, "Vertical translation amplitude, px")->capture_default_str();
      sub.add_option("--rotate", m.rotate_deg, "In-plane rotation amplitude, degrees")->capture_default_str();
      sub.add_option("--tilt", m.tilt_deg, "Out-of-plane tilt amplitude, degrees")->capture_default_str();
      sub.add_option("--scale-change", m.scale_frac, "Scale change amplitude (fraction)")->capture_default_str();
      sub.add_option("--scale", m.scale, "Rest scale in px/mm (0: fit the frame)")->capture_default_str();
      sub.add_option("--background", r.background, "Background grey level")->capture_default_str()->check(CLI::Range(0.0, 255.0));
      sub.add_option("--albedo", r.shading.albedo, "Hand grey level facing the light")->capture_default_str()->check(CLI::Range(0.0, 255.0));
      sub.add_option("--blank", a->blank, "Frames FIRST:COUNT rendered without the hand (repeatable)");
      return [a] { return run_synth(*a); };
    },
    10);

}  // namespace
}  // namespace handcap::app
