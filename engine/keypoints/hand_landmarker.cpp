#include "engine/keypoints/hand_landmarker.hpp"

#include <algorithm>
#include <cmath>
#include <numbers>

#include <opencv2/imgproc.hpp>

#include "kernels/image/affine_warp.hpp"
#include "platform/errors.hpp"

namespace handcap {
namespace {

constexpr int kPalmKeypoints = 7;
constexpr int kPalmCoords = 18;  // box (4) + 7 keypoints (2 each)

double normalize_radians(double a) noexcept {
  return a - 2 * std::numbers::pi * std::floor((a + std::numbers::pi) / (2 * std::numbers::pi));
}

Eigen::Matrix2d rotation(double a) noexcept {
  const double c = std::cos(a), s = std::sin(a);
  Eigen::Matrix2d r;
  r << c, -s, s, c;
  return r;
}

// MediaPipe's RectTransformation: shift along the rectangle's own axes (as
// fractions of its sides), square on the long side, then scale.
HandRect transform_rect(HandRect r, double scale, double shift_y) noexcept {
  r.center += rotation(r.rotation) * Eigen::Vector2d(0.0, r.height * shift_y);
  const double side = std::max(r.width, r.height) * scale;
  r.width = r.height = side;
  return r;
}

// The rotation that turns the direction from `from` to `to` into the
// rectangle's up axis (MediaPipe: target angle 90 degrees).
double up_rotation(const Eigen::Vector2d& from, const Eigen::Vector2d& to) noexcept {
  return normalize_radians(std::numbers::pi / 2 - std::atan2(-(to.y() - from.y()), to.x() - from.x()));
}

bool finite(const Eigen::Vector2d& v) noexcept { return std::isfinite(v.x()) && std::isfinite(v.y()); }

// Spec pixel frame (origin at the first pixel's centre) <-> continuous frame
// with the origin at the image's corner, in which MediaPipe's normalised
// coordinates live.
constexpr double kHalf = 0.5;

// Copies an 8-bit RGB tensor image into the network's input scaled to [0, 1].
void to_unit_floats(const cv::Mat& rgb, float* dst) noexcept {
  constexpr float kScale = 1.0f / 255.0f;
  for (int y = 0; y < rgb.rows; ++y) {
    const uint8_t* row = rgb.ptr<uint8_t>(y);
    for (int x = 0; x < rgb.cols * 3; ++x) *dst++ = static_cast<float>(row[x]) * kScale;
  }
}

double iou(const PalmDetection& a, const PalmDetection& b) noexcept {
  const Eigen::Vector2d lo = a.box_min.cwiseMax(b.box_min), hi = a.box_max.cwiseMin(b.box_max);
  const Eigen::Vector2d d = (hi - lo).cwiseMax(0.0);
  const double inter = d.x() * d.y();
  const Eigen::Vector2d sa = a.box_max - a.box_min, sb = b.box_max - b.box_min;
  const double uni = sa.x() * sa.y() + sb.x() * sb.y() - inter;
  return uni > 0 ? inter / uni : 0.0;
}

}  // namespace

// ---- PalmDetector ----------------------------------------------------------

void PalmDetector::configure(std::span<const uint8_t> model, const std::string& name, int width, int height,
                             const LandmarkerParams& params) {
  graph_.load(model, name);
  const auto bad = [&](const char* what) { throw InputError(name + ": not a palm detector (" + what + ")"); };
  if (graph_.input_count() != 1 || graph_.output_count() != 2) bad("inputs or outputs");
  const auto& in = graph_.input_info(0);
  if (in.shape.size() != 4 || in.shape[1] != in.shape[2] || in.shape[3] != 3) bad("input shape");
  size_ = in.shape[1];
  // The box output has 18 values per anchor, the score output 1.
  box_output_ = graph_.output_info(0).shape.back() == kPalmCoords ? 0 : 1;
  score_output_ = 1 - box_output_;
  const auto& boxes = graph_.output_info(box_output_);
  const auto& scores = graph_.output_info(score_output_);
  if (boxes.shape.back() != kPalmCoords || scores.elements * kPalmCoords != boxes.elements) bad("output shapes");

  // SSD anchors (MediaPipe's SsdAnchorsCalculator for this model: strides 8,
  // 16, 16, 16; two anchors per layer and location; fixed size, so every
  // anchor is the centre of its cell, layers of one stride side by side).
  anchors_.clear();
  const int strides[] = {8, 16, 16, 16};
  for (int layer = 0; layer < 4;) {
    int last = layer;
    while (last + 1 < 4 && strides[last + 1] == strides[layer]) ++last;
    const int cells = (size_ + strides[layer] - 1) / strides[layer];
    const int per_cell = 2 * (last - layer + 1);
    for (int y = 0; y < cells; ++y)
      for (int x = 0; x < cells; ++x)
        for (int k = 0; k < per_cell; ++k)
          anchors_.emplace_back(static_cast<float>((x + 0.5) / cells), static_cast<float>((y + 0.5) / cells));
    layer = last + 1;
  }
  if (anchors_.size() != scores.elements) bad("anchor count");

  params_ = params;
  width_ = width;
  height_ = height;
  candidates_.reserve(anchors_.size());
  decoded_.resize(anchors_.size());
  used_.resize(anchors_.size());
  letterbox_.create(size_, size_, CV_8UC3);
  scale_ = std::min(static_cast<double>(size_) / width, static_cast<double>(size_) / height);
  pad_x_ = (size_ - width * scale_) / 2;
  pad_y_ = (size_ - height * scale_) / 2;
}

int PalmDetector::detect(const kernels::RgbView& image, std::span<PalmDetection> out) noexcept {
  if (image.width != width_ || image.height != height_ || out.empty()) return 0;
  // Letterbox (MediaPipe: keep the aspect ratio, zero border). In corner
  // coordinates dst = scale * src + pad; in pixel-centre ones (OpenCV's)
  // dst = scale * src + pad + (scale - 1) / 2.
  const double off = (scale_ - 1) * kHalf;
  const double forward[6] = {scale_, 0, pad_x_ + off, 0, scale_, pad_y_ + off};
  double inverse[6];
  if (!kernels::invert_affine(forward, inverse)) return 0;
  kernels::warp_affine_rgb(image, inverse, letterbox_.data, letterbox_.cols, letterbox_.rows,
                           static_cast<std::ptrdiff_t>(letterbox_.step[0]), kernels::WarpBorder::kZero);
  to_unit_floats(letterbox_, graph_.input(0));
  if (!graph_.run()) return 0;
  const float* boxes = graph_.output(box_output_);
  const float* scores = graph_.output(score_output_);

  // Scores above the threshold (sigmoid of the clipped logit), best first.
  candidates_.clear();
  const double logit_min = std::log(params_.min_detection_score / (1 - params_.min_detection_score));
  for (int a = 0; a < static_cast<int>(anchors_.size()); ++a) {
    const float raw = std::clamp(scores[a], -100.0f, 100.0f);
    if (!(raw >= logit_min)) continue;
    candidates_.push_back({1.0f / (1.0f + std::exp(-raw)), a});
  }
  // Ties in anchor order: a total order, and std::sort needs no buffer.
  std::sort(candidates_.begin(), candidates_.end(), [](const Candidate& x, const Candidate& y) {
    return x.score > y.score || (x.score == y.score && x.anchor < y.anchor);
  });

  // Decode into image pixels: offsets in 192-px units around the anchor
  // centre, then the letterbox removed.
  const double inv = 1.0 / size_;
  auto to_image = [&](double nx, double ny) {
    return Eigen::Vector2d((nx * size_ - pad_x_) / scale_ - kHalf, (ny * size_ - pad_y_) / scale_ - kHalf);
  };
  for (const Candidate& c : candidates_) {
    const float* r = boxes + static_cast<std::ptrdiff_t>(c.anchor) * kPalmCoords;
    const Eigen::Vector2f& an = anchors_[static_cast<size_t>(c.anchor)];
    const double cx = r[0] * inv + an.x(), cy = r[1] * inv + an.y(), w = r[2] * inv, h = r[3] * inv;
    PalmDetection& d = decoded_[static_cast<size_t>(c.anchor)];
    d.score = c.score;
    d.box_min = to_image(cx - w / 2, cy - h / 2);
    d.box_max = to_image(cx + w / 2, cy + h / 2);
    for (int k = 0; k < kPalmKeypoints; ++k)
      d.keypoints[static_cast<size_t>(k)] = to_image(r[4 + 2 * k] * inv + an.x(), r[5 + 2 * k] * inv + an.y());
  }

  // Weighted non-maximum suppression (MediaPipe's WEIGHTED): each cluster of
  // boxes overlapping the best remaining one by more than nms_iou becomes one
  // detection, its box and keypoints the score-weighted mean, its score the best.
  std::fill(used_.begin(), used_.end(), uint8_t{0});
  int n = 0;
  for (std::size_t i = 0; i < candidates_.size() && n < static_cast<int>(out.size()); ++i) {
    if (used_[i]) continue;
    const PalmDetection& top = decoded_[static_cast<size_t>(candidates_[i].anchor)];
    PalmDetection sum;
    double wsum = 0;
    for (std::size_t j = i; j < candidates_.size(); ++j) {
      if (used_[j]) continue;
      const PalmDetection& d = decoded_[static_cast<size_t>(candidates_[j].anchor)];
      if (j != i && iou(top, d) <= params_.nms_iou) continue;
      used_[j] = 1;
      const double w = d.score;
      sum.box_min += w * d.box_min;
      sum.box_max += w * d.box_max;
      for (int k = 0; k < kPalmKeypoints; ++k) sum.keypoints[static_cast<size_t>(k)] += w * d.keypoints[static_cast<size_t>(k)];
      wsum += w;
    }
    PalmDetection& o = out[static_cast<size_t>(n)];
    o.score = top.score;
    o.box_min = sum.box_min / wsum;
    o.box_max = sum.box_max / wsum;
    for (int k = 0; k < kPalmKeypoints; ++k) o.keypoints[static_cast<size_t>(k)] = sum.keypoints[static_cast<size_t>(k)] / wsum;
    if (finite(o.box_min) && finite(o.box_max)) ++n;
  }
  return n;
}

// ---- LandmarkModel ---------------------------------------------------------

void LandmarkModel::configure(std::span<const uint8_t> model, const std::string& name) {
  graph_.load(model, name);
  const auto bad = [&](const char* what) { throw InputError(name + ": not a hand landmark model (" + what + ")"); };
  if (graph_.input_count() != 1 || graph_.output_count() != 4) bad("inputs or outputs");
  const auto& in = graph_.input_info(0);
  if (in.shape.size() != 4 || in.shape[1] != in.shape[2] || in.shape[3] != 3) bad("input shape");
  size_ = in.shape[1];
  // Outputs in the model's order: screen landmarks, presence, handedness, world landmarks.
  if (graph_.output_info(0).elements != 63 || graph_.output_info(1).elements != 1 ||
      graph_.output_info(2).elements != 1 || graph_.output_info(3).elements != 63)
    bad("output shapes");
  crop_.create(size_, size_, CV_8UC3);
}

bool LandmarkModel::run(const kernels::RgbView& image, const HandRect& rect, HandLandmarks& out) noexcept {
  if (!rect.valid() || !finite(rect.center) || !std::isfinite(rect.rotation)) return false;
  // Crop pixel centre (i, j) <- image point  c + R (w (i + .5) / n - w / 2, h (j + .5) / n - h / 2)
  // in corner coordinates (MediaPipe's rotated sub-rectangle), i.e. an
  // inverse affine map in pixel-centre coordinates (kernels/image/affine_warp.hpp).
  const Eigen::Matrix2d r = rotation(rect.rotation);
  Eigen::Matrix2d a = r * Eigen::Vector2d(rect.width / size_, rect.height / size_).asDiagonal();
  const Eigen::Vector2d c_edge = rect.center + Eigen::Vector2d::Constant(kHalf);
  const Eigen::Vector2d b = c_edge - Eigen::Vector2d::Constant(kHalf) + a * Eigen::Vector2d::Constant(kHalf) -
                            r * Eigen::Vector2d(rect.width / 2, rect.height / 2);
  const double m[6] = {a(0, 0), a(0, 1), b.x(), a(1, 0), a(1, 1), b.y()};
  kernels::warp_affine_rgb(image, m, crop_.data, crop_.cols, crop_.rows, static_cast<std::ptrdiff_t>(crop_.step[0]),
                           kernels::WarpBorder::kReplicate);
  to_unit_floats(crop_, graph_.input(0));
  if (!graph_.run()) return false;
  const float* lm = graph_.output(landmarks_output_);
  const float* world = graph_.output(world_output_);
  out.presence = graph_.output(presence_output_)[0];
  out.handedness = graph_.output(handedness_output_)[0];
  out.rect = rect;
  // MediaPipe's TensorsToLandmarks (normalize_z 0.4) and LandmarkProjection.
  constexpr double kNormalizeZ = 0.4;
  for (int k = 0; k < kKeypoints; ++k) {
    const double x = lm[3 * k] / size_ - 0.5, y = lm[3 * k + 1] / size_ - 0.5;
    const Eigen::Vector2d p = c_edge + r * Eigen::Vector2d(x * rect.width, y * rect.height);
    const double z = lm[3 * k + 2] / size_ / kNormalizeZ * rect.width;
    out.points[static_cast<size_t>(k)] = {p.x() - kHalf, p.y() - kHalf, z};
    const Eigen::Vector2d wxy = r * Eigen::Vector2d(world[3 * k], world[3 * k + 1]);
    out.world[static_cast<size_t>(k)] = {wxy.x(), wxy.y(), world[3 * k + 2]};
  }
  for (const auto& p : out.points)
    if (!p.allFinite()) return false;
  return std::isfinite(out.presence);
}

// ---- rectangles ------------------------------------------------------------

HandRect rect_from_detection(const PalmDetection& d, double scale, double shift) noexcept {
  HandRect r;
  // Corner-frame box; the spec frame's half-pixel offset cancels in centre and size.
  r.center = (d.box_min + d.box_max) / 2;
  r.width = d.box_max.x() - d.box_min.x();
  r.height = d.box_max.y() - d.box_min.y();
  r.rotation = up_rotation(d.keypoints[0], d.keypoints[2]);
  return transform_rect(r, scale, shift);
}

HandRect rect_from_landmarks(const std::array<Eigen::Vector3d, kKeypoints>& points, double scale,
                             double shift) noexcept {
  static constexpr int kPartial[] = {0, 1, 2, 3, 5, 6, 9, 10, 13, 14, 17, 18};
  auto xy = [&](int k) { return Eigen::Vector2d(points[static_cast<size_t>(k)].head<2>()); };
  // Rotation: wrist toward the mean of the middle MCP and the mean of the index and ring MCPs.
  const Eigen::Vector2d toward = ((xy(5) + xy(13)) / 2 + xy(9)) / 2;
  HandRect r;
  r.rotation = up_rotation(xy(0), toward);
  Eigen::Vector2d lo = Eigen::Vector2d::Constant(1e300), hi = -lo;
  for (const int k : kPartial) {
    lo = lo.cwiseMin(xy(k));
    hi = hi.cwiseMax(xy(k));
  }
  const Eigen::Vector2d axis_center = (lo + hi) / 2;
  // The box of the points in the rectangle's own axes.
  const Eigen::Matrix2d rot = rotation(r.rotation);
  Eigen::Vector2d plo = Eigen::Vector2d::Constant(1e300), phi = -plo;
  for (const int k : kPartial) {
    const Eigen::Vector2d p = rot.transpose() * (xy(k) - axis_center);
    plo = plo.cwiseMin(p);
    phi = phi.cwiseMax(p);
  }
  r.center = axis_center + rot * ((plo + phi) / 2);
  r.width = phi.x() - plo.x();
  r.height = phi.y() - plo.y();
  return transform_rect(r, scale, shift);
}

// ---- HandLandmarker --------------------------------------------------------

void HandLandmarker::configure(int width, int height, const LandmarkerParams& params) {
  using embedded::Network;
  configure(embedded::network(params.lite ? Network::kPalmDetectionLite : Network::kPalmDetectionFull),
            embedded::network(params.lite ? Network::kHandLandmarkLite : Network::kHandLandmarkFull), width, height,
            params);
}

void HandLandmarker::configure(std::span<const uint8_t> palm_model, std::span<const uint8_t> landmark_model,
                               int width, int height, const LandmarkerParams& params) {
  params_ = params;
  detector_.configure(palm_model, params.lite ? "palm_detection_lite" : "palm_detection_full", width, height, params);
  landmarks_.configure(landmark_model, params.lite ? "hand_landmark_lite" : "hand_landmark_full");
  reset();
}

bool HandLandmarker::try_rect(const kernels::RgbView& image, const HandRect& rect, HandLandmarks& out) noexcept {
  if (!landmarks_.run(image, rect, out) || out.presence < params_.min_presence) return false;
  const HandRect next = rect_from_landmarks(out.points, params_.track_scale, params_.track_shift);
  if (!next.valid() || !finite(next.center)) return false;
  motion_ = have_hand_ ? Eigen::Vector2d(next.center - last_center_) : Eigen::Vector2d::Zero();
  last_center_ = next.center;
  next_rect_ = next;
  next_rect_.center += params_.crop_velocity * motion_;
  have_hand_ = true;
  return true;
}

LandmarkerStatus HandLandmarker::process(const kernels::RgbView& image, HandLandmarks& out) noexcept {
  if (have_hand_) {
    if (try_rect(image, next_rect_, out)) return LandmarkerStatus::kTracked;
    have_hand_ = false;
  }
  ++detector_runs_;
  const int n = detector_.detect(image, detections_);
  for (int i = 0; i < n; ++i) {
    const HandRect rect = rect_from_detection(detections_[static_cast<size_t>(i)], params_.detect_scale, params_.detect_shift);
    if (try_rect(image, rect, out)) return LandmarkerStatus::kDetected;
  }
  out.presence = 0;
  return LandmarkerStatus::kNoHand;
}

void to_observation(LandmarkerStatus status, const HandLandmarks& landmarks, KeypointObservation& out) noexcept {
  out.hand = status == LandmarkerStatus::kTracked || status == LandmarkerStatus::kDetected;
  for (int k = 0; k < kKeypoints; ++k) {
    const auto i = static_cast<size_t>(k);
    out.uv[i] = out.hand ? Eigen::Vector2d(landmarks.points[i].head<2>()) : Eigen::Vector2d::Zero();
    out.depth[i] = out.hand ? landmarks.points[i].z() : 0.0;
    out.weight[i] = out.hand ? std::clamp(landmarks.presence, 0.0, 1.0) : 0.0;
    // The network's metric frame is mirrored against the camera's (its z
    // grows toward the camera): z flipped, so that the hand is the same hand.
    out.world[i] = out.hand ? Eigen::Vector3d(1000.0 * landmarks.world[i].x(), 1000.0 * landmarks.world[i].y(),
                                              -1000.0 * landmarks.world[i].z())
                            : Eigen::Vector3d::Zero();
  }
  out.world_valid = out.hand;
}

}  // namespace handcap
