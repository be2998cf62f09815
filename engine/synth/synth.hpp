// Synthetic sequences with ground truth (paper section 6.1): typical hand
// movements (global translation, in-plane rotation, scale change, mild tilt,
// finger articulation between natural postures) rendered from the cardboard
// model on a clean background with sensor noise. Deterministic for a seed.
#pragma once

#include <cstdint>
#include <functional>
#include <string>
#include <utility>
#include <vector>

#include <opencv2/core.hpp>

#include "engine/io/pose_csv.hpp"
#include "engine/model/hand_model.hpp"
#include "engine/model/hand_raster.hpp"

namespace handcap::synth {

struct MotionOptions {
  int frames = 200;
  uint64_t seed = 1;
  int width = 640, height = 480;
  double speed = 1.0;              // 2 = motion twice as fast
  bool rigid = false;              // fingers held still (open hand)
  double translate_x_px = 70.0;    // amplitude of the global motion
  double translate_y_px = 35.0;
  double rotate_deg = 22.0;        // in-plane
  double tilt_deg = 10.0;          // out of plane, about the camera x and y axes
  double scale_frac = 0.08;
  double scale = 0.0;              // px/mm at rest; 0 picks one that fits the frame
  bool random_start = false;       // start at a random place, turn and scale in the frame
};

struct RenderOptions {
  double noise_sigma = 3.0;  // grey levels, additive Gaussian after blur
  double blur_px = 0.0;      // Gaussian blur sigma in pixels (0 = none)
  double background = 40.0;  // grey level
  Shading shading;
  int supersample = 4;       // per side; anti-aliased edges
};

// Ground-truth trajectory: one record per frame.
std::vector<PoseRecord> make_motion(const HandModel& model, const MotionOptions& options);

// Renders one frame (CV_8UC1). `blank` renders the background only.
class FrameRenderer {
 public:
  FrameRenderer(const HandModel& model, int width, int height, const RenderOptions& options);
  cv::Mat render(const PoseRecord& truth, uint64_t noise_key, bool blank = false);
  // Noise-free coverage in [0, 1] of the last render (for tests: silhouette).
  const cv::Mat& coverage() const { return coverage_; }

 private:
  HandModel model_;
  int width_, height_;
  RenderOptions options_;
  HandRasterizer rasterizer_;
  kernels::DepthRaster raster_;
  cv::Mat coverage_;
};

struct SynthOptions {
  MotionOptions motion;
  RenderOptions render;
  std::vector<std::pair<int, int>> blank;  // [first, first+count) frames without the hand
};

// Writes a sequence folder (formats.md section 4): sequence.json, hand.json,
// init.csv, truth.csv, frames/%06d.png. `progress(done, total)` is called per frame.
void write_sequence(const std::string& out_dir, const HandModel& model, const SynthOptions& options,
                    const std::function<void(int, int)>& progress = {});

}  // namespace handcap::synth
