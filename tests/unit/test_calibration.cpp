// Hand model calibration (engine/calibration): the sub-pixel silhouette cost
// against an independent raster, and the recovery of random hands' segment
// lengths from synthetic open-hand sequences (the figures of docs/calibration.md:
// run the disabled report test, see there).
#include <chrono>
#include <cmath>
#include <ctime>
#include <cstdio>
#include <cstdlib>
#include <string>

#include <gtest/gtest.h>

#include "engine/calibration/hand_calibration.hpp"
#include "engine/calibration/silhouette_cost.hpp"
#include "engine/io/hand_json.hpp"
#include "engine/model/hand_raster.hpp"
#include "engine/model/kinematics.hpp"
#include "engine/synth/postures.hpp"
#include "engine/synth/synth.hpp"
#include "kernels/edges/edge_extractor.hpp"
#include "kernels/random/counter_rng.hpp"
#include "platform/errors.hpp"
#include "tests/support/test_support.hpp"

using namespace handcap;

namespace {

// The default model scaled by 0.85-1.15 with every segment length (and, with
// width_jitter, width) perturbed by up to length_jitter.
HandModel random_hand(uint64_t seed, double length_jitter = 0.06, double width_jitter = 0.0) {
  kernels::CounterRng rng(kernels::stream_key(seed, 0x63616c6962ull));  // "calib"
  const double size = 0.85 + 0.3 * rng.uniform();
  HandModel m = scaled(default_hand_model(), size);
  m.name = "random-" + std::to_string(seed);
  for (auto& f : m.fingers)
    for (int k = 0; k < 3; ++k) {
      f.lengths[k] *= 1.0 + length_jitter * (2.0 * rng.uniform() - 1.0);
      f.widths[k] *= 1.0 + width_jitter * (2.0 * rng.uniform() - 1.0);
    }
  return m;
}

double truth_size(uint64_t seed) {
  kernels::CounterRng rng(kernels::stream_key(seed, 0x63616c6962ull));
  return 0.85 + 0.3 * rng.uniform();
}

struct Errors {
  double length_mean = 0, length_max = 0;  // relative, over the 15 segments
  double width_mean = 0, width_max = 0;
  double palm_width = 0, palm_length = 0;  // relative error of the palm's width and length factors
  double seconds = 0;        // frames' edge maps, initial poses and the fit
  double solve_seconds = 0;  // the fit alone
  double cpu_seconds = 0;    // process CPU time of the whole (all threads)
  double iou_mean = 0;
  int sweeps = 0;
  long long evaluations = 0;
  int frames = 0;
};

Errors compare(const HandModel& fit, const HandModel& truth, double palm_w, double palm_l, double size) {
  Errors e;
  for (int f = 0; f < kFingers; ++f)
    for (int k = 0; k < 3; ++k) {
      const double el = std::abs(fit.fingers[f].lengths[k] / truth.fingers[f].lengths[k] - 1.0);
      const double ew = std::abs(fit.fingers[f].widths[k] / truth.fingers[f].widths[k] - 1.0);
      e.length_mean += el / kPatches;
      e.width_mean += ew / kPatches;
      e.length_max = std::max(e.length_max, el);
      e.width_max = std::max(e.width_max, ew);
    }
  e.palm_width = std::abs(palm_w / size - 1.0);
  e.palm_length = std::abs(palm_l / size - 1.0);
  return e;
}

struct SequenceSetup {
  int frames = 10;         // frames used, spread over the motion
  int motion_frames = 90;  // length of the synthetic motion
  int width = 640, height = 480;
  double noise = 3.0;
  bool known_init = true;  // frame 0's pose given (the init CSV), else automatic
};

// Renders an open-hand sequence of `truth` and calibrates the default model on it.
Errors calibrate_synthetic(const HandModel& truth, double size, uint64_t seed, const SequenceSetup& setup,
                           calibration::CalibrationResult* out = nullptr) {
  synth::MotionOptions mo;
  mo.frames = setup.motion_frames;
  mo.seed = seed;
  mo.width = setup.width;
  mo.height = setup.height;
  mo.rigid = true;
  const auto motion = synth::make_motion(truth, mo);
  synth::RenderOptions ro;
  ro.noise_sigma = setup.noise;
  synth::FrameRenderer renderer(truth, mo.width, mo.height, ro);
  kernels::EdgeExtractor extractor;
  kernels::EdgeParams ep;
  ep.distance_transform = false;
  extractor.configure(mo.width, mo.height, ep);
  kernels::EdgeMaps maps;
  extractor.prepare(maps);

  const auto t0 = std::chrono::steady_clock::now();
  const std::clock_t c0 = std::clock();
  calibration::HandCalibrator cal;
  cal.configure(default_hand_model(), mo.width, mo.height, calibration::CalibrationParams{});
  for (int i = 0; i < setup.frames; ++i) {
    const int fi = setup.frames > 1 ? i * (setup.motion_frames - 1) / (setup.frames - 1) : 0;
    const cv::Mat img = renderer.render(motion[fi], kernels::stream_key(seed, fi, 0x6e6f697365ull));
    const kernels::GreyView view{img.data, img.cols, img.rows, static_cast<std::ptrdiff_t>(img.step)};
    extractor.process(view, maps);
    cal.add_frame(maps, fi, (fi == 0 && setup.known_init) ? &motion[0] : nullptr);
  }
  const calibration::CalibrationResult r = cal.solve();
  Errors e = compare(r.model, truth, r.palm_width_factor, r.palm_length_factor, size);
  if (!setup.known_init) {
    // Defined up to the overall size: compare shapes at the truth's size.
    const double k = truth.fingers[kMiddle].lengths[0] / r.model.fingers[kMiddle].lengths[0];
    double num = 0, den = 0;
    for (int f = 0; f < kFingers; ++f)
      for (int j = 0; j < 3; ++j) {
        num += r.model.fingers[f].lengths[j] * truth.fingers[f].lengths[j];
        den += r.model.fingers[f].lengths[j] * r.model.fingers[f].lengths[j];
      }
    const double best = den > 0 ? num / den : k;
    e = compare(scaled(r.model, best), truth, r.palm_width_factor * best, r.palm_length_factor * best, size);
  }
  e.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  e.cpu_seconds = static_cast<double>(std::clock() - c0) / CLOCKS_PER_SEC;
  e.solve_seconds = r.seconds;
  e.sweeps = r.sweeps;
  e.evaluations = r.evaluations;
  e.iou_mean = r.iou_mean;
  e.frames = static_cast<int>(r.frames.size());
  if (out) *out = r;
  return e;
}

}  // namespace

