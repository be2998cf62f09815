// handcap export-bvh: a pose CSV (tracker output or truth.csv) as BVH motion
// for Blender and other animation tools (engine/io/bvh.hpp, docs/sources.md).
#include <cmath>
#include <cstdio>

#include <spdlog/spdlog.h>

#include "apps/handcap/command.hpp"
#include "apps/handcap/options.hpp"
#include "apps/handcap/output_checks.hpp"
#include "engine/io/bvh.hpp"
#include "engine/io/hand_json.hpp"
#include "engine/io/pose_csv.hpp"

namespace handcap::app {
namespace {

struct ExportBvhArgs {
  std::string csv;
  std::string hand;
  std::string out;
  std::string size;
  std::string principal;
  BvhOptions options;
};

int run_export_bvh(const ExportBvhArgs& a) {
  BvhOptions o = a.options;
  if (!a.size.empty() && !a.principal.empty())
    throw CLI::ValidationError("--principal", "give either --size or --principal, not both");
  if (!a.size.empty()) {
    int width = 0, height = 0;
    parse_size(a.size, width, height);
    // Pixel centres are at integer coordinates (formats.md section 1).
    o.principal_point = Eigen::Vector2d(0.5 * (width - 1), 0.5 * (height - 1));
  }
  if (!a.principal.empty()) {
    double cx = 0, cy = 0;
    char tail = 0;
    if (std::sscanf(a.principal.c_str(), "%lf,%lf%c", &cx, &cy, &tail) != 2 || !std::isfinite(cx) || !std::isfinite(cy))
      throw CLI::ValidationError("--principal", "expected CX,CY in pixels, got \"" + a.principal + "\"");
    o.principal_point = Eigen::Vector2d(cx, cy);
  }
  check_outputs({{"--out", a.out}}, {{"pose CSV", a.csv}, {"hand model", a.hand}});
  const HandModel model = a.hand.empty() ? default_hand_model() : read_hand_json(a.hand);
  const std::vector<PoseRecord> rows = read_pose_csv(a.csv);
  write_bvh(a.out, model, rows, o);
  if (a.out != "-") spdlog::info("wrote {} frames to {}", rows.size(), a.out);
  return 0;
}

const RegisterCommand reg(
    "export-bvh", "Write a pose CSV as BVH motion (Blender, animation tools)",
    [](CLI::App& sub) -> RunFn {
      auto a = std::make_shared<ExportBvhArgs>();
      sub.add_option("CSV", a->csv, "Pose CSV (tracker output, truth.csv)")->required();
      sub.add_option("--hand", a->hand, "hand.json the poses refer to (default: the built-in model)");
      sub.add_option("--out", a->out, "Output .bvh, - for stdout")->required();
      sub.add_option("--fps", a->options.fps, "Frame rate of the rows")->capture_default_str()->check(CLI::Range(0.001, 10000.0));
      sub.add_option("--size", a->size, "Image size WxH: its centre is the principal point");
      sub.add_option("--principal", a->principal, "Principal point CX,CY in px (default: frame 0's tx,ty)");
      sub.add_option("--depth0", a->options.depth0_mm, "Palm distance from the camera at frame 0, mm (depth scale)")
          ->capture_default_str()->check(CLI::Range(1.0, 100000.0));
      return [a] { return run_export_bvh(*a); };
    },
    60);

}  // namespace
}  // namespace handcap::app
