// Edge stage (kernels/edges): the whole EdgeExtractor::process() and each of
// its steps, SIMD (Highway, best target of this CPU) against the scalar
// references and against OpenCV's own GaussianBlur, Sobel, Canny and
// distanceTransform on the same roi, on a 640x480 synthetic frame with a
// hand of about 290x345 px; and the real-scene path (process_scene, the
// hand-colour model) on a synthetic colour frame.
//   build/<name>/tests/handcap_microbench --benchmark_filter=Edges
#include <benchmark/benchmark.h>

#include <algorithm>
#include <string>
#include <vector>

#include <opencv2/core.hpp>
#include <opencv2/imgproc.hpp>

#include "kernels/colour/hand_colour.hpp"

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

cv::Rect roi_rect(const kernels::PixelBox& b) { return cv::Rect(b.x0, b.y0, b.x1 - b.x0 + 1, b.y1 - b.y0 + 1); }

// OpenCV's 5x5 Gaussian (sigma 0: the binomial 1 4 6 4 1 / 16, as gaussian5).
void BM_EdgesOpenCvGaussian(benchmark::State& state) {
  Prepared& p = prepared();
  const cv::Mat src = frame(false).image(roi_rect(p.maps.roi));
  cv::Mat dst(src.size(), CV_8UC1);
  for (auto _ : state) {
    cv::GaussianBlur(src, dst, cv::Size(5, 5), 0, 0, cv::BORDER_REPLICATE);
    benchmark::ClobberMemory();
  }
  set_counters(state, p.maps);
  state.SetLabel("cv::GaussianBlur 5x5, roi");
}
BENCHMARK(BM_EdgesOpenCvGaussian)->Unit(benchmark::kMicrosecond);

// OpenCV's 3x3 Sobel in x and y (CV_16S) and |gx| + |gy|, as sobel3.
void BM_EdgesOpenCvSobel(benchmark::State& state) {
  Prepared& p = prepared();
  const cv::Mat src(kH, kW, CV_8UC1, p.maps.smooth.data());
  const cv::Mat roi = src(roi_rect(p.maps.roi));
  cv::Mat gx(roi.size(), CV_16S), gy(roi.size(), CV_16S), mag(roi.size(), CV_16S);
  for (auto _ : state) {
    cv::Sobel(roi, gx, CV_16S, 1, 0, 3, 1, 0, cv::BORDER_REPLICATE);
    cv::Sobel(roi, gy, CV_16S, 0, 1, 3, 1, 0, cv::BORDER_REPLICATE);
    cv::add(cv::abs(gx), cv::abs(gy), mag);
    benchmark::ClobberMemory();
  }
  set_counters(state, p.maps);
  state.SetLabel("cv::Sobel x2 + |gx|+|gy|, roi");
}
BENCHMARK(BM_EdgesOpenCvSobel)->Unit(benchmark::kMicrosecond);

// OpenCV's Canny from the same gradients (L1 magnitude, the same thresholds).
void BM_EdgesOpenCvCanny(benchmark::State& state) {
  Prepared& p = prepared();
  const cv::Rect r = roi_rect(p.maps.roi);
  const cv::Mat gx = cv::Mat(kH, kW, CV_16S, p.maps.gx.data())(r).clone();
  const cv::Mat gy = cv::Mat(kH, kW, CV_16S, p.maps.gy.data())(r).clone();
  cv::Mat edges(r.size(), CV_8UC1);
  for (auto _ : state) {
    cv::Canny(gx, gy, edges, p.maps.edge_low, p.maps.edge_high, false);
    benchmark::ClobberMemory();
  }
  set_counters(state, p.maps);
  state.SetLabel("cv::Canny(dx, dy), roi");
}
BENCHMARK(BM_EdgesOpenCvCanny)->Unit(benchmark::kMicrosecond);

