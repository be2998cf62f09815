// handcap space-fit: how well the configuration space describes a set of
// postures (docs/sampler.md): the ground truth of a pose CSV, or CyberGlove
// recordings prepared as for learn-space (neutral thumb-abduction reference,
// clamped to the model's limits). Per posture theta (right hand, degrees):
//   recon     mean |to_joints(from_joints(theta)) - theta| over the 20 joints:
//             what the space itself loses (PCA and the DIP/PIP ratio it was
//             learned with);
//   manifold  the same for the projection onto the nearest L_ij (eq. 1,
//             section 4.1), with its distance in space units;
//   basis     the same for the nearest of the 28 basis states;
//   finger    the same for the projection of each finger onto the nearest
//             of its own segments with DIP = r PIP (the factorised
//             sampler's manifolds, FilterParams::factorised; --param-free:
//             the defaults, curled ends at the flexion limits, hook state).
// Each as mean / median / 90th percentile over the postures, with the paper's
// four joints (index PIP, middle MCP, ring PIP, ring abduction) for each.
#include <algorithm>
#include <array>
#include <cmath>
#include <cstdio>
#include <string>
#include <vector>

#include <fmt/format.h>
#include <nlohmann/json.hpp>

#include "apps/handcap/command.hpp"
#include "apps/handcap/tracker_options.hpp"
#include "engine/filter/articulation_filter.hpp"
#include "engine/io/hand_json.hpp"
#include "engine/io/pose_csv.hpp"
#include "engine/space/glove_data.hpp"
#include "platform/errors.hpp"

