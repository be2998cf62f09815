#include "engine/model/hand_model.hpp"

#include <algorithm>
#include <cmath>

#include "engine/io/hand_json.hpp"
#include "engine/data/embedded.hpp"

namespace handcap {

std::array<JointLimit, kJointsPerFinger> default_limits(int finger) {
  // formats.md: the limits of `thumb` for the thumb, of `index` for the others.
  if (finger == kThumb) return {{{-10, 70}, {-20, 40}, {0, 60}, {-10, 80}}};
  return {{{-10, 90}, {-25, 25}, {0, 110}, {0, 80}}};
}

const HandModel& default_hand_model() {
  static const HandModel model = parse_hand_json(embedded::hand_default_json(), "<built-in hand model>");
  return model;
}

JointAngles clamp_to_limits(const HandModel& model, const JointAngles& joints) {
  JointAngles out = joints;
  for (int f = 0; f < kFingers; ++f)
    for (int j = 0; j < kJointsPerFinger; ++j) {
      const JointLimit& lim = model.fingers[f].limits[j];
      double& a = out[joint_index(f, j)];
      a = std::clamp(a, lim.lo, lim.hi);
    }
  return out;
}

bool within_limits(const HandModel& model, const JointAngles& joints, double tolerance_deg) {
  for (int f = 0; f < kFingers; ++f)
    for (int j = 0; j < kJointsPerFinger; ++j) {
      const JointLimit& lim = model.fingers[f].limits[j];
      const double a = joints[joint_index(f, j)];
      if (!(a >= lim.lo - tolerance_deg && a <= lim.hi + tolerance_deg)) return false;
    }
  return true;
}

bool is_left_hand(const HandModel& model) { return model.fingers[kThumb].base.x() < 0.0; }

HandModel mirrored(const HandModel& model) {
  HandModel out = model;
  out.name = model.name + "-mirrored";
  out.palm_polygon.assign(model.palm_polygon.rbegin(), model.palm_polygon.rend());
  for (auto& p : out.palm_polygon) p.x() = -p.x();
  out.wrist.x() = -out.wrist.x();
  for (auto& f : out.fingers) {
    f.base.x() = -f.base.x();
    f.rest_angle_deg = -f.rest_angle_deg;
    f.twist_deg = -f.twist_deg;
    const JointLimit abd = f.limits[kAbd];
    f.limits[kAbd] = {-abd.hi, -abd.lo};
  }
  return out;
}

JointAngles mirrored_joints(const JointAngles& joints) {
  JointAngles out = joints;
  for (int f = 0; f < kFingers; ++f) out[joint_index(f, kAbd)] = -out[joint_index(f, kAbd)];
  return out;
}

HandModel scaled(const HandModel& model, double factor) {
  HandModel out = model;
  for (auto& p : out.palm_polygon) p *= factor;
  out.wrist *= factor;
  for (auto& f : out.fingers) {
    f.base *= factor;
    for (auto& l : f.lengths) l *= factor;
    for (auto& w : f.widths) w *= factor;
  }
  return out;
}

double hand_reach_mm(const HandModel& model) {
  double reach = 0.0;
  for (const Eigen::Vector2d& v : model.palm_polygon) reach = std::max(reach, v.norm());
  for (const FingerModel& f : model.fingers)
    reach = std::max(reach, f.base.norm() + f.lengths[0] + f.lengths[1] + f.lengths[2]);
  return reach;
}

double polygon_signed_area(const std::vector<Eigen::Vector2d>& polygon) {
  double a = 0.0;
  const size_t n = polygon.size();
  for (size_t i = 0; i < n; ++i) {
    const auto& p = polygon[i];
    const auto& q = polygon[(i + 1) % n];
    a += p.x() * q.y() - q.x() * p.y();
  }
  return 0.5 * a;
}

namespace {
double cross(const Eigen::Vector2d& o, const Eigen::Vector2d& a, const Eigen::Vector2d& b) {
  return (a.x() - o.x()) * (b.y() - o.y()) - (a.y() - o.y()) * (b.x() - o.x());
}
bool on_segment(const Eigen::Vector2d& p, const Eigen::Vector2d& q, const Eigen::Vector2d& r) {
  return std::min(p.x(), r.x()) <= q.x() && q.x() <= std::max(p.x(), r.x()) &&
         std::min(p.y(), r.y()) <= q.y() && q.y() <= std::max(p.y(), r.y());
}
bool segments_intersect(const Eigen::Vector2d& a, const Eigen::Vector2d& b, const Eigen::Vector2d& c,
                        const Eigen::Vector2d& d) {
  const double d1 = cross(c, d, a), d2 = cross(c, d, b), d3 = cross(a, b, c), d4 = cross(a, b, d);
  if (((d1 > 0 && d2 < 0) || (d1 < 0 && d2 > 0)) && ((d3 > 0 && d4 < 0) || (d3 < 0 && d4 > 0))) return true;
  if (d1 == 0 && on_segment(c, a, d)) return true;
  if (d2 == 0 && on_segment(c, b, d)) return true;
  if (d3 == 0 && on_segment(a, c, b)) return true;
  if (d4 == 0 && on_segment(a, d, b)) return true;
  return false;
}
}  // namespace

bool polygon_is_simple(const std::vector<Eigen::Vector2d>& polygon) {
  const size_t n = polygon.size();
  if (n < 3) return false;
  for (size_t i = 0; i < n; ++i) {
    if ((polygon[i] - polygon[(i + 1) % n]).norm() == 0.0) return false;  // repeated vertex
    for (size_t j = i + 1; j < n; ++j) {
      const bool adjacent = (j == i + 1) || (i == 0 && j == n - 1);
      if (adjacent) continue;
      if (segments_intersect(polygon[i], polygon[(i + 1) % n], polygon[j], polygon[(j + 1) % n])) return false;
    }
  }
  return true;
}

}  // namespace handcap
