#include "engine/io/bvh.hpp"

#include <array>
#include <cerrno>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <iterator>
#include <string_view>

#include <Eigen/Geometry>
#include <fmt/format.h>

#include "engine/model/pose.hpp"
#include "platform/errors.hpp"
#include "platform/files/output_file.hpp"

namespace handcap {

namespace {

// Camera frame (y down, z forward) to the BVH world (y up, z toward the viewer).
const Eigen::Matrix3d kCameraToWorld = Eigen::Vector3d(1.0, -1.0, -1.0).asDiagonal();

constexpr const char* kJointNames[kFingers][3] = {
    {"cmc", "mcp", "ip"}, {"mcp", "pip", "dip"}, {"mcp", "pip", "dip"}, {"mcp", "pip", "dip"}, {"mcp", "pip", "dip"}};

// Values that print as zero print without a sign ("-0.000000000" confuses readers).
double clean(double v) { return std::abs(v) < 5e-10 ? 0.0 : v; }

double wrap_near(double angle, double near) {
  return angle + 360.0 * std::round((near - angle) / 360.0);
}

// Finger axes at zero joint angles (formats.md section 2 with abd = 0).
struct RestAxes {
  Eigen::Vector3d u0, w0;
};

RestAxes rest_axes(const FingerModel& fm) {
  const Eigen::Vector3d z(0, 0, 1);
  const double a = fm.rest_angle_deg * kRadPerDeg;
  const Eigen::Vector3d u(std::sin(a), std::cos(a), 0.0);
  const Eigen::Vector3d l = u.cross(z);
  const double tw = fm.twist_deg * kRadPerDeg;
  const Eigen::Vector3d n = std::cos(tw) * z + std::sin(tw) * l;
  return {u, u.cross(n)};
}

void append_offset(fmt::memory_buffer& out, int depth, const Eigen::Vector3d& v) {
  fmt::format_to(std::back_inserter(out), "{:{}}OFFSET {:.9f} {:.9f} {:.9f}\n", "", 2 * depth, clean(v.x()),
                 clean(v.y()), clean(v.z()));
}

void append_hierarchy(fmt::memory_buffer& out, const HandModel& model) {
  auto line = [&](int depth, std::string_view text) {
    fmt::format_to(std::back_inserter(out), "{:{}}{}\n", "", 2 * depth, text);
  };
  const char* kRotations = "CHANNELS 3 Zrotation Xrotation Yrotation";
  line(0, "HIERARCHY");
  line(0, "ROOT hand");
  line(0, "{");
  append_offset(out, 1, Eigen::Vector3d::Zero());
  line(1, "CHANNELS 6 Xposition Yposition Zposition Zrotation Xrotation Yrotation");
  const Eigen::Vector3d wrist(model.wrist.x(), model.wrist.y(), 0.0);
  line(1, "JOINT wrist");
  line(1, "{");
  append_offset(out, 2, wrist);
  line(2, kRotations);
  line(2, "End Site");
  line(2, "{");
  append_offset(out, 3, -wrist);
  line(2, "}");
  line(1, "}");
  for (int f = 0; f < kFingers; ++f) {
    const FingerModel& fm = model.fingers[f];
    const RestAxes axes = rest_axes(fm);
    for (int k = 0; k < 3; ++k) {
      const int depth = 1 + k;
      line(depth, fmt::format("JOINT {}_{}", kFingerNames[f], kJointNames[f][k]));
      line(depth, "{");
      append_offset(out, depth + 1,
                    k == 0 ? Eigen::Vector3d(fm.base.x(), fm.base.y(), 0.0) : Eigen::Vector3d(fm.lengths[k - 1] * axes.u0));
      line(depth + 1, kRotations);
    }
    line(4, "End Site");
    line(4, "{");
    append_offset(out, 5, fm.lengths[2] * axes.u0);
    line(4, "}");
    for (int k = 2; k >= 0; --k) line(1 + k, "}");
  }
  line(0, "}");
}

}  // namespace

Eigen::Matrix3d rotation_from_euler_zxy_deg(const Eigen::Vector3d& zxy) {
  return (Eigen::AngleAxisd(zxy[0] * kRadPerDeg, Eigen::Vector3d::UnitZ()) *
          Eigen::AngleAxisd(zxy[1] * kRadPerDeg, Eigen::Vector3d::UnitX()) *
          Eigen::AngleAxisd(zxy[2] * kRadPerDeg, Eigen::Vector3d::UnitY()))
      .toRotationMatrix();
}

Eigen::Vector3d euler_zxy_deg(const Eigen::Matrix3d& R, const Eigen::Vector3d& near) {
  // R = Rz(a) Rx(b) Ry(c):  R(2,1) = sin b,  (R(0,1), R(1,1)) = cos b (-sin a, cos a),
  // (R(2,0), R(2,2)) = cos b (-sin c, cos c).
  const double cb = std::hypot(R(0, 1), R(1, 1));
  Eigen::Vector3d first, second;
  if (cb > 1e-9) {
    const double a = std::atan2(-R(0, 1), R(1, 1)) * kDegPerRad;
    const double b = std::atan2(R(2, 1), cb) * kDegPerRad;
    const double c = std::atan2(-R(2, 0), R(2, 2)) * kDegPerRad;
    first = {a, b, c};
    second = {a + 180.0, 180.0 - b, c + 180.0};  // the same rotation with cos b < 0
  } else {
    // Gimbal lock (b = +-90): only a + c (b = 90) or a - c (b = -90) is defined;
    // keep c where it was and solve a.
    const double b = R(2, 1) > 0 ? 90.0 : -90.0;
    const double sum = std::atan2(R(1, 0), R(0, 0)) * kDegPerRad;
    const double c = near[2];
    first = {b > 0 ? sum - c : sum + c, b, c};
    second = first;
  }
  double best_distance = 0.0;
  Eigen::Vector3d best;
  for (int i = 0; i < 2; ++i) {
    Eigen::Vector3d v = i == 0 ? first : second;
    for (int k = 0; k < 3; ++k) v[k] = wrap_near(v[k], near[k]);
    const double distance = (v - near).squaredNorm();
    if (i == 0 || distance < best_distance) {
      best = v;
      best_distance = distance;
    }
  }
  return best;
}

std::array<Eigen::Matrix3d, kPatches> bvh_joint_rotations(const HandModel& model, const JointAngles& joints) {
  std::array<Eigen::Matrix3d, kPatches> out;
  for (int f = 0; f < kFingers; ++f) {
    const RestAxes axes = rest_axes(model.fingers[f]);
    // Abduction turns the finger about the palm normal z through p_0: u(a) =
    // Rz(-abd) u0 (a is measured from +y toward +x). Flexion turns each patch
    // about the width axis: d_k = Rot(w, T_k) u since w x u = n (formats.md).
    const Eigen::Matrix3d abduction =
        Eigen::AngleAxisd(-joints[joint_index(f, kAbd)] * kRadPerDeg, Eigen::Vector3d::UnitZ()).toRotationMatrix();
    auto flexion = [&](int slot) {
      return Eigen::AngleAxisd(joints[joint_index(f, slot)] * kRadPerDeg, axes.w0).toRotationMatrix();
    };
    out[patch_index(f, 0)] = abduction * flexion(kFlex1);
    out[patch_index(f, 1)] = flexion(kFlex2);
    out[patch_index(f, 2)] = flexion(kFlex3);
  }
  return out;
}

namespace {

// Farther than this from the first frame's palm (a kilometre) a root
// position is an error in the CSV, not motion.
constexpr double kMaxRootPositionMm = 1e6;

Eigen::Vector2d principal_point(const std::vector<PoseRecord>& rows, const BvhOptions& options) {
  return options.principal_point.value_or(Eigen::Vector2d(rows.front().pose.tx, rows.front().pose.ty));
}

// The palm centre in the camera frame, mm (bvh.hpp, "Root position").
Eigen::Vector3d camera_position(const Pose& p, const Eigen::Vector2d& centre, double s0, double depth0_mm) {
  return {(p.tx - centre.x()) / p.s, (p.ty - centre.y()) / p.s, depth0_mm * (s0 / p.s - 1.0)};
}

void validate(const std::vector<PoseRecord>& rows, const BvhOptions& options) {
  if (rows.empty()) throw InputError("BVH export: the pose CSV has no rows");
  if (!(options.fps > 0.0 && std::isfinite(options.fps))) throw InputError("BVH export: fps must be > 0");
  if (!(options.depth0_mm > 0.0 && std::isfinite(options.depth0_mm)))
    throw InputError("BVH export: depth0 must be > 0 mm");
  for (const PoseRecord& r : rows)
    if (!(r.pose.s > 0.0)) throw InputError(fmt::format("BVH export: frame {}: scale s must be > 0", r.frame));
  if (options.principal_point && !options.principal_point->allFinite())
    throw InputError("BVH export: the principal point must be finite");
  const Eigen::Vector2d centre = principal_point(rows, options);
  for (const PoseRecord& r : rows) {
    const Eigen::Vector3d p = camera_position(r.pose, centre, rows.front().pose.s, options.depth0_mm);
    for (int k = 0; k < 3; ++k)
      if (!(std::abs(p[k]) <= kMaxRootPositionMm))
        throw InputError(fmt::format("BVH export: frame {}: scale s {:g} and tx, ty {:g}, {:g} put the palm {:g} mm "
                                     "along {} (limit {:g} mm)",
                                     r.frame, r.pose.s, r.pose.tx, r.pose.ty, p[k], "xyz"[k], kMaxRootPositionMm));
  }
}

// Writes the BVH text in pieces to `emit` (the hierarchy, then one motion line
// per row formatted into a reused buffer), so a long CSV is never held twice.
// The rows must have passed validate().
template <typename Emit>
void emit_bvh(const HandModel& model, const std::vector<PoseRecord>& rows, const BvhOptions& options, Emit&& emit) {
  fmt::memory_buffer out;
  append_hierarchy(out, model);
  fmt::format_to(std::back_inserter(out), "MOTION\nFrames: {}\nFrame Time: {:.9f}\n", rows.size(), 1.0 / options.fps);
  emit(std::string_view(out.data(), out.size()));

  const Eigen::Vector2d centre = principal_point(rows, options);
  const double s0 = rows.front().pose.s;
  // Previous frame's Euler angles per rotating joint (root, wrist, 15 finger
  // joints), so each curve picks the solution nearest its last value.
  std::array<Eigen::Vector3d, 2 + kPatches> previous;
  previous.fill(Eigen::Vector3d::Zero());
  auto put = [&](const Eigen::Vector3d& v) {
    fmt::format_to(std::back_inserter(out), " {:.9f} {:.9f} {:.9f}", clean(v[0]), clean(v[1]), clean(v[2]));
  };
  for (const PoseRecord& r : rows) {
    out.clear();
    const Pose& p = r.pose;
    const Eigen::Vector3d position = kCameraToWorld * camera_position(p, centre, s0, options.depth0_mm);
    fmt::format_to(std::back_inserter(out), "{:.9f} {:.9f} {:.9f}", clean(position.x()), clean(position.y()),
                   clean(position.z()));
    previous[0] = euler_zxy_deg(kCameraToWorld * nearest_rotation(p.R), previous[0]);
    put(previous[0]);
    put(previous[1]);  // wrist: no rotation of its own
    const auto rotations = bvh_joint_rotations(model, r.joints);
    for (int f = 0; f < kFingers; ++f) {
      for (int k = 0; k < 3; ++k) {
        Eigen::Vector3d& prev = previous[2 + patch_index(f, k)];
        prev = euler_zxy_deg(rotations[patch_index(f, k)], prev);
        put(prev);
      }
    }
    out.push_back('\n');
    emit(std::string_view(out.data(), out.size()));
  }
}

}  // namespace

std::string bvh_string(const HandModel& model, const std::vector<PoseRecord>& rows, const BvhOptions& options) {
  validate(rows, options);
  std::string text;
  emit_bvh(model, rows, options, [&](std::string_view piece) { text.append(piece); });
  return text;
}

void write_bvh(const std::string& path, const HandModel& model, const std::vector<PoseRecord>& rows,
               const BvhOptions& options) {
  validate(rows, options);  // before creating the file: a bad CSV leaves no empty .bvh behind
  platform::write_output_file(path, [&](std::FILE* file) {
    bool written = true;
    emit_bvh(model, rows, options, [&](std::string_view piece) {
      written = written && std::fwrite(piece.data(), 1, piece.size(), file) == piece.size();
    });
    return written;
  });
}

}  // namespace handcap
