// The hand networks (engine/nn on XNNPACK, one thread) per inference, and the
// landmark model with its crop, on a fixed pseudo-random input: the cost of
// the learned front end's two paths (tracking: landmarks only; after a loss:
// palm detection, then landmarks).
//   build/<name>/tests/handcap_microbench --benchmark_filter=Network
#include <benchmark/benchmark.h>

#include <random>
#include <vector>

#include "engine/data/embedded.hpp"
#include "engine/keypoints/hand_landmarker.hpp"
#include "engine/nn/tflite_graph.hpp"
#include "kernels/image/affine_warp.hpp"

#include <cmath>

#include <opencv2/core.hpp>
#include <opencv2/imgproc.hpp>

using namespace handcap;

namespace {

void BM_Network(benchmark::State& state) {
  const auto which = static_cast<embedded::Network>(state.range(0));
  nn::TfliteGraph g;
  g.load(embedded::network(which), "network");
  std::mt19937 rng(1);
  std::uniform_real_distribution<float> u(0.0f, 1.0f);
  float* in = g.input(0);
  for (std::size_t i = 0; i < g.input_info(0).elements; ++i) in[i] = u(rng);
  for (auto _ : state) {
    const bool ok = g.run();
    benchmark::DoNotOptimize(ok);
    benchmark::DoNotOptimize(g.output(0)[0]);
  }
}
BENCHMARK(BM_Network)
    ->Arg(static_cast<int>(embedded::Network::kPalmDetectionFull))
    ->Arg(static_cast<int>(embedded::Network::kPalmDetectionLite))
    ->Arg(static_cast<int>(embedded::Network::kHandLandmarkFull))
    ->Arg(static_cast<int>(embedded::Network::kHandLandmarkLite))
    ->ArgName("network(0 palm full, 1 palm lite, 2 landmark full, 3 landmark lite)")
    ->Unit(benchmark::kMillisecond);

// The landmark model on a rotated crop of a 640x480 frame (crop + network).
void BM_NetworkLandmarkCrop(benchmark::State& state) {
  kernels::RgbImage frame;
  frame.allocate(640, 480);
  std::mt19937 rng(2);
  for (std::size_t i = 0; i < frame.size_bytes(); ++i) frame.data()[i] = static_cast<uint8_t>(rng());
  LandmarkModel model;
  model.configure(embedded::network(state.range(0) ? embedded::Network::kHandLandmarkLite
                                                   : embedded::Network::kHandLandmarkFull),
                  "landmark");
  HandRect rect;
  rect.center = {320, 240};
  rect.width = rect.height = 300;
  rect.rotation = 0.3;
  HandLandmarks out;
  for (auto _ : state) {
    const bool ok = model.run(frame.view(), rect, out);
    benchmark::DoNotOptimize(ok);
  }
}
BENCHMARK(BM_NetworkLandmarkCrop)->Arg(0)->Arg(1)->ArgName("lite")->Unit(benchmark::kMillisecond);

// The landmark crop alone: a 224x224 rotated crop of a 640x480 frame by
// kernels::warp_affine_rgb (no allocation) against cv::warpAffine (which
// allocates its coordinate maps on every call).
void BM_NetworkCropWarp(benchmark::State& state) {
  const bool opencv = state.range(0) != 0;
  cv::Mat frame(480, 640, CV_8UC3);
  cv::RNG(5).fill(frame, cv::RNG::UNIFORM, 0, 256);
  cv::Mat crop(224, 224, CV_8UC3);
  const double a = 0.6, s = 1.3;
  const double m[6] = {s * std::cos(a), -s * std::sin(a), 250, s * std::sin(a), s * std::cos(a), 90};
  const handcap::kernels::RgbView view{frame.data, 640, 480, static_cast<std::ptrdiff_t>(frame.step[0])};
  for (auto _ : state) {
    if (opencv)
      cv::warpAffine(frame, crop, cv::Matx23d(m[0], m[1], m[2], m[3], m[4], m[5]), crop.size(),
                     cv::INTER_LINEAR | cv::WARP_INVERSE_MAP, cv::BORDER_REPLICATE);
    else
      handcap::kernels::warp_affine_rgb(view, m, crop.data, 224, 224, static_cast<std::ptrdiff_t>(crop.step[0]),
                                        handcap::kernels::WarpBorder::kReplicate);
    benchmark::ClobberMemory();
  }
  state.SetLabel(opencv ? "cv::warpAffine" : "kernels::warp_affine_rgb");
}
BENCHMARK(BM_NetworkCropWarp)->Arg(0)->Arg(1)->Unit(benchmark::kMicrosecond);

}  // namespace
