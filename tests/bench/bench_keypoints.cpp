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

}  // namespace
