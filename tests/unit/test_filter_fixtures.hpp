// Shared by test_filter_*.cpp and test_tracker.cpp: a frame rendered by the
// synthetic frame renderer (anti-aliased, sensor noise) and run through the
// product's edge stage (kernels/edges EdgeExtractor), i.e. exactly what the
// likelihood and the tracker see at run time (the edge settings default to
// the tracker's: no distance transform, which only nearest-edge ICP reads;
// see edge_params_for in engine/tracker/track_loop.cpp).
#pragma once

#include <cmath>
#include <cstddef>
#include <cstdint>
#include <string_view>

#include <opencv2/core.hpp>

#include "engine/io/pose_csv.hpp"
#include "engine/model/hand_model.hpp"
#include "engine/synth/postures.hpp"
#include "engine/synth/synth.hpp"
#include "kernels/edges/edge_extractor.hpp"

namespace handcap::test {

class RenderedFrames {
 public:
  static kernels::EdgeParams tracker_edge_params() {
    kernels::EdgeParams p;
    p.distance_transform = false;
    return p;
  }

  RenderedFrames(const HandModel& model, int width, int height, const synth::RenderOptions& render = {},
                 const kernels::EdgeParams& edges = tracker_edge_params())
      : width_(width), height_(height), renderer_(model, width, height, render) {
    extractor_.configure(width, height, edges);
    extractor_.prepare(maps_);
  }

  // Renders `truth` (noise stream `noise_key`) and extracts its edges.
  kernels::EdgeStatus render(const PoseRecord& truth, uint64_t noise_key, bool blank = false) {
    image_ = renderer_.render(truth, noise_key, blank);
    return process(image_);
  }
  kernels::EdgeStatus process(const cv::Mat& grey) {
    return extractor_.process({grey.data, width_, height_, static_cast<std::ptrdiff_t>(grey.step)}, maps_);
  }

  const kernels::EdgeMaps& maps() const { return maps_; }
  kernels::EdgeMaps& maps() { return maps_; }
  const cv::Mat& image() const { return image_; }

 private:
  int width_, height_;
  synth::FrameRenderer renderer_;
  kernels::EdgeExtractor extractor_;
  kernels::EdgeMaps maps_;
  cv::Mat image_;
};

inline const JointAngles& named_posture(std::string_view name) {
  for (const auto& p : synth::natural_postures())
    if (p.name == name) return p.joints;
  return synth::open_posture();
}

// A palm facing the camera, fingers up, turned by psi, tilted a little.
inline Pose frontal_pose(double tx, double ty, double s, double psi_deg = 0.0, double tilt_x = 0.0,
                         double tilt_y = 0.0) {
  Pose p;
  p.R = rotation_from_angles_deg(psi_deg, tilt_x, tilt_y);
  p.tx = tx;
  p.ty = ty;
  p.s = s;
  return p;
}

inline PoseRecord record(const Pose& pose, const JointAngles& joints, int frame = 0) {
  PoseRecord r;
  r.frame = frame;
  r.pose = pose;
  r.joints = joints;
  return r;
}

}  // namespace handcap::test
