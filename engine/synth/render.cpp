#include <atomic>
#include <cmath>
#include <mutex>
#include <filesystem>
#include <stdexcept>

#include <opencv2/imgproc.hpp>
#include <tbb/parallel_for.h>

#include "engine/io/hand_json.hpp"
#include "platform/errors.hpp"
#include "platform/image/image_files.hpp"
#include "engine/io/sequence_json.hpp"
#include "engine/model/kinematics.hpp"
#include "engine/synth/synth.hpp"
#include "kernels/random/counter_rng.hpp"

namespace handcap::synth {

FrameRenderer::FrameRenderer(const HandModel& model, int width, int height, const RenderOptions& options)
    : model_(model), width_(width), height_(height), options_(options) {
  if (width <= 0 || height <= 0 || width > 8192 || height > 8192) throw std::invalid_argument("frame size out of range");
  options_.supersample = std::clamp(options_.supersample, 1, 8);
  rasterizer_.configure(model_);
  raster_.configure(width * options_.supersample, height * options_.supersample, true);
  coverage_.create(height, width, CV_32F);
}

cv::Mat FrameRenderer::render(const PoseRecord& truth, uint64_t noise_key, bool blank) {
  const int F = options_.supersample;
  raster_.clear();
  if (!blank) {
    const HandGeometry g = forward_kinematics(model_, truth.joints);
    RasterWindow window;
    window.scale = 1.0 / F;
    rasterizer_.draw(model_, g, truth.pose, window, raster_, &options_.shading);
  }
  // Box-filter the supersampled raster: anti-aliased intensities and coverage.
  cv::Mat image(height_, width_, CV_32F);
  const float bg = static_cast<float>(options_.background);
  const float inv = 1.0f / static_cast<float>(F * F);
  const int rw = raster_.width();
  for (int y = 0; y < height_; ++y) {
    float* out = image.ptr<float>(y);
    float* cov = coverage_.ptr<float>(y);
    for (int x = 0; x < width_; ++x) {
      float sum = 0.f;
      int covered = 0;
      for (int dy = 0; dy < F; ++dy) {
        const size_t row = static_cast<size_t>(y * F + dy) * rw + static_cast<size_t>(x * F);
        for (int dx = 0; dx < F; ++dx) {
          const bool on = raster_.labels()[row + dx] != 0;
          covered += on;
          sum += on ? raster_.values()[row + dx] : bg;
        }
      }
      out[x] = sum * inv;
      cov[x] = static_cast<float>(covered) * inv;
    }
  }
  if (options_.blur_px > 0.0) cv::GaussianBlur(image, image, cv::Size(0, 0), options_.blur_px);
  cv::Mat out(height_, width_, CV_8UC1);
  kernels::CounterRng rng(noise_key);
  const double sigma = options_.noise_sigma;
  for (int y = 0; y < height_; ++y) {
    const float* in = image.ptr<float>(y);
    uint8_t* o = out.ptr<uint8_t>(y);
    for (int x = 0; x < width_; ++x) {
      const double v = in[x] + (sigma > 0 ? sigma * rng.normal() : 0.0);
      o[x] = static_cast<uint8_t>(std::clamp(std::lround(v), 0L, 255L));
    }
  }
  return out;
}

void write_sequence(const std::string& out_dir, const HandModel& model, const SynthOptions& options,
                    const std::function<void(int, int)>& progress) {
  namespace fs = std::filesystem;
  const auto& mo = options.motion;
  fs::create_directories(fs::path(out_dir) / "frames");
  const std::vector<PoseRecord> truth = make_motion(model, mo);

  write_hand_json((fs::path(out_dir) / "hand.json").string(), model);
  write_pose_csv((fs::path(out_dir) / "init.csv").string(), {truth.front()});
  {
    PoseCsvWriter w;
    PoseCsvWriter::Columns cols;
    cols.keypoints = true;
    w.open((fs::path(out_dir) / "truth.csv").string(), cols);
    for (const auto& r : truth) {
      const auto kp = project_keypoints(model, r.pose, r.joints);
      w.write(r, &kp);
    }
    if (!w.close()) throw OutputError(w.path() + ": write failed");
  }
  SequenceSpec spec;
  spec.frames_pattern = "frames/%06d.png";
  spec.count = mo.frames;
  spec.fps = 30.0;
  spec.hand = "hand.json";
  spec.init = "init.csv";
  spec.truth = "truth.csv";
  spec.dir = out_dir;

  auto blank_at = [&](int f) {
    for (const auto& [first, count] : options.blank)
      if (f >= first && f < first + count) return true;
    return false;
  };

  // Frames are independent (noise keyed by seed and frame): render them in
  // parallel blocks, one renderer per block, and report progress in order.
  std::atomic<int> done{0};
  const int n = mo.frames;
  std::atomic<bool> failed{false};
  std::string failure;
  std::mutex failure_mutex;
  tbb::parallel_for(tbb::blocked_range<int>(0, n, 8), [&](const tbb::blocked_range<int>& range) {
    FrameRenderer renderer(model, mo.width, mo.height, options.render);
    for (int f = range.begin(); f < range.end(); ++f) {
      const cv::Mat img = renderer.render(truth[static_cast<size_t>(f)],
                                          kernels::stream_key(mo.seed, static_cast<uint64_t>(f), 0x6e6f697365ull),
                                          blank_at(f));
      const std::string path = spec.frame_path(f);
      try {
        platform::image::PngWriteOptions png;
        png.compression_level = 3;
        platform::image::write_png_file(path, img, png);
      } catch (const OutputError& e) {
        std::lock_guard<std::mutex> lock(failure_mutex);
        failed = true;
        failure = e.what();
      }
      const int now_done = ++done;
      if (progress) {
        std::lock_guard<std::mutex> lock(failure_mutex);
        progress(now_done, n);
      }
    }
  });
  if (failed) throw OutputError(failure);
  write_sequence_json(out_dir, spec);
}

}  // namespace handcap::synth
