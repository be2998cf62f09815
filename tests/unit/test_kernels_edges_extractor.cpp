// EdgeExtractor on synthetic frames (engine/synth): silhouette against the
// renderer's noise-free coverage, edges against the model's true patch
// boundaries (rasterised label map), brighter and darker hands, empty frames,
// statuses, no reallocation in process(), maps reset outside the roi, and the
// SIMD path equal to the scalar path over a whole frame.
#include <cstdio>
#include <vector>

#include <gtest/gtest.h>
#include <opencv2/core.hpp>

#include "engine/model/hand_raster.hpp"
#include "engine/model/kinematics.hpp"
#include "engine/synth/synth.hpp"
#include "kernels/edges/edge_extractor.hpp"

using namespace handcap;
using kernels::EdgeExtractor;
using kernels::EdgeMaps;
using kernels::EdgeStatus;

namespace {

constexpr int kW = 640, kH = 480;

struct Scene {
  cv::Mat image;                // CV_8UC1 frame
  cv::Mat coverage;             // CV_32F noise-free coverage
  std::vector<uint8_t> labels;  // model patch labels at frame resolution (0 background)
  kernels::GreyView view() const { return {image.data, image.cols, image.rows, static_cast<std::ptrdiff_t>(image.step)}; }
};

std::vector<PoseRecord> motion() {
  synth::MotionOptions mo;
  mo.frames = 60;
  mo.seed = 21;
  mo.width = kW;
  mo.height = kH;
  return synth::make_motion(default_hand_model(), mo);
}

Scene render(const PoseRecord& truth, const synth::RenderOptions& ro, uint64_t key, bool blank = false) {
  const HandModel& m = default_hand_model();
  synth::FrameRenderer renderer(m, kW, kH, ro);
  Scene s;
  s.image = renderer.render(truth, key, blank).clone();
  s.coverage = renderer.coverage().clone();
  kernels::DepthRaster raster;
  raster.configure(kW, kH, false);
  if (!blank) {
    HandRasterizer hr;
    hr.configure(m);
    hr.draw(m, forward_kinematics(m, truth.joints), truth.pose, RasterWindow{}, raster);
  }
  s.labels.assign(raster.labels(), raster.labels() + static_cast<std::size_t>(kW) * kH);
  return s;
}

synth::RenderOptions options(double noise, double blur) {
  synth::RenderOptions ro;
  ro.noise_sigma = noise;
  ro.blur_px = blur;
  return ro;
}

double silhouette_iou(const EdgeMaps& maps, const cv::Mat& coverage) {
  long inter = 0, uni = 0;
  for (int y = 0; y < kH; ++y)
    for (int x = 0; x < kW; ++x) {
      const bool a = maps.silhouette[maps.index(x, y)] != 0;
      const bool b = coverage.at<float>(y, x) >= 0.5f;
      inter += a && b;
      uni += a || b;
    }
  return uni == 0 ? 1.0 : static_cast<double>(inter) / static_cast<double>(uni);
}

// Any set pixel of `mask` within Euclidean distance `radius` (1 or 2) of (x, y).
bool near_set(const std::vector<uint8_t>& mask, int x, int y, int radius = 2) {
  for (int dy = -radius; dy <= radius; ++dy)
    for (int dx = -radius; dx <= radius; ++dx) {
      const int xx = x + dx, yy = y + dy;
      if (dx * dx + dy * dy > radius * radius || xx < 0 || yy < 0 || xx >= kW || yy >= kH) continue;
      if (mask[static_cast<std::size_t>(yy) * kW + xx]) return true;
    }
  return false;
}

struct EdgeScore {
  double outline_recall = 0;   // true outline pixels with an edge within 2 px
  double internal_recall = 0;  // true patch-to-patch boundary pixels with an edge within 2 px
  double precision = 0;        // edge pixels within 2 px of a true boundary
  double outline_recall_1px = 0, precision_1px = 0;  // the same within 1 px (reported, not asserted)
};

EdgeScore score_edges(const EdgeMaps& maps, const std::vector<uint8_t>& labels) {
  std::vector<uint8_t> outline(labels.size(), 0), internal(labels.size(), 0), boundary(labels.size(), 0);
  for (int y = 0; y < kH; ++y)
    for (int x = 0; x < kW; ++x) {
      const uint8_t l = labels[static_cast<std::size_t>(y) * kW + x];
      for (const auto& [dx, dy] : {std::pair{1, 0}, std::pair{0, 1}}) {
        if (x + dx >= kW || y + dy >= kH) continue;
        const uint8_t m = labels[static_cast<std::size_t>(y + dy) * kW + x + dx];
        if (l == m) continue;
        auto& kind = (l == 0 || m == 0) ? outline : internal;
        kind[static_cast<std::size_t>(y) * kW + x] = kind[static_cast<std::size_t>(y + dy) * kW + x + dx] = 1;
        boundary[static_cast<std::size_t>(y) * kW + x] = boundary[static_cast<std::size_t>(y + dy) * kW + x + dx] = 1;
      }
    }
  long outline_n = 0, outline_hit = 0, internal_n = 0, internal_hit = 0, edges = 0, edges_near = 0;
  long outline_hit1 = 0, edges_near1 = 0;
  for (int y = 0; y < kH; ++y)
    for (int x = 0; x < kW; ++x) {
      const std::size_t i = static_cast<std::size_t>(y) * kW + x;
      // Count the outline on its foreground side only (one pixel per crossing).
      if (outline[i] && labels[i] != 0) {
        ++outline_n;
        outline_hit += near_set(maps.edge, x, y);
        outline_hit1 += near_set(maps.edge, x, y, 1);
      }
      if (internal[i]) {
        ++internal_n;
        internal_hit += near_set(maps.edge, x, y);
      }
      if (maps.edge[i]) {
        ++edges;
        edges_near += near_set(boundary, x, y);
        edges_near1 += near_set(boundary, x, y, 1);
      }
    }
  EdgeScore s;
  s.outline_recall = outline_n ? static_cast<double>(outline_hit) / outline_n : 0.0;
  s.internal_recall = internal_n ? static_cast<double>(internal_hit) / internal_n : 0.0;
  s.precision = edges ? static_cast<double>(edges_near) / edges : 0.0;
  s.outline_recall_1px = outline_n ? static_cast<double>(outline_hit1) / outline_n : 0.0;
  s.precision_1px = edges ? static_cast<double>(edges_near1) / edges : 0.0;
  return s;
}

struct Quality {
  double iou = 1, outline_recall = 1, internal_recall = 1, precision = 1;  // worst over the frames
};

Quality measure(const synth::RenderOptions& ro, const char* label) {
  const auto truth = motion();
  EdgeExtractor ex;
  ex.configure(kW, kH, kernels::EdgeParams{});
  EdgeMaps maps;
  ex.prepare(maps);
  Quality q;
  for (const int f : {0, 17, 34, 59}) {
    const Scene s = render(truth[static_cast<std::size_t>(f)], ro, 1000 + static_cast<uint64_t>(f));
    EXPECT_EQ(ex.process(s.view(), maps), EdgeStatus::kOk);
    const double iou = silhouette_iou(maps, s.coverage);
    const EdgeScore e = score_edges(maps, s.labels);
    std::printf("[ figures  ] %s frame %d: silhouette IoU %.4f; within 2 px: outline recall %.4f, internal recall "
                "%.4f, precision %.4f; within 1 px: outline recall %.4f, precision %.4f; edges %d, area %d, "
                "noise %.2f, thresholds %d/%d/%d\n",
                label, f, iou, e.outline_recall, e.internal_recall, e.precision, e.outline_recall_1px, e.precision_1px,
                maps.edge_count, maps.silhouette_area, maps.noise_sigma, maps.silhouette_threshold, maps.edge_low,
                maps.edge_high);
    q.iou = std::min(q.iou, iou);
    q.outline_recall = std::min(q.outline_recall, e.outline_recall);
    q.internal_recall = std::min(q.internal_recall, e.internal_recall);
    q.precision = std::min(q.precision, e.precision);
  }
  return q;
}

void expect_maps_equal(const EdgeMaps& a, const EdgeMaps& b, const char* what) {
  EXPECT_EQ(a.smooth, b.smooth) << what;
  EXPECT_EQ(a.gx, b.gx) << what;
  EXPECT_EQ(a.gy, b.gy) << what;
  EXPECT_EQ(a.magnitude, b.magnitude) << what;
  EXPECT_EQ(a.edge, b.edge) << what;
  EXPECT_EQ(a.silhouette, b.silhouette) << what;
  EXPECT_EQ(a.distance, b.distance) << what;
  EXPECT_EQ(a.nearest, b.nearest) << what;
  EXPECT_EQ(a.edge_count, b.edge_count) << what;
  EXPECT_EQ(a.silhouette_area, b.silhouette_area) << what;
}

}  // namespace