TEST(CalibrationCost, MatchesSupersampledRasterOfTheModel) {
  // D against an empty silhouette is the model's area; against the model's own
  // thresholded coverage it is sum min(c, 1 - c); both against an 8x8-supersampled DepthRaster.
  const HandModel& m = default_hand_model();
  const JointAngles j = synth::open_posture();
  const HandGeometry g = forward_kinematics(m, j);
  Pose pose;
  pose.R = rotation_from_angles_deg(17.0, 8.0, -5.0);
  pose.s = 1.3;
  pose.tx = 180.3;
  pose.ty = 200.7;
  const int W = 360, H = 340, F = 8;
  for (const auto& k : project_keypoints(m, pose, j)) {  // the whole hand inside the raster
    ASSERT_GT(k.x(), 20);
    ASSERT_LT(k.x(), W - 20);
    ASSERT_GT(k.y(), 20);
    ASSERT_LT(k.y(), H - 20);
  }
  HandRasterizer hr;
  hr.configure(m);
  kernels::DepthRaster fine;
  fine.configure(W * F, H * F, false);
  RasterWindow win;
  win.scale = 1.0 / F;
  hr.draw(m, g, pose, win, fine);
  std::vector<uint8_t> mask(static_cast<size_t>(W) * H, 0);
  double coverage_sum = 0;
  std::vector<double> cov(mask.size(), 0.0);
  for (int y = 0; y < H * F; ++y)
    for (int x = 0; x < W * F; ++x)
      if (fine.label_at(x, y)) cov[static_cast<size_t>(y / F) * W + x / F] += 1.0 / (F * F);
  for (size_t i = 0; i < cov.size(); ++i) {
    coverage_sum += cov[i];
    mask[i] = cov[i] >= 0.5;
  }
  calibration::SilhouetteCost cost;
  cost.configure(static_cast<int>(m.palm_polygon.size()), 8);
  calibration::SilhouetteTarget empty;
  empty.assign(nullptr, 0, kernels::PixelBox{});
  const auto t0 = cost.evaluate(m, g, pose, empty);
  EXPECT_NEAR(t0.model_area, coverage_sum, 0.002 * coverage_sum);
  EXPECT_NEAR(t0.disagreement, coverage_sum, 0.002 * coverage_sum);

  calibration::SilhouetteTarget target;
  target.assign(mask.data(), W, kernels::PixelBox{0, 0, W - 1, H - 1});
  const auto t1 = cost.evaluate(m, g, pose, target);
  // sum |c - [c >= 0.5]| of the reference coverage.
  double expected = 0;
  for (const double c : cov) expected += std::min(c, 1.0 - c) * (c > 0 && c < 1);
  EXPECT_NEAR(t1.disagreement, expected, 0.05 * expected + 5.0);
  EXPECT_GT(t1.iou, 0.98);
  // Moving the model by 2 px costs about 2 px per unit of silhouette height and width.
  Pose moved = pose;
  moved.tx += 2.0;
  EXPECT_GT(cost.evaluate(m, g, moved, target).disagreement, t1.disagreement + 100.0);
}

