// Sub-pixel silhouette disagreement between a projected cardboard model and a
// frame's binary silhouette, the data term of the model calibration
// (engine/calibration/hand_calibration.hpp).
//
// The model's coverage c(x) in [0, 1] of every image pixel x is the area of
// the pixel inside the union of the projected palm polygon and the 15 finger
// patches, integrated exactly along x and sampled on `subrows` scanlines per
// pixel row along y. Against a binary silhouette S the disagreement is
//
//   D = sum_x |c(x) - S(x)| = A_S + sum_x c(x) (1 - 2 S(x)),
//
// which is linear in c: with per-row prefix sums of (1 - 2 S) every span of
// the union contributes in O(1), so one evaluation costs O(scanlines *
// polygons), not O(pixels), and moves continuously with the model's edges.
// Pixels outside the stored silhouette box count as background.
#pragma once

#include <cstdint>
#include <vector>

#include <Eigen/Core>

#include "engine/model/kinematics.hpp"
#include "engine/model/pose.hpp"
#include "kernels/raster/depth_raster.hpp"

namespace handcap::calibration {

// One frame's silhouette, reduced to what the cost needs.
class SilhouetteTarget {
 public:
  // `mask` (stride bytes per row) is foreground where non-zero; only `box`
  // (inclusive, inside the image) is read, and it must hold every foreground pixel.
  void assign(const uint8_t* mask, int stride, const kernels::PixelBox& box);

  const kernels::PixelBox& box() const noexcept { return box_; }
  int area() const noexcept { return area_; }  // A_S, pixels
  // Integral of (1 - 2 S) along image row `row` from -inf to `u` (pixel x covers
  // [x - 0.5, x + 0.5)), offset so that it is u - (box.x0 - 0.5) left of the box.
  double row_integral(int row, double u) const noexcept;
  bool row_inside(int row) const noexcept { return row >= box_.y0 && row <= box_.y1; }

 private:
  kernels::PixelBox box_;
  int width_ = 0;
  int area_ = 0;
  std::vector<int32_t> prefix_;  // per box row: width_ + 1 prefix sums of (1 - 2 S)
};

struct CoverageTerms {
  double disagreement = 0.0;  // D, pixels
  double model_area = 0.0;    // sum_x c(x), pixels
  double iou = 0.0;           // sum c S / (A_M + A_S - sum c S)
};

class SilhouetteCost {
 public:
  // Sizes the scratch for a model with `palm_vertices` palm vertices (allocates).
  void configure(int palm_vertices, int subrows);
  // D of the model drawn with `geometry` at `pose` against `target`. No allocation.
  CoverageTerms evaluate(const HandModel& model, const HandGeometry& geometry, const Pose& pose,
                         const SilhouetteTarget& target) noexcept;
  int subrows() const noexcept { return subrows_; }

 private:
  struct Poly {
    int first = 0, count = 0;  // into pts_
    double ymin = 0, ymax = 0;
  };
  int subrows_ = 4;
  std::vector<Eigen::Vector2d> pts_;
  std::vector<Poly> polys_;
  std::vector<double> crossings_;
  std::vector<std::pair<double, double>> spans_;
};

}  // namespace handcap::calibration
