// The model drawn over an image (paper Figure 3): palm outline, patch
// rectangles and the 21 keypoints, for overlays and videos.
#pragma once

#include <opencv2/core.hpp>

#include "engine/model/hand_model.hpp"
#include "engine/model/pose.hpp"

namespace handcap {

// Draws into a BGR image (converted from grey by the caller).
void draw_model_overlay(cv::Mat& bgr, const HandModel& model, const Pose& pose, const JointAngles& joints,
                        const cv::Scalar& colour, int thickness = 1);

}  // namespace handcap