TEST(KernelsEdgesExtractor, SilhouetteAndEdgesAtNoise3) {
  const Quality q = measure(options(3.0, 0.0), "noise 3");
  EXPECT_GT(q.iou, 0.97);
  EXPECT_GT(q.outline_recall, 0.97);
  EXPECT_GT(q.precision, 0.95);
  EXPECT_GT(q.internal_recall, 0.3);
}

TEST(KernelsEdgesExtractor, SilhouetteAndEdgesAtNoise9Blur15) {
  const Quality q = measure(options(9.0, 1.5), "noise 9 blur 1.5");
  EXPECT_GT(q.iou, 0.93);
  EXPECT_GT(q.outline_recall, 0.93);
  EXPECT_GT(q.precision, 0.9);
  EXPECT_GT(q.internal_recall, 0.2);
}

TEST(KernelsEdgesExtractor, DarkerHandThanBackground) {
  synth::RenderOptions ro = options(3.0, 0.0);
  ro.background = 215;
  ro.shading.albedo = 80;  // hand 36..80 on 215
  const auto truth = motion();
  EdgeExtractor ex;
  ex.configure(kW, kH, kernels::EdgeParams{});
  EdgeMaps maps;
  ex.prepare(maps);
  const Scene s = render(truth[5], ro, 55);
  ASSERT_EQ(ex.process(s.view(), maps), EdgeStatus::kOk);
  EXPECT_NEAR(maps.background_level, 215.f, 1.f);
  EXPECT_GT(silhouette_iou(maps, s.coverage), 0.97);
  const EdgeScore e = score_edges(maps, s.labels);
  EXPECT_GT(e.outline_recall, 0.95);
  EXPECT_GT(e.precision, 0.9);
}

