#include "engine/eval/overlay.hpp"

#include <opencv2/imgproc.hpp>

#include "engine/model/kinematics.hpp"
#include "kernels/raster/raster_index.hpp"

namespace handcap {

namespace {
cv::Point to_pixel(const Eigen::Vector2d& p) {
  // Fixed point with 4 fractional bits for sub-pixel accurate anti-aliased lines.
  return {kernels::round_saturated(p.x() * 16.0), kernels::round_saturated(p.y() * 16.0)};
}
}  // namespace

void draw_model_overlay(cv::Mat& bgr, const HandModel& model, const Pose& pose, const JointAngles& joints,
                        const cv::Scalar& colour, int thickness) {
  const HandGeometry g = forward_kinematics(model, joints);
  std::vector<cv::Point> palm;
  for (const auto& p : model.palm_polygon) palm.push_back(to_pixel(project(pose, {p.x(), p.y(), 0.0})));
  cv::polylines(bgr, palm, true, colour, thickness, cv::LINE_AA, 4);
  for (const auto& patch : g.patches) {
    std::vector<cv::Point> quad;
    for (const auto& c : patch.corners) quad.push_back(to_pixel(project(pose, c)));
    cv::polylines(bgr, quad, true, colour, thickness, cv::LINE_AA, 4);
  }
  for (const auto& k : g.keypoints) cv::circle(bgr, to_pixel(project(pose, k)), 2 * 16, colour, -1, cv::LINE_AA, 4);
}

}  // namespace handcap
