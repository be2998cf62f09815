// Test and benchmark fixtures for the global pose (engine/pose): edge maps made
// from a rendered cardboard model, independent of the pipeline's edge
// extractor. Two variants:
//   - render(): HandRasterizer with shading into a label/value raster; an edge
//     pixel is a pixel with an intensity step (> 8 grey levels) to a 4-neighbour,
//     so both sides of a silhouette or patch boundary are marked (unbiased on
//     average) and coplanar palm/finger joins with equal shading give no edge,
//     as in a real image. Sobel gradient of that intensity image.
//   - render_canny(): the synthetic frame renderer (anti-aliased, sensor noise)
//     followed by OpenCV Gaussian blur, Sobel and Canny: closer to real data.
// `distance` / `nearest` come from cv::distanceTransform with pixel labels.
#pragma once

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <vector>

#include <opencv2/imgproc.hpp>

#include "engine/io/pose_csv.hpp"
#include "engine/model/hand_raster.hpp"
#include "engine/model/kinematics.hpp"
#include "engine/synth/synth.hpp"
#include "kernels/edges/edge_maps.hpp"
#include "kernels/raster/depth_raster.hpp"

namespace handcap::test {

class EdgeFixture {
 public:
  EdgeFixture(const HandModel& model, int width, int height)
      : model_(model), width_(width), height_(height) {
    rasterizer_.configure(model_);
    raster_.configure(width, height, true);
    labels_.configure(width, height, false);
    edges_.allocate(width, height);
    edges_.roi = kernels::PixelBox{0, 0, width - 1, height - 1};
    intensity_.create(height, width, CV_8UC1);
  }

  // Noise-free edges from shading steps of the rendered model.
  void render(const JointAngles& joints, const Pose& pose) {
    raster_.clear();
    const HandGeometry g = forward_kinematics(model_, joints);
    Shading shading;
    rasterizer_.draw(model_, g, pose, RasterWindow{}, raster_, &shading);
    for (int y = 0; y < height_; ++y) {
      uint8_t* row = intensity_.ptr<uint8_t>(y);
      for (int x = 0; x < width_; ++x) {
        const bool on = raster_.label_at(x, y) != 0;
        const float v = on ? raster_.values()[static_cast<std::size_t>(y) * width_ + x] : kBackground;
        row[x] = static_cast<uint8_t>(std::clamp(std::lround(v), 0L, 255L));
      }
    }
    cv::Mat edge(height_, width_, CV_8UC1, cv::Scalar(0));
    for (int y = 0; y < height_; ++y)
      for (int x = 0; x < width_; ++x) {
        const int v = intensity_.at<uint8_t>(y, x);
        const int nb[4][2] = {{x - 1, y}, {x + 1, y}, {x, y - 1}, {x, y + 1}};
        for (const auto& q : nb) {
          if (q[0] < 0 || q[1] < 0 || q[0] >= width_ || q[1] >= height_) continue;
          if (std::abs(v - intensity_.at<uint8_t>(q[1], q[0])) > 8) {
            edge.at<uint8_t>(y, x) = 255;
            break;
          }
        }
      }
    finish(intensity_, edge);
  }

  // Edges of a realistic synthetic frame: anti-aliased render with sensor
  // noise, blur, Canny.
  void render_canny(const JointAngles& joints, const Pose& pose, uint64_t noise_key, double noise_sigma = 3.0) {
    synth::RenderOptions ro;
    ro.noise_sigma = noise_sigma;
    ro.background = kBackground;
    synth::FrameRenderer fr(model_, width_, height_, ro);
    PoseRecord rec;
    rec.pose = pose;
    rec.joints = joints;
    const cv::Mat frame = fr.render(rec, noise_key);
    cv::Mat smooth;
    cv::GaussianBlur(frame, smooth, cv::Size(0, 0), 1.2);
    cv::Mat edge;
    cv::Canny(smooth, edge, 20, 50, 3, true);
    finish(smooth, edge);
  }

  // Full-hand label raster (image coordinates) of the model at `pose`: what the
  // tracker would draw for its current estimate.
  const kernels::DepthRaster& labels_at(const JointAngles& joints, const Pose& pose) {
    labels_.clear();
    const HandGeometry g = forward_kinematics(model_, joints);
    rasterizer_.draw(model_, g, pose, RasterWindow{}, labels_);
    return labels_;
  }

  const kernels::EdgeMaps& edges() const { return edges_; }
  kernels::EdgeMaps& edges() { return edges_; }
  int edge_count() const { return edges_.edge_count; }

 private:
  static constexpr float kBackground = 40.f;

  void finish(const cv::Mat& grey, const cv::Mat& edge) {
    cv::Mat gx, gy;
    cv::Sobel(grey, gx, CV_16S, 1, 0, 3);
    cv::Sobel(grey, gy, CV_16S, 0, 1, 3);
    cv::Mat src(height_, width_, CV_8UC1);
    int count = 0;
    for (int y = 0; y < height_; ++y)
      for (int x = 0; x < width_; ++x) {
        const std::size_t i = edges_.index(x, y);
        edges_.smooth[i] = grey.at<uint8_t>(y, x);
        edges_.gx[i] = gx.at<int16_t>(y, x);
        edges_.gy[i] = gy.at<int16_t>(y, x);
        const bool e = edge.at<uint8_t>(y, x) != 0;
        edges_.edge[i] = e ? 255 : 0;
        src.at<uint8_t>(y, x) = e ? 0 : 1;
        count += e;
      }
    edges_.edge_count = count;
    cv::Mat dist, lab;
    cv::distanceTransform(src, dist, lab, cv::DIST_L2, 5, cv::DIST_LABEL_PIXEL);
    // Each edge pixel has its own label: map labels to pixel indices.
    std::vector<int32_t> label_index(static_cast<std::size_t>(count) + 2, -1);
    for (int y = 0; y < height_; ++y)
      for (int x = 0; x < width_; ++x)
        if (edges_.edge[edges_.index(x, y)]) {
          const int l = lab.at<int>(y, x);
          if (l >= 0 && static_cast<std::size_t>(l) < label_index.size())
            label_index[l] = static_cast<int32_t>(edges_.index(x, y));
        }
    for (int y = 0; y < height_; ++y)
      for (int x = 0; x < width_; ++x) {
        const std::size_t i = edges_.index(x, y);
        const float d = dist.at<float>(y, x);
        const int l = lab.at<int>(y, x);
        const bool ok = count > 0 && d <= edges_.max_distance && l >= 0 &&
                        static_cast<std::size_t>(l) < label_index.size();
        edges_.distance[i] = ok ? d : edges_.max_distance;
        edges_.nearest[i] = ok ? label_index[l] : -1;
      }
  }

  HandModel model_;
  int width_, height_;
  HandRasterizer rasterizer_;
  kernels::DepthRaster raster_, labels_;
  kernels::EdgeMaps edges_;
  cv::Mat intensity_;
};

}  // namespace handcap::test