namespace handcap::app {
namespace {

struct SpaceFitArgs {
  std::vector<std::string> truth;
  std::vector<std::string> glove;
  std::string space_path;
  bool json = false;
};

struct Stat {
  std::vector<double> mean_abs;                  // per posture
  std::array<std::vector<double>, 4> paper{};    // per posture: the four joints' |error|
  std::vector<double> distance;                  // space units (manifold only)
};

constexpr std::array<int, 4> kPaperJoints = {joint_index(kIndex, kFlex2), joint_index(kMiddle, kFlex1),
                                             joint_index(kRing, kFlex2), joint_index(kRing, kAbd)};
constexpr std::array<const char*, 4> kPaperNames = {"index_pip", "middle_mcp", "ring_pip", "ring_abd"};

void add(Stat& s, const JointAngles& truth, const JointAngles& approx) {
  double e = 0.0;
  for (int k = 0; k < kJoints; ++k) e += std::fabs(truth[k] - approx[k]) / kJoints;
  s.mean_abs.push_back(e);
  for (size_t p = 0; p < kPaperJoints.size(); ++p)
    s.paper[p].push_back(std::fabs(truth[kPaperJoints[p]] - approx[kPaperJoints[p]]));
}

nlohmann::ordered_json summary(std::vector<double> v) {
  if (v.empty()) return nullptr;
  std::sort(v.begin(), v.end());
  double m = 0.0;
  for (const double x : v) m += x / static_cast<double>(v.size());
  auto q = [&](double f) { return v[static_cast<size_t>(f * static_cast<double>(v.size() - 1))]; };
  return {{"mean", m}, {"median", q(0.5)}, {"p90", q(0.9)}};
}

int run_space_fit(const SpaceFitArgs& a) {
  TrackerCliOptions cli;
  cli.space_path = a.space_path;
  const space::ConfigurationSpace& sp = cli.space();
  const HandModel model = default_hand_model();
  std::vector<JointAngles> postures;
  for (const auto& path : a.truth)
    for (const auto& r : read_pose_csv(path)) postures.push_back(r.joints);
  if (!a.glove.empty()) {
    space::GloveSamples g = space::read_glove_files(a.glove, space::GloveReadOptions{});
    space::reference_to_neutral(g, space::NeutralMode::kThumbAndAbduction);
    space::clamp_to_model_limits(g, model);
    postures.insert(postures.end(), g.joints.begin(), g.joints.end());
  }
  if (postures.empty()) throw InputError("no postures: give pose CSVs or --glove recordings");
  // The factorised sampler's segments (its configure() needs no likelihood).
  ArticulationFilter filter;
  FilterParams fp;
  fp.particles = 1;
  filter.configure(sp, model, fp, nullptr, nullptr);

  Stat recon, manifold, basis, finger;
  for (const JointAngles& theta : postures) {
    const space::ConfigVector x = sp.from_joints(theta);
    add(recon, theta, sp.to_joints(x));
    const space::ManifoldPoint m = sp.nearest_manifold(x);
    add(manifold, theta, clamp_to_limits(model, sp.to_joints(m.point)));
    manifold.distance.push_back(m.distance);
    double best = 1e300;
    JointAngles best_joints{};
    for (const auto& b : sp.basis()) {
      double d = 0.0;
      for (int k = 0; k < kJoints; ++k) d += std::fabs(b.joints[k] - theta[k]);
      if (d < best) {
        best = d;
        best_joints = b.joints;
      }
    }
    add(basis, theta, best_joints);
    JointAngles proj = theta;
    for (int f = 0; f < kFingers; ++f) {
      std::array<double, kJointsPerFinger> y{};
      for (int k = 0; k < kJointsPerFinger; ++k) y[static_cast<size_t>(k)] = theta[joint_index(f, k)];
      const auto near = filter.nearest_finger_segment(f, y, false);
      const auto& seg = filter.finger_segments(f)[static_cast<size_t>(near.segment)];
      const auto& e = filter.finger_states(f)[static_cast<size_t>(seg.first)];
      const auto& c = filter.finger_states(f)[static_cast<size_t>(seg.second)];
      for (int k = 0; k < kJointsPerFinger; ++k)
        proj[joint_index(f, k)] =
            e[static_cast<size_t>(k)] + near.s * (c[static_cast<size_t>(k)] - e[static_cast<size_t>(k)]);
      if (f != kThumb) proj[joint_index(f, kFlex3)] = fp.dip_pip_ratio * proj[joint_index(f, kFlex2)];
    }
    add(finger, theta, proj);
  }
  nlohmann::ordered_json j;
  j["postures"] = postures.size();
  for (const auto& [name, st] : {std::pair<const char*, const Stat*>{"recon", &recon}, {"manifold", &manifold},
                                 {"basis", &basis}, {"finger", &finger}}) {
    nlohmann::ordered_json e;
    e["joints_mean_abs_deg"] = summary(st->mean_abs);
    for (size_t p = 0; p < kPaperNames.size(); ++p) e[kPaperNames[p]] = summary(st->paper[p]);
    if (!st->distance.empty()) e["distance"] = summary(st->distance);
    j[name] = e;
  }
  if (a.json) {
    std::printf("%s\n", j.dump(2).c_str());
    return 0;
  }
  std::printf("%zu postures; joint error of each approximation, deg: mean / median / p90\n", postures.size());
  std::printf("%-10s %-22s %-22s %-22s %-22s %-22s\n", "", "all 20 joints", "index PIP", "middle MCP", "ring PIP",
              "ring abd");
  auto cell = [](const nlohmann::ordered_json& s) {
    return fmt::format("{:.2f} / {:.2f} / {:.2f}", s["mean"].get<double>(), s["median"].get<double>(),
                       s["p90"].get<double>());
  };
  for (const char* name : {"recon", "manifold", "basis", "finger"}) {
    const auto& e = j[name];
    std::printf("%-10s %-22s %-22s %-22s %-22s %-22s\n", name, cell(e["joints_mean_abs_deg"]).c_str(),
                cell(e["index_pip"]).c_str(), cell(e["middle_mcp"]).c_str(), cell(e["ring_pip"]).c_str(),
                cell(e["ring_abd"]).c_str());
  }
  std::printf("manifold distance (space units): %s\n", cell(j["manifold"]["distance"]).c_str());
  return 0;
}

const RegisterCommand reg(
    "space-fit", "How far postures (ground truth, glove recordings) lie from the configuration space's manifolds",
    [](CLI::App& sub) -> RunFn {
      auto a = std::make_shared<SpaceFitArgs>();
      sub.add_option("TRUTH", a->truth, "Pose CSVs whose joint angles are the postures (e.g. seq/truth.csv)");
      sub.add_option("--glove", a->glove, "CyberGlove recordings (as for learn-space) as postures too");
      sub.add_option("--space", a->space_path, "Configuration space (default: the shipped one)");
      sub.add_flag("--json", a->json, "Print JSON instead of the table");
      return [a] { return run_space_fit(*a); };
    },
    92);

}  // namespace
}  // namespace handcap::app
