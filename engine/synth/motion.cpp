#include <algorithm>
#include <cmath>

#include "engine/model/kinematics.hpp"
#include "engine/synth/postures.hpp"
#include "engine/synth/synth.hpp"
#include "kernels/random/counter_rng.hpp"

namespace handcap::synth {

namespace {

constexpr double kTwoPi = 6.283185307179586;

// A smooth bounded signal in [-1, 1]: two sinusoids with random periods and phases.
struct Wave {
  double w1, w2, p1, p2;
  double at(double t) const { return 0.7 * std::sin(w1 * t + p1) + 0.3 * std::sin(w2 * t + p2); }
};

Wave make_wave(kernels::CounterRng& rng, double speed) {
  const double period1 = 140.0 + 120.0 * rng.uniform();
  const double period2 = 50.0 + 40.0 * rng.uniform();
  return {kTwoPi * speed / period1, kTwoPi * speed / period2, kTwoPi * rng.uniform(), kTwoPi * rng.uniform()};
}

double smoothstep(double x) {
  x = std::clamp(x, 0.0, 1.0);
  return x * x * (3.0 - 2.0 * x);
}

// Extent of the open hand in the palm plane (mm): min/max of the keypoints and palm.
void hand_extent(const HandModel& model, double& ymin, double& ymax) {
  const HandGeometry g = forward_kinematics(model, clamp_to_limits(model, open_posture()));
  ymin = model.wrist.y();
  ymax = ymin;
  for (const auto& k : g.keypoints) {
    ymin = std::min(ymin, k.y());
    ymax = std::max(ymax, k.y());
  }
  for (const auto& p : model.palm_polygon) {
    ymin = std::min(ymin, p.y());
    ymax = std::max(ymax, p.y());
  }
}

JointAngles jitter(const JointAngles& base, kernels::CounterRng& rng) {
  JointAngles j = base;
  for (int f = 0; f < kFingers; ++f) {
    for (int s : {kFlex1, kFlex2, kFlex3}) j[joint_index(f, s)] += 4.0 * (2.0 * rng.uniform() - 1.0);
    j[joint_index(f, kAbd)] += 2.0 * (2.0 * rng.uniform() - 1.0);
  }
  return j;
}

}  // namespace

std::vector<PoseRecord> make_motion(const HandModel& model, const MotionOptions& o) {
  kernels::CounterRng rng(kernels::stream_key(o.seed, 0x6d6f74696f6eull));  // "motion"
  const bool left = is_left_hand(model);
  auto to_model = [&](const JointAngles& right) {
    return clamp_to_limits(model, left ? mirrored_joints(right) : right);
  };

  double ymin = 0, ymax = 0;
  hand_extent(model, ymin, ymax);
  const double extent = std::max(1.0, ymax - ymin);
  double s0 = o.scale > 0 ? o.scale : 0.6 * o.height / extent;
  // Palm centre placed so the hand's extent is centred in the frame.
  double cx = 0.5 * (o.width - 1);
  double cy = 0.5 * (o.height - 1) + 0.5 * (ymax + ymin) * s0;
  double psi0 = 0.0;
  if (o.random_start) {
    s0 *= 0.85 + 0.3 * rng.uniform();
    psi0 = 30.0 * (2.0 * rng.uniform() - 1.0);
    cx += 0.5 * (o.width - 2.0 * o.translate_x_px - extent * s0 * 0.6) * (2.0 * rng.uniform() - 1.0) * 0.5;
    cy += 0.2 * o.height * (2.0 * rng.uniform() - 1.0) * 0.5;
  }

  const Wave wx = make_wave(rng, o.speed), wy = make_wave(rng, o.speed), wr = make_wave(rng, o.speed),
             wa = make_wave(rng, o.speed), wb = make_wave(rng, o.speed), ws = make_wave(rng, o.speed);
  // The motion starts at the rest place (offsets are relative to t = 0) so that
  // random_start puts frame 0 exactly at the chosen place.
  auto channel = [](const Wave& w, double t) { return w.at(t) - w.at(0.0); };

  // Finger schedule: hold, then move to another natural posture.
  const auto& postures = natural_postures();
  std::vector<JointAngles> key_joints;
  std::vector<double> key_times;  // time at which the move to key k starts and ends
  std::vector<double> key_ends;
  {
    double t = 0.0;
    size_t current = 0;  // start open: the paper initialises on an open palm
    key_joints.push_back(to_model(postures[current].joints));
    key_times.push_back(0.0);
    key_ends.push_back(0.0);
    while (t < o.frames + 1) {
      const double hold = (4.0 + 12.0 * rng.uniform()) / o.speed;
      const double move = (18.0 + 18.0 * rng.uniform()) / o.speed;
      size_t next = current;
      while (next == current) next = rng.below(static_cast<uint32_t>(postures.size()));
      current = next;
      key_joints.push_back(to_model(jitter(postures[current].joints, rng)));
      key_times.push_back(t + hold);
      key_ends.push_back(t + hold + move);
      t += hold + move;
    }
  }

  std::vector<PoseRecord> out(static_cast<size_t>(o.frames));
  size_t k = 1;
  for (int f = 0; f < o.frames; ++f) {
    const double t = f;
    PoseRecord& r = out[static_cast<size_t>(f)];
    r.frame = f;
    // The global motion amplitudes bound the excursion from the start: the waves
    // are in [-1, 1] so differences are in [-2, 2]; halve them.
    r.pose.tx = cx + 0.5 * o.translate_x_px * channel(wx, t);
    r.pose.ty = cy + 0.5 * o.translate_y_px * channel(wy, t);
    r.pose.s = s0 * (1.0 + 0.5 * o.scale_frac * channel(ws, t));
    r.pose.R = rotation_from_angles_deg(psi0 + 0.5 * o.rotate_deg * channel(wr, t), 0.5 * o.tilt_deg * channel(wa, t),
                                        0.5 * o.tilt_deg * channel(wb, t));
    if (o.rigid) {
      r.joints = key_joints[0];
      continue;
    }
    while (k + 1 < key_times.size() && t >= key_times[k + 1]) ++k;
    const double a = (key_ends[k] > key_times[k]) ? smoothstep((t - key_times[k]) / (key_ends[k] - key_times[k])) : 1.0;
    for (int j = 0; j < kJoints; ++j) r.joints[j] = (1.0 - a) * key_joints[k - 1][j] + a * key_joints[k][j];
  }
  return out;
}

}  // namespace handcap::synth