TEST(Calibration, RecoversSegmentLengthsOfRandomHands) {
  SequenceSetup setup;
  for (const uint64_t seed : {11u, 12u}) {
    const HandModel truth = random_hand(seed);
    const Errors e = calibrate_synthetic(truth, truth_size(seed), seed, setup);
    std::printf("hand %llu: lengths mean %.2f%% max %.2f%%, widths mean %.2f%%, palm %.2f%% / %.2f%%, %.2f s "
                "(%.2f s CPU, %d sweeps, %lld evaluations)\n",
                static_cast<unsigned long long>(seed), 100 * e.length_mean, 100 * e.length_max, 100 * e.width_mean,
                100 * e.palm_width, 100 * e.palm_length, e.seconds, e.cpu_seconds, e.sweeps, e.evaluations);
    EXPECT_LT(e.length_mean, 0.03) << "hand " << seed;
    EXPECT_LT(e.palm_width, 0.03) << "hand " << seed;
    EXPECT_LT(e.palm_length, 0.03) << "hand " << seed;
  }
}

// The figures of docs/calibration.md over many random hands (slow; not run by
// default):
//   HANDCAP_CALIB_HANDS=10 build/calib/tests/handcap_tests --gtest_also_run_disabled_tests
//     --gtest_filter='Calibration.DISABLED_Report'
TEST(Calibration, DISABLED_Report) {
  const char* env = std::getenv("HANDCAP_CALIB_HANDS");
  const int hands = env ? std::max(1, std::atoi(env)) : 10;
  struct Case {
    const char* name;
    double width_jitter;
    bool known_init;
  };
  for (const Case c : {Case{"init pose, lengths +-6%", 0.0, true}, Case{"init pose, lengths and widths +-6%", 0.06, true},
                       Case{"auto init (shape only), lengths +-6%", 0.0, false}}) {
    SequenceSetup setup;
    setup.known_init = c.known_init;
    Errors sum, worst;
    std::printf("\n%s: %d hands, %d of %d frames, %dx%d, noise %.0f\n", c.name, hands, setup.frames,
                setup.motion_frames, setup.width, setup.height, setup.noise);
    std::printf("%5s %6s | %8s %8s | %8s %8s | %7s %7s | %6s %6s %5s %7s %6s\n", "hand", "size", "len mean", "len max",
                "wid mean", "wid max", "palm w", "palm l", "IoU", "fit s", "sweep", "total s", "cpu s");
    for (int h = 0; h < hands; ++h) {
      const uint64_t seed = 1000 + static_cast<uint64_t>(h);
      const HandModel truth = random_hand(seed, 0.06, c.width_jitter);
      const Errors e = calibrate_synthetic(truth, truth_size(seed), seed, setup);
      std::printf("%5d %6.3f | %7.2f%% %7.2f%% | %7.2f%% %7.2f%% | %6.2f%% %6.2f%% | %6.4f %6.2f %5d %7.2f %6.2f\n", h,
                  truth_size(seed), 100 * e.length_mean, 100 * e.length_max, 100 * e.width_mean, 100 * e.width_max,
                  100 * e.palm_width, 100 * e.palm_length, e.iou_mean, e.solve_seconds, e.sweeps, e.seconds, e.cpu_seconds);
      sum.length_mean += e.length_mean / hands;
      sum.width_mean += e.width_mean / hands;
      sum.palm_width += e.palm_width / hands;
      sum.palm_length += e.palm_length / hands;
      sum.seconds += e.seconds / hands;
      sum.solve_seconds += e.solve_seconds / hands;
      sum.cpu_seconds += e.cpu_seconds / hands;
      worst.length_mean = std::max(worst.length_mean, e.length_mean);
      worst.length_max = std::max(worst.length_max, e.length_max);
      worst.width_max = std::max(worst.width_max, e.width_max);
      worst.palm_width = std::max(worst.palm_width, e.palm_width);
      worst.palm_length = std::max(worst.palm_length, e.palm_length);
      worst.seconds = std::max(worst.seconds, e.seconds);
    }
    std::printf("mean over hands: lengths %.2f%% (worst hand %.2f%%, worst segment %.2f%%), widths %.2f%% (worst "
                "segment %.2f%%), palm width %.2f%% (worst %.2f%%), palm length %.2f%% (worst %.2f%%), "
                "%.2f s per hand (fit %.2f s, worst %.2f s; %.2f s CPU)\n",
                100 * sum.length_mean, 100 * worst.length_mean, 100 * worst.length_max, 100 * sum.width_mean,
                100 * worst.width_max, 100 * sum.palm_width, 100 * worst.palm_width, 100 * sum.palm_length,
                100 * worst.palm_length, sum.seconds, sum.solve_seconds, worst.seconds, sum.cpu_seconds);
  }
}

