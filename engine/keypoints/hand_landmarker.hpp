// Learned hand keypoints: Google's MediaPipe Hands networks (palm detector and
// 21-landmark model, engine/data/models) run in process by XNNPACK
// (engine/nn/tflite_graph.hpp), with MediaPipe's own pre- and post-processing
// and its tracking scheme. They are observations for the paper's tracker
// (engine/tracker), which keeps the 3-D model, the manifolds and the image
// likelihood; they also start it and recover it after a loss.
//
//   PalmDetector    192x192 letterboxed frame -> SSD boxes (2016 anchors at
//                   strides 8, 16, 16, 16) with 7 palm keypoints, weighted NMS;
//   LandmarkModel   224x224 crop of a rotated square around the hand ->
//                   21 keypoints (u, v, relative depth), presence, handedness;
//   HandLandmarker  the scheme: the detector only when no hand is followed,
//                   the landmark model on a crop predicted from the last
//                   frame's keypoints; when the crop loses the hand, the
//                   detector runs again in the same frame.
//
// Coordinates: image pixels in the spec's frame (origin at the top-left
// pixel's centre, docs/formats.md section 1). Lifecycle: configure() loads
// the networks and sizes every buffer (throws InputError for a bad model);
// the per-frame calls are noexcept and allocation-free, and run on the
// calling thread. Results depend only on the frames, not on threads.
#pragma once

#include <array>
#include <cstdint>
#include <span>
#include <string>
#include <vector>

#include <Eigen/Core>
#include <opencv2/core/mat.hpp>

#include "engine/data/embedded.hpp"
#include "engine/filter/keypoint_observation.hpp"
#include "engine/model/hand_model.hpp"
#include "engine/nn/tflite_graph.hpp"
#include "kernels/image/rgb_image.hpp"

namespace handcap {

// A rotated rectangle in the image: centre (px), side lengths (px) and the
// rotation (radians, image frame: positive turns the rectangle's up axis
// toward the image's right). The crop's "up" is the hand's finger direction.
struct HandRect {
  Eigen::Vector2d center = Eigen::Vector2d::Zero();
  double width = 0, height = 0;
  double rotation = 0;
  bool valid() const noexcept { return width > 1 && height > 1; }
};

struct PalmDetection {
  double score = 0;
  Eigen::Vector2d box_min = Eigen::Vector2d::Zero(), box_max = Eigen::Vector2d::Zero();  // px
  std::array<Eigen::Vector2d, 7> keypoints = zero_vectors<Eigen::Vector2d, 7>();  // px: 0 wrist centre, 2 middle finger MCP, ...
};

struct HandLandmarks {
  // u, v (px) and depth relative to the wrist, in px of the same scale
  // (larger is farther from the camera), MediaPipe's 21-keypoint order
  // (= docs/formats.md's).
  std::array<Eigen::Vector3d, kKeypoints> points = zero_vectors<Eigen::Vector3d, kKeypoints>();
  // Metres, hand-centred, axes as the image's (x right, y down, z away): the
  // network's world landmarks turned back by the crop's rotation.
  std::array<Eigen::Vector3d, kKeypoints> world = zero_vectors<Eigen::Vector3d, kKeypoints>();
  double presence = 0;    // hand presence score in [0, 1]
  double handedness = 0;  // the network's score for a right hand in [0, 1] (mirrored images: left)
  HandRect rect;          // the crop the landmarks came from
};

struct LandmarkerParams {
  double min_detection_score = 0.5;  // palm detector threshold (MediaPipe: 0.5)
  double nms_iou = 0.3;              // weighted non-maximum suppression overlap (MediaPipe: 0.3)
  double min_presence = 0.5;         // landmark hand presence threshold (MediaPipe: 0.5)
  // Crop around the last keypoints: MediaPipe's 2.0 times their rotated box,
  // shifted 0.1 toward the fingers; around a detection 2.6 and 0.5.
  double track_scale = 2.0, track_shift = -0.1;
  double detect_scale = 2.6, detect_shift = -0.5;
  // The crop for the next frame moves by this fraction of the keypoints'
  // motion since the last frame (beyond MediaPipe: a constant-velocity
  // prediction for fast hands; 0: MediaPipe's scheme).
  double crop_velocity = 0.5;
  bool lite = false;  // the lite networks instead of the full ones
};

class PalmDetector {
 public:
  void configure(std::span<const uint8_t> model, const std::string& name, int width, int height,
                 const LandmarkerParams& params);
  // Detections above the score threshold after NMS, best first, at most
  // out.size(). Returns the number written.
  int detect(const kernels::RgbView& image, std::span<PalmDetection> out) noexcept;

