// Micro-benchmarks of the articulation filter (paper section 4): one
// likelihood evaluation (eq. 8), the edge-search kernel SIMD against scalar,
// a whole SMC step per method, the joint refinement, and the tracker frame.
#include <benchmark/benchmark.h>

#include <memory>

#include "engine/filter/articulation_filter.hpp"
#include "engine/filter/joint_refiner.hpp"
#include "engine/synth/synth.hpp"
#include "engine/tracker/hand_tracker.hpp"
#include "kernels/edges/edge_extractor.hpp"
#include "kernels/random/counter_rng.hpp"

using namespace handcap;

namespace {

struct Scene {
  HandModel model = default_hand_model();
  std::vector<PoseRecord> truth;
  kernels::EdgeExtractor extractor;
  kernels::EdgeMaps maps;
  cv::Mat image;
  Scene() {
    synth::MotionOptions mo;
    mo.frames = 60;
    truth = synth::make_motion(model, mo);
    synth::FrameRenderer r(model, 640, 480, synth::RenderOptions{});
    image = r.render(truth[40], 7);
    kernels::EdgeParams ep;
    ep.distance_transform = false;
    extractor.configure(640, 480, ep);
    extractor.prepare(maps);
    extractor.process({image.data, 640, 480, 640}, maps);
  }
};

Scene& scene() {
  static Scene s;
  return s;
}

void BM_LikelihoodEvaluate(benchmark::State& state) {
  Scene& s = scene();
  HandLikelihood l;
  l.configure(s.model, 640, 480, LikelihoodParams{}, 1);
  l.prepare_frame(s.maps);
  const PoseRecord& t = s.truth[40];
  for (auto _ : state) benchmark::DoNotOptimize(l.evaluate(t.pose, t.joints, 0).total);
  state.SetLabel("per hypothesis");
}
BENCHMARK(BM_LikelihoodEvaluate);

void BM_EdgeSearchKernel(benchmark::State& state) {
  const bool simd = state.range(0) == 1;
  kernels::PaddedEdgeMapBuffer map;
  map.allocate(640, 480, 12);
  kernels::CounterRng rng(5);
  for (int y = 0; y < 480; ++y)
    for (int x = 0; x < 640; ++x) map.row(y)[x] = rng.uniform() < 0.05 ? 1.f : 0.f;
  kernels::EdgeSearchPoints pts;
  pts.reserve(160);
  pts.count = 160;
  for (int i = 0; i < 160; ++i) {
    const double a = rng.uniform() * 6.283;
    pts.x[i] = static_cast<int32_t>((100 + 400 * rng.uniform()) * 256);
    pts.y[i] = static_cast<int32_t>((100 + 280 * rng.uniform()) * 256);
    pts.nx[i] = static_cast<int32_t>(std::cos(a) * 256);
    pts.ny[i] = static_cast<int32_t>(std::sin(a) * 256);
    pts.visible[i] = 1.f;
  }
  pts.finish();
  kernels::EdgeSearchParams p;
  std::vector<float> taps(2 * p.half_length + 1);
  kernels::edge_search_tap_weights(p, taps.data());
  for (auto _ : state) {
    const float v = simd ? kernels::edge_log_likelihood(map.view(), pts, taps.data(), p.half_length, p.clutter_gain, nullptr)
                         : kernels::edge_log_likelihood_scalar(map.view(), pts, taps.data(), p.half_length,
                                                               p.clutter_gain, nullptr);
    benchmark::DoNotOptimize(v);
  }
  state.SetLabel(simd ? "simd, 160 points" : "scalar, 160 points");
}
BENCHMARK(BM_EdgeSearchKernel)->Arg(0)->Arg(1);

void BM_FilterStep(benchmark::State& state) {
  Scene& s = scene();
  const auto method = static_cast<ArticulationMethod>(state.range(0));
  const int threads = static_cast<int>(state.range(1));
  tbb::task_arena arena(threads);
  HandLikelihood l;
  l.configure(s.model, 640, 480, LikelihoodParams{}, threads);
  l.prepare_frame(s.maps);
  FilterParams fp;
  fp.method = method;
  fp.particles = method == ArticulationMethod::kManifold ? 150 : method == ArticulationMethod::kCondensation ? 3000 : 5000;
  ArticulationFilter f;
  f.configure(space::default_space(), s.model, fp, &l, &arena);
  f.reset(s.truth[39].joints);
  uint64_t frame = 0;
  for (auto _ : state) benchmark::DoNotOptimize(f.step(s.truth[40].pose, ++frame, 0));
  state.SetLabel(std::string(method_name(method)) + " " + std::to_string(fp.particles) + " samples, " +
                 std::to_string(threads) + " threads");
}
BENCHMARK(BM_FilterStep)
    ->Args({0, 1})->Args({0, 2})->Args({1, 2})->Args({2, 2})->Unit(benchmark::kMillisecond);

void BM_JointRefinement(benchmark::State& state) {
  Scene& s = scene();
  tbb::task_arena arena(2);
  HandLikelihood l;
  l.configure(s.model, 640, 480, LikelihoodParams{}, 2);
  l.prepare_frame(s.maps);
  JointRefiner r;
  r.configure(s.model, &l, &arena, JointRefineParams{});
  for (auto _ : state) {
    JointAngles j = s.truth[39].joints;
    benchmark::DoNotOptimize(r.refine(s.truth[40].pose, j, &s.truth[39].joints, true, 0));
  }
  state.SetLabel("multi-start + pattern search, 2 threads");
}
BENCHMARK(BM_JointRefinement)->Unit(benchmark::kMillisecond);

void BM_TrackerFrame(benchmark::State& state) {
  Scene& s = scene();
  HandTracker t;
  t.configure(s.model, space::default_space(), 640, 480, TrackerParams{}, 2);
  FrameResult r;
  uint64_t frame = 0;
  for (auto _ : state) {
    t.reset(s.truth[39].pose, s.truth[39].joints);
    t.track(s.maps, ++frame, r);
  }
  state.SetLabel("divide and conquer, 2 passes, 2 threads (edges excluded)");
}
BENCHMARK(BM_TrackerFrame)->Unit(benchmark::kMillisecond);

}  // namespace