TEST(CalibrationCli, FitsASynthSequenceAndReportsBadInputs) {
  // handcap synth renders the random hand; handcap calibrate starts from the
  // built-in model (not the sequence's hand.json) and holds init.csv's scale.
  test::TempDir d;
  const uint64_t seed = 31;
  const HandModel truth = random_hand(seed);
  write_hand_json(d.file("truth.json"), truth);
  const std::string seq = d.file("seq");
  ASSERT_EQ(test::run_handcap("-q synth '" + seq + "' --rigid --frames 40 --seed 5 --hand '" + d.file("truth.json") + "'"),
            exit_code::kOk);
  std::string err;
  ASSERT_EQ(test::run_handcap("calibrate --source '" + seq + "' --out '" + d.file("fit.json") + "' --frames 6", nullptr, &err),
            exit_code::kOk)
      << err;
  EXPECT_NE(err.find("size x"), std::string::npos) << err;
  const HandModel fit = read_hand_json(d.file("fit.json"));
  const Errors e = compare(fit, truth, 1.0, 1.0, 1.0);
  EXPECT_LT(e.length_mean, 0.03) << err;

  EXPECT_EQ(test::run_handcap("-q calibrate --source '" + d.file("missing") + "' --out '" + d.file("x.json") + "'"),
            exit_code::kInput);
  EXPECT_EQ(test::run_handcap("-q calibrate --source '" + seq + "' --out '" + d.file("no/such/dir/x.json") + "'"),
            exit_code::kOutput);
  EXPECT_EQ(test::run_handcap("-q calibrate --out '" + d.file("x.json") + "'"), exit_code::kUsage);
}