 private:
  struct Candidate {
    float score;
    int anchor;
  };
  nn::TfliteGraph graph_;
  LandmarkerParams params_;
  int width_ = 0, height_ = 0;
  std::vector<Eigen::Vector2f> anchors_;
  std::vector<Candidate> candidates_;
  std::vector<PalmDetection> decoded_;
  std::vector<uint8_t> used_;
  cv::Mat letterbox_;  // 192x192 RGB
  double scale_ = 1, pad_x_ = 0, pad_y_ = 0;
  int size_ = 192;
  int box_output_ = 0, score_output_ = 1;
};

class LandmarkModel {
 public:
  void configure(std::span<const uint8_t> model, const std::string& name);
  // Runs the network on the crop `rect` of `image`. False when the network failed.
  bool run(const kernels::RgbView& image, const HandRect& rect, HandLandmarks& out) noexcept;

 private:
  nn::TfliteGraph graph_;
  cv::Mat crop_;  // 224x224 RGB
  int size_ = 224;
  int landmarks_output_ = 0, presence_output_ = 1, handedness_output_ = 2, world_output_ = 3;
};

// The rectangle around a palm detection for the landmark model (MediaPipe's
// detection-to-ROI: rotation from keypoint 0 to 2, scaled and shifted).
HandRect rect_from_detection(const PalmDetection& d, double scale, double shift) noexcept;
// The rectangle around landmarks for the next frame (MediaPipe's
// landmarks-to-ROI: wrist, thumb base and the MCP and PIP joints).
HandRect rect_from_landmarks(const std::array<Eigen::Vector3d, kKeypoints>& points, double scale,
                             double shift) noexcept;

enum class LandmarkerStatus : uint8_t {
  kTracked,   // landmarks from the crop predicted from the last frame
  kDetected,  // landmarks from a crop around a fresh palm detection
  kNoHand,    // no palm detected, or the landmark model denied a hand in its crop
  kFailed,    // a network failed to run
};

class HandLandmarker {
 public:
  // Loads the embedded networks (params.lite chooses which). Throws InputError.
  void configure(int width, int height, const LandmarkerParams& params);
  // The same with networks from files (a user's own MediaPipe-compatible models).
  void configure(std::span<const uint8_t> palm_model, std::span<const uint8_t> landmark_model, int width,
                 int height, const LandmarkerParams& params);
  void reset() noexcept { have_hand_ = false; }

  LandmarkerStatus process(const kernels::RgbView& image, HandLandmarks& out) noexcept;
  int detector_runs() const noexcept { return detector_runs_; }

 private:
  bool try_rect(const kernels::RgbView& image, const HandRect& rect, HandLandmarks& out) noexcept;

  LandmarkerParams params_;
  PalmDetector detector_;
  LandmarkModel landmarks_;
  std::array<PalmDetection, 4> detections_{};
  bool have_hand_ = false;
  HandRect next_rect_;
  Eigen::Vector2d last_center_ = Eigen::Vector2d::Zero();
  bool have_motion_ = false;
  Eigen::Vector2d motion_ = Eigen::Vector2d::Zero();
  int detector_runs_ = 0;
};

// The landmarks as the tracker's observation: a hand when `status` is
// kTracked or kDetected, every keypoint weighted by the presence score.
void to_observation(LandmarkerStatus status, const HandLandmarks& landmarks, KeypointObservation& out) noexcept;

}  // namespace handcap
