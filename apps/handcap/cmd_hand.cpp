// handcap hand: derive a hand model (mirror to a left hand, scale, perturb the
// segment lengths) from the built-in model or a hand.json, e.g. to test the
// tracker on other users' hands.
#include <spdlog/spdlog.h>

#include "apps/handcap/command.hpp"
#include "engine/io/hand_json.hpp"
#include "kernels/random/counter_rng.hpp"

namespace handcap::app {
namespace {

struct HandArgs {
  std::string in, out = "-";
  bool left = false;
  double scale = 1.0;
  double perturb = 0.0;
  uint64_t seed = 1;
};

int run_hand(const HandArgs& a) {
  HandModel m = a.in.empty() ? default_hand_model() : read_hand_json(a.in);
  if (a.left && !is_left_hand(m)) m = mirrored(m);
  m = scaled(m, a.scale);
  if (a.perturb > 0) {
    kernels::CounterRng rng(kernels::stream_key(a.seed, 0x68616e64ull));
    for (auto& f : m.fingers)
      for (auto& l : f.lengths) l *= 1.0 + a.perturb * (2.0 * rng.uniform() - 1.0);
  }
  m.name = (m.name.empty() ? "hand" : m.name) + (a.left ? "-left" : "") +
           (a.scale != 1.0 ? "-scaled" : "") + (a.perturb > 0 ? "-perturbed" : "");
  if (a.out == "-") {
    std::fputs(hand_json_string(m).c_str(), stdout);
  } else {
    write_hand_json(a.out, m);
    spdlog::info("wrote {}", a.out);
  }
  return 0;
}

const RegisterCommand reg(
    "hand", "Derive a hand model: mirror to a left hand, scale, perturb segment lengths",
    [](CLI::App& sub) -> RunFn {
      auto a = std::make_shared<HandArgs>();
      sub.add_option("--from", a->in, "Input hand.json (default: the built-in model)")->check(CLI::ExistingFile);
      sub.add_option("--out", a->out, "Output hand.json, - for stdout")->capture_default_str();
      sub.add_flag("--left", a->left, "Mirror into a left hand (thumb at -x)");
      sub.add_option("--scale", a->scale, "Scale every length")->capture_default_str()->check(CLI::Range(0.2, 5.0));
      sub.add_option("--perturb", a->perturb, "Perturb each segment length by up to this fraction")
          ->capture_default_str()->check(CLI::Range(0.0, 0.5));
      sub.add_option("--seed", a->seed, "Seed of the perturbation")->capture_default_str();
      return [a] { return run_hand(*a); };
    },
    90);

}  // namespace
}  // namespace handcap::app
