#include "engine/eval/accuracy.hpp"

#include <cmath>
#include <map>

#include <fmt/format.h>
#include <nlohmann/json.hpp>

#include "engine/model/kinematics.hpp"
#include "platform/errors.hpp"

namespace handcap {

std::array<AccuracyReport::Figure, 6> AccuracyReport::paper_six() const {
  return {{{"x translation (px)", tx, 3.98},
           {"rotation (deg)", psi, 3.42},
           {"index PIP (deg)", joints[joint_index(kIndex, kFlex2)], 8.46},
           {"middle MCP flexion (deg)", joints[joint_index(kMiddle, kFlex1)], 4.96},
           {"ring PIP (deg)", joints[joint_index(kRing, kFlex2)], 5.79},
           {"ring MCP abduction (deg)", joints[joint_index(kRing, kAbd)], 1.52}}};
}

AccuracyReport evaluate_accuracy(const HandModel& model, const std::vector<PoseRecord>& truth,
                                 const std::vector<PoseRecord>& estimate) {
  if (truth.empty()) throw InputError("ground truth has no rows");
  AccuracyReport r;
  std::map<int, const PoseRecord*> by_frame;
  for (const auto& e : estimate) by_frame[e.frame] = &e;
  const PoseRecord* last = estimate.empty() ? nullptr : &estimate.front();
  for (const auto& t : truth) {
    const auto it = by_frame.find(t.frame);
    const PoseRecord* e = nullptr;
    if (it != by_frame.end()) {
      e = it->second;
      last = e;
    } else {
      ++r.missing;
      e = last;
    }
    if (!e) continue;
    if (!e->status.empty() && e->status != "ok") ++r.not_ok;
    ++r.frames;
    r.tx += std::abs(e->pose.tx - t.pose.tx);
    r.ty += std::abs(e->pose.ty - t.pose.ty);
    r.psi += std::abs(wrap_deg(in_plane_rotation_deg(e->pose.R) - in_plane_rotation_deg(t.pose.R)));
    r.rotation3d += rotation_angle_between_deg(e->pose.R, t.pose.R);
    for (int j = 0; j < kJoints; ++j) r.joints[j] += std::abs(e->joints[j] - t.joints[j]);
    const auto ke = project_keypoints(model, e->pose, e->joints);
    const auto kt = project_keypoints(model, t.pose, t.joints);
    double kp = 0;
    for (int k = 0; k < kKeypoints; ++k) kp += (ke[k] - kt[k]).norm();
    kp /= kKeypoints;
    r.keypoints += kp;
    r.max_keypoints = std::max(r.max_keypoints, kp);
  }
  if (r.frames == 0) throw InputError("no estimate rows to evaluate");
  const double n = r.frames;
  r.tx /= n;
  r.ty /= n;
  r.psi /= n;
  r.rotation3d /= n;
  r.keypoints /= n;
  r.joints_mean = 0;
  for (auto& j : r.joints) {
    j /= n;
    r.joints_mean += j / kJoints;
  }
  return r;
}

std::string accuracy_table(const AccuracyReport& r) {
  std::string out;
  auto line = [&](std::string_view name, double v, double paper = -1) {
    if (paper >= 0)
      out += fmt::format("  {:<28} {:>8.2f} {:>8.2f}\n", name, v, paper);
    else
      out += fmt::format("  {:<28} {:>8.2f}\n", name, v);
  };
  out += fmt::format("accuracy over {} frames (mean absolute error)\n", r.frames);
  out += fmt::format("  {:<28} {:>8} {:>8}\n", "paper's figures", "ours", "paper");
  for (const auto& f : r.paper_six()) line(f.name, f.value, f.paper);
  out += "  global pose\n";
  line("y translation (px)", r.ty);
  line("3-D rotation (deg)", r.rotation3d);
  line("21 keypoints (px)", r.keypoints);
  line("all joints, mean (deg)", r.joints_mean);
  out += "  joints (deg)\n";
  for (int j = 0; j < kJoints; ++j) line(kJointColumns[j], r.joints[j]);
  if (r.missing || r.not_ok) out += fmt::format("  ({} frames without a row, {} rows not ok)\n", r.missing, r.not_ok);
  return out;
}

std::string accuracy_json(const AccuracyReport& r) {
  nlohmann::ordered_json j;
  j["frames"] = r.frames;
  j["missing"] = r.missing;
  j["not_ok"] = r.not_ok;
  nlohmann::ordered_json six = nlohmann::ordered_json::array();
  for (const auto& f : r.paper_six()) six.push_back({{"name", f.name}, {"value", f.value}, {"paper", f.paper}});
  j["paper"] = six;
  j["tx_px"] = r.tx;
  j["ty_px"] = r.ty;
  j["psi_deg"] = r.psi;
  j["rotation3d_deg"] = r.rotation3d;
  j["keypoints_px"] = r.keypoints;
  j["keypoints_worst_frame_px"] = r.max_keypoints;
  j["joints_mean_deg"] = r.joints_mean;
  for (int k = 0; k < kJoints; ++k) j["joints_deg"][std::string(kJointColumns[k])] = r.joints[k];
  return j.dump(2) + "\n";
}

}  // namespace handcap