TEST(KernelsEdgesExtractor, EmptyFrameHasEmptyStatusAndZeroArea) {
  const auto truth = motion();
  EdgeExtractor ex;
  ex.configure(kW, kH, kernels::EdgeParams{});
  EdgeMaps maps;
  ex.prepare(maps);
  for (const double noise : {1.0, 9.0}) {
    const Scene s = render(truth[0], options(noise, noise > 5 ? 1.5 : 0.0), 9, /*blank=*/true);
    ASSERT_EQ(ex.process(s.view(), maps), EdgeStatus::kEmpty) << noise;
    EXPECT_EQ(maps.silhouette_area, 0);
    EXPECT_TRUE(maps.silhouette_box.empty());
    for (const uint8_t v : maps.silhouette) ASSERT_EQ(v, 0);
    EXPECT_EQ(maps.roi.x0, 0);
    EXPECT_EQ(maps.roi.x1, kW - 1);
    EXPECT_EQ(maps.roi.y1, kH - 1);
    // Noise alone gives (almost) no edges over the whole frame.
    EXPECT_LT(maps.edge_count, 50) << noise;
  }
}

TEST(KernelsEdgesExtractor, StatusesForMisuse) {
  EdgeExtractor ex;
  EdgeMaps maps;
  std::vector<uint8_t> pixels(static_cast<std::size_t>(kW) * kH, 40);
  const kernels::GreyView view{pixels.data(), kW, kH, kW};
  EXPECT_EQ(ex.process(view, maps), EdgeStatus::kNotConfigured);
  ex.configure(kW, kH, kernels::EdgeParams{});
  EXPECT_EQ(ex.process(view, maps), EdgeStatus::kBadSize);  // maps not prepared
  ex.prepare(maps);
  EXPECT_EQ(ex.process({pixels.data(), kW - 1, kH, kW}, maps), EdgeStatus::kBadSize);
  EXPECT_EQ(ex.process(view, maps), EdgeStatus::kEmpty);
  kernels::EdgeParams bad;
  bad.max_distance = 500.f;
  EXPECT_THROW(ex.configure(kW, kH, bad), std::invalid_argument);
  EXPECT_THROW(ex.configure(8, 8, kernels::EdgeParams{}), std::invalid_argument);
  EXPECT_STREQ(kernels::to_string(EdgeStatus::kEmpty), "empty");
}

