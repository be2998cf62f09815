// Draws the projected cardboard model (palm polygon and 15 finger patches) into
// a DepthRaster: silhouette mask and area, per-pixel patch labels (the occlusion
// map of paper section 4.2) and, for synthetic frames, shaded intensities.
#pragma once

#include <array>
#include <vector>

#include "engine/model/kinematics.hpp"
#include "engine/model/pose.hpp"
#include "kernels/raster/depth_raster.hpp"

namespace handcap {

// Labels in the label map: 0 background, 1 palm, 2 + patch_index for patches.
inline constexpr uint8_t kPalmLabel = 1;
inline constexpr uint8_t patch_label(int patch) { return static_cast<uint8_t>(2 + patch); }

// Maps image coordinates to raster coordinates: a raster pixel covers `scale`
// image pixels per side and the raster's origin sits at image pixel (x0, y0):
// raster = (image - (x0, y0) + 0.5) / scale - 0.5.
struct RasterWindow {
  double scale = 1.0;
  double x0 = 0.0, y0 = 0.0;
  Eigen::Vector2d to_raster(const Eigen::Vector2d& img) const {
    return {(img.x() - x0 + 0.5) / scale - 0.5, (img.y() - y0 + 0.5) / scale - 0.5};
  }
};

// Lambertian shading of a patch or the palm for synthetic frames.
struct Shading {
  double albedo = 200.0;  // grey level of a surface facing the light
  double ambient = 0.45;  // fraction lit regardless of orientation
  Eigen::Vector3d light = Eigen::Vector3d(0.25, -0.35, -1.0).normalized();  // camera frame, toward the light
  double intensity(const Eigen::Vector3d& normal_camera) const {
    return albedo * (ambient + (1.0 - ambient) * std::abs(normal_camera.dot(light)));
  }
};

class HandRasterizer {
 public:
  // Sizes the scratch buffers for a model (allocates).
  void configure(const HandModel& model);
  // Draws the palm and every finger patch; with `shading`, values get intensities.
  // No allocation after configure.
  void draw(const HandModel& model, const HandGeometry& geometry, const Pose& pose, const RasterWindow& window,
            kernels::DepthRaster& raster, const Shading* shading = nullptr) noexcept;

 private:
  void draw_planar(const Eigen::Vector3d* pts, int n, const Eigen::Vector3d& origin, const Eigen::Vector3d& e1,
                   const Eigen::Vector3d& e2, const Pose& pose, const RasterWindow& window, uint8_t label,
                   float value, kernels::DepthRaster& raster) noexcept;
  std::vector<Eigen::Vector3d> palm3_;
  std::vector<float> xs_, ys_;
};

}  // namespace handcap