// OpenCV's distance transform on the same box: exact L2 (no nearest pixel;
// OpenCV gives labels only with the 3x3 / 5x5 approximations), and the 5x5
// approximation with the nearest pixel's label.
void BM_EdgesOpenCvDistance(benchmark::State& state) {
  Prepared& p = prepared();
  const bool labels = state.range(0) != 0;
  const cv::Rect r = roi_rect(p.maps.distance_box);
  cv::Mat not_edge;
  cv::bitwise_not(cv::Mat(kH, kW, CV_8UC1, p.maps.edge.data())(r), not_edge);
  cv::Mat dist(r.size(), CV_32F), label(r.size(), CV_32S);
  for (auto _ : state) {
    if (labels)
      cv::distanceTransform(not_edge, dist, label, cv::DIST_L2, cv::DIST_MASK_5, cv::DIST_LABEL_PIXEL);
    else
      cv::distanceTransform(not_edge, dist, cv::DIST_L2, cv::DIST_MASK_PRECISE);
    benchmark::ClobberMemory();
  }
  state.counters["box_px"] = static_cast<double>(r.area());
  state.SetLabel(labels ? "cv::distanceTransform L2 mask 5 + labels, box" : "cv::distanceTransform L2 precise, box");
}
BENCHMARK(BM_EdgesOpenCvDistance)->Arg(0)->Arg(1)->Unit(benchmark::kMicrosecond);

// The real-scene path: a colour frame (the synthetic hand in skin colour
// over coloured stripes), the hand region of its projected keypoints.
struct SceneFrame {
  std::vector<uint8_t> rgb;
  kernels::HandRegion region;
  kernels::HandColourModel model;
  kernels::RgbView view() const { return {rgb.data(), kW, kH, kW * 3}; }
};

const SceneFrame& scene_frame() {
  static const SceneFrame f = [] {
    SceneFrame s;
    synth::MotionOptions mo;
    mo.frames = 1;
    mo.width = kW;
    mo.height = kH;
    PoseRecord truth = synth::make_motion(default_hand_model(), mo).front();
    truth.pose.s *= 1.2;
    const auto kp = project_keypoints(default_hand_model(), truth.pose, truth.joints);
    std::array<float, 2 * kKeypoints> uv{};
    for (int k = 0; k < kKeypoints; ++k) {
      uv[static_cast<size_t>(2 * k)] = static_cast<float>(kp[static_cast<size_t>(k)].x());
      uv[static_cast<size_t>(2 * k + 1)] = static_cast<float>(kp[static_cast<size_t>(k)].y());
    }
    s.region = kernels::make_hand_region(uv.data(), kW, kH);
    const cv::Mat& grey = frame(false).image;
    s.rgb.resize(static_cast<size_t>(kW) * kH * 3);
    for (int y = 0; y < kH; ++y)
      for (int x = 0; x < kW; ++x) {
        uint8_t* px = &s.rgb[3 * (static_cast<size_t>(y) * kW + x)];
        if (grey.at<uint8_t>(y, x) > 120) {
          px[0] = 205, px[1] = 150, px[2] = 120;
        } else {
          const int k = ((x + 2 * y) / 12) % 3;
          px[0] = k == 0 ? 40 : 120, px[1] = k == 1 ? 150 : 60, px[2] = k == 2 ? 170 : 90;
        }
      }
    s.model.learn(s.view(), s.region);
    return s;
  }();
  return f;
}

void BM_SceneColourLearn(benchmark::State& state) {
  const SceneFrame& s = scene_frame();
  kernels::HandColourModel model = s.model;
  for (auto _ : state) benchmark::DoNotOptimize(model.learn(s.view(), s.region));
  state.SetLabel("HandColourModel::learn, every 4th pixel of the hand's box");
}
BENCHMARK(BM_SceneColourLearn)->Unit(benchmark::kMicrosecond);

void BM_SceneProcess(benchmark::State& state) {
  const SceneFrame& s = scene_frame();
  kernels::EdgeExtractor ex;
  kernels::EdgeParams params;
  params.distance_transform = false;  // as the default tracker runs it
  ex.configure(kW, kH, params);
  EdgeMaps maps;
  ex.prepare(maps);
  const kernels::GreyView grey = frame(false).view();
  for (auto _ : state) {
    benchmark::DoNotOptimize(ex.process_scene(grey, s.view(), s.region, s.model, maps));
    benchmark::ClobberMemory();
  }
  set_counters(state, maps);
  state.SetLabel("process_scene: P(hand), silhouette, edges in the hand's box");
}
BENCHMARK(BM_SceneProcess)->Unit(benchmark::kMicrosecond);

}  // namespace