// The test binary's global operator new is already replaced by
// test_pipeline_alloc.cpp (one replacement per program), so this test checks
// that no buffer of the maps is reallocated, grown or swapped by process():
// every plane keeps its address and capacity over frames of different hand
// sizes, an empty frame and both kernel paths. (The pipeline's counting
// allocator covers process() inside the running pipeline.)
TEST(KernelsEdgesExtractor, ProcessDoesNotReallocate) {
  const auto truth = motion();
  const Scene a = render(truth[3], options(9.0, 1.5), 1);
  PoseRecord big = truth[40];
  big.pose.s *= 1.3;
  const Scene b = render(big, options(3.0, 0.0), 2);
  const Scene blank = render(truth[0], options(3.0, 0.0), 3, true);
  EdgeExtractor ex;
  ex.configure(kW, kH, kernels::EdgeParams{});
  EdgeMaps maps;
  ex.prepare(maps);
  struct Buffer {
    const void* data;
    std::size_t capacity;
    bool operator==(const Buffer&) const = default;
  };
  auto buffers = [&] {
    return std::vector<Buffer>{{maps.smooth.data(), maps.smooth.capacity()},
                               {maps.gx.data(), maps.gx.capacity()},
                               {maps.gy.data(), maps.gy.capacity()},
                               {maps.magnitude.data(), maps.magnitude.capacity()},
                               {maps.edge.data(), maps.edge.capacity()},
                               {maps.silhouette.data(), maps.silhouette.capacity()},
                               {maps.distance.data(), maps.distance.capacity()},
                               {maps.nearest.data(), maps.nearest.capacity()}};
  };
  const std::vector<Buffer> before = buffers();
  for (const kernels::KernelPath path : {kernels::KernelPath::kSimd, kernels::KernelPath::kScalar}) {
    ex.set_kernel_path(path);
    EXPECT_EQ(ex.process(a.view(), maps), EdgeStatus::kOk);
    EXPECT_EQ(ex.process(blank.view(), maps), EdgeStatus::kEmpty);
    EXPECT_EQ(ex.process(b.view(), maps), EdgeStatus::kOk);
    EXPECT_TRUE(buffers() == before);
  }
}

TEST(KernelsEdgesExtractor, MapsOutsideRoiAreResetBetweenFrames) {
  // After any history, the maps of a frame equal those of a fresh extractor
  // that saw only that frame: nothing of the previous hand position survives.
  const auto truth = motion();
  PoseRecord left = truth[10], right = truth[10];
  left.pose.tx -= 130;
  right.pose.tx += 130;
  right.pose.ty += 40;
  const Scene a = render(left, options(3.0, 0.0), 11);
  const Scene b = render(right, options(3.0, 0.0), 12);
  const Scene blank = render(truth[0], options(3.0, 0.0), 13, true);
  EdgeExtractor ex;
  ex.configure(kW, kH, kernels::EdgeParams{});
  for (const Scene* last : {&a, &b, &blank}) {
    EdgeMaps fresh;
    ex.prepare(fresh);
    ex.process(last->view(), fresh);
    for (const Scene* first : {&a, &b, &blank}) {
      EdgeMaps maps;
      ex.prepare(maps);
      ex.process(first->view(), maps);
      ex.process(last->view(), maps);
      expect_maps_equal(maps, fresh, "history");
    }
  }
  // And outside the roi / distance box the maps hold their defaults.
  EdgeMaps maps;
  ex.prepare(maps);
  ex.process(a.view(), maps);
  ASSERT_EQ(ex.process(b.view(), maps), EdgeStatus::kOk);
  long outside_roi = 0;
  for (int y = 0; y < kH; ++y)
    for (int x = 0; x < kW; ++x) {
      const std::size_t i = maps.index(x, y);
      const bool in_roi = x >= maps.roi.x0 && x <= maps.roi.x1 && y >= maps.roi.y0 && y <= maps.roi.y1;
      const auto& db = maps.distance_box;
      const bool in_dist = x >= db.x0 && x <= db.x1 && y >= db.y0 && y <= db.y1;
      if (!in_roi) {
        ++outside_roi;
        ASSERT_EQ(maps.edge[i], 0);
        ASSERT_EQ(maps.silhouette[i], 0);
        ASSERT_EQ(maps.magnitude[i], 0);
        ASSERT_EQ(maps.smooth[i], 0);
      }
      if (!in_dist) {
        ASSERT_EQ(maps.distance[i], maps.max_distance);
        ASSERT_EQ(maps.nearest[i], -1);
      }
    }
  EXPECT_GT(outside_roi, kW * kH / 4);
  // The left hand's position is outside this roi.
  EXPECT_GT(maps.roi.x0, 200);
}

TEST(KernelsEdgesExtractor, SimdPathEqualsScalarPath) {
  const auto truth = motion();
  for (const auto& ro : {options(9.0, 1.5), options(1.0, 0.0)}) {
    const Scene s = render(truth[25], ro, 77);
    EdgeExtractor simd, scalar;
    simd.configure(kW, kH, kernels::EdgeParams{});
    scalar.configure(kW, kH, kernels::EdgeParams{});
    scalar.set_kernel_path(kernels::KernelPath::kScalar);
    EdgeMaps a, b;
    simd.prepare(a);
    scalar.prepare(b);
    ASSERT_EQ(simd.process(s.view(), a), EdgeStatus::kOk);
    ASSERT_EQ(scalar.process(s.view(), b), EdgeStatus::kOk);
    expect_maps_equal(a, b, "simd vs scalar");
    EXPECT_GT(a.edge_count, 500);
  }
}
