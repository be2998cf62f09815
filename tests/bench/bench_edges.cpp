// Edge stage (kernels/edges): the whole EdgeExtractor::process() and each of
// its steps, SIMD (Highway, best target of this CPU) against the scalar
// references, on a 640x480 synthetic frame with a hand of about 290x345 px.
//   build/<name>/tests/handcap_microbench --benchmark_filter=Edges
#include <benchmark/benchmark.h>

#include <algorithm>
#include <string>
#include <vector>

#include <opencv2/core.hpp>

#include "engine/synth/synth.hpp"
#include "kernels/edges/edge_extractor.hpp"

using namespace handcap;
using kernels::EdgeMaps;

namespace {

constexpr int kW = 640, kH = 480;

struct BenchFrame {
  cv::Mat image;
  kernels::GreyView view() const { return {image.data, image.cols, image.rows, static_cast<std::ptrdiff_t>(image.step)}; }
};

// Frame 0 of the default synthetic motion, hand enlarged by 1.2 (about 290 x 345 px).
const BenchFrame& frame(bool noisy) {
  static const auto make = [](double noise, double blur) {
    synth::MotionOptions mo;
    mo.frames = 1;
    mo.width = kW;
    mo.height = kH;
    PoseRecord truth = synth::make_motion(default_hand_model(), mo).front();
    truth.pose.s *= 1.2;
    synth::RenderOptions ro;
    ro.noise_sigma = noise;
    ro.blur_px = blur;
    synth::FrameRenderer renderer(default_hand_model(), kW, kH, ro);
    return BenchFrame{renderer.render(truth, 7).clone()};
  };
  static const BenchFrame clean = make(3.0, 0.0);
  static const BenchFrame blurred = make(9.0, 1.5);
  return noisy ? blurred : clean;
}

// Maps of one processed frame: the rois and edge set the step benchmarks use.
struct Prepared {
  kernels::EdgeExtractor extractor;
  EdgeMaps maps;
  kernels::EdgeScratch scratch;
  explicit Prepared(bool noisy) {
    extractor.configure(kW, kH, kernels::EdgeParams{});
    extractor.prepare(maps);
    extractor.process(frame(noisy).view(), maps);
    scratch.allocate(kW, kH);
  }
};

Prepared& prepared() {
  static Prepared p(false);
  return p;
}

void set_counters(benchmark::State& state, const EdgeMaps& maps) {
  state.counters["roi_px"] = static_cast<double>((maps.roi.x1 - maps.roi.x0 + 1) * (maps.roi.y1 - maps.roi.y0 + 1));
  state.counters["edges"] = maps.edge_count;
}

void BM_EdgesProcess(benchmark::State& state) {
  const bool simd = state.range(0) != 0;
  const bool noisy = state.range(1) != 0;
  kernels::EdgeExtractor ex;
  ex.configure(kW, kH, kernels::EdgeParams{});
  ex.set_kernel_path(simd ? kernels::KernelPath::kSimd : kernels::KernelPath::kScalar);
  EdgeMaps maps;
  ex.prepare(maps);
  const kernels::GreyView view = frame(noisy).view();
  for (auto _ : state) {
    benchmark::DoNotOptimize(ex.process(view, maps));
    benchmark::ClobberMemory();
  }
  set_counters(state, maps);
  state.SetLabel(std::string(simd ? "simd" : "scalar") + (noisy ? " noise9+blur1.5" : " noise3"));
}
BENCHMARK(BM_EdgesProcess)->ArgsProduct({{1, 0}, {0, 1}})->Unit(benchmark::kMicrosecond);

void BM_EdgesSilhouette(benchmark::State& state) {
  Prepared& p = prepared();
  const bool simd = state.range(0) != 0;
  const kernels::GreyView v = frame(false).view();
  const auto bg = static_cast<uint8_t>(p.maps.background_level);
  const auto thr = static_cast<uint8_t>(p.maps.silhouette_threshold);
  std::vector<uint8_t> out(static_cast<std::size_t>(kW) * kH);
  for (auto _ : state) {
    const auto r = simd ? kernels::silhouette_simd(v.data, v.stride, kW, kH, bg, thr, out.data(), kW, p.scratch)
                        : kernels::silhouette_scalar(v.data, v.stride, kW, kH, bg, thr, out.data(), kW, p.scratch);
    benchmark::DoNotOptimize(r);
    benchmark::ClobberMemory();
  }
  state.SetLabel(simd ? "simd, full frame" : "scalar, full frame");
}
BENCHMARK(BM_EdgesSilhouette)->Arg(1)->Arg(0)->Unit(benchmark::kMicrosecond);

void BM_EdgesGaussian(benchmark::State& state) {
  Prepared& p = prepared();
  const bool simd = state.range(0) != 0;
  const kernels::GreyView v = frame(false).view();
  std::vector<uint8_t> out(static_cast<std::size_t>(kW) * kH);
  for (auto _ : state) {
    if (simd)
      kernels::gaussian5_simd(v.data, v.stride, out.data(), kW, p.maps.roi, p.scratch);
    else
      kernels::gaussian5_scalar(v.data, v.stride, out.data(), kW, p.maps.roi, p.scratch);
    benchmark::ClobberMemory();
  }
  set_counters(state, p.maps);
  state.SetLabel(simd ? "simd, roi" : "scalar, roi");
}
BENCHMARK(BM_EdgesGaussian)->Arg(1)->Arg(0)->Unit(benchmark::kMicrosecond);

void BM_EdgesSobel(benchmark::State& state) {
  Prepared& p = prepared();
  const bool simd = state.range(0) != 0;
  const std::size_t n = static_cast<std::size_t>(kW) * kH;
  std::vector<int16_t> gx(n), gy(n);
  std::vector<uint16_t> mag(n);
  for (auto _ : state) {
    if (simd)
      kernels::sobel3_simd(p.maps.smooth.data(), kW, gx.data(), gy.data(), mag.data(), kW, p.maps.roi, p.scratch);
    else
      kernels::sobel3_scalar(p.maps.smooth.data(), kW, gx.data(), gy.data(), mag.data(), kW, p.maps.roi, p.scratch);
    benchmark::ClobberMemory();
  }
  set_counters(state, p.maps);
  state.SetLabel(simd ? "simd, roi" : "scalar, roi");
}
BENCHMARK(BM_EdgesSobel)->Arg(1)->Arg(0)->Unit(benchmark::kMicrosecond);

void BM_EdgesCanny(benchmark::State& state) {
  Prepared& p = prepared();
  const bool simd = state.range(0) != 0;
  const EdgeMaps& m = p.maps;
  std::vector<uint8_t> edge(static_cast<std::size_t>(kW) * kH);
  for (auto _ : state) {
    const auto r = simd ? kernels::canny_simd(m.gx.data(), m.gy.data(), m.magnitude.data(), kW, m.roi, m.edge_low,
                                              m.edge_high, edge.data(), p.scratch)
                        : kernels::canny_scalar(m.gx.data(), m.gy.data(), m.magnitude.data(), kW, m.roi, m.edge_low,
                                                m.edge_high, edge.data(), p.scratch);
    benchmark::DoNotOptimize(r);
    benchmark::ClobberMemory();
  }
  set_counters(state, p.maps);
  state.SetLabel(simd ? "simd candidates, roi" : "scalar, roi");
}
BENCHMARK(BM_EdgesCanny)->Arg(1)->Arg(0)->Unit(benchmark::kMicrosecond);

void BM_EdgesDistance(benchmark::State& state) {
  Prepared& p = prepared();
  const bool simd = state.range(0) != 0;
  const std::size_t n = static_cast<std::size_t>(kW) * kH;
  std::vector<float> dist(n);
  std::vector<int32_t> near(n);
  // The edges' box grown by the cap (as process() does), for the cap in range(1).
  const auto cap = static_cast<float>(state.range(1));
  const kernels::PixelBox& db = p.maps.distance_box;
  const int grow = static_cast<int>(cap) - static_cast<int>(p.maps.max_distance);
  const kernels::PixelBox box{std::max(0, db.x0 - grow), std::max(0, db.y0 - grow), std::min(kW - 1, db.x1 + grow),
                              std::min(kH - 1, db.y1 + grow)};
  for (auto _ : state) {
    if (simd)
      kernels::distance_transform_simd(p.maps.edge.data(), kW, box, cap, dist.data(), near.data(), p.scratch);
    else
      kernels::distance_transform_scalar(p.maps.edge.data(), kW, box, cap, dist.data(), near.data(), p.scratch);
    benchmark::ClobberMemory();
  }
  state.counters["box_px"] = static_cast<double>((box.x1 - box.x0 + 1) * (box.y1 - box.y0 + 1));
  state.SetLabel(std::string(simd ? "simd" : "scalar") + ", edges' box + cap " + std::to_string(state.range(1)));
}
BENCHMARK(BM_EdgesDistance)->ArgsProduct({{1, 0}, {32, 16}})->Unit(benchmark::kMicrosecond);

}  // namespace
