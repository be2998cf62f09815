// The hand-colour model and the real-scene edge stage
// (kernels/colour/hand_colour.hpp, EdgeExtractor::process_scene).
#include <gtest/gtest.h>

#include <algorithm>
#include <array>
#include <cmath>
#include <random>
#include <vector>

#include "kernels/colour/hand_colour.hpp"
#include "kernels/edges/edge_extractor.hpp"

using namespace handcap::kernels;

namespace {

constexpr int kW = 320, kH = 240;

// An open right hand, fingers up, wrist at (160, 200): 21 points in
// MediaPipe order, x0, y0, x1, y1, ...
std::array<float, 42> open_hand() {
  std::array<float, 42> uv{};
  auto set = [&](int k, float x, float y) { uv[2 * k] = x, uv[2 * k + 1] = y; };
  set(0, 160, 200);
  set(1, 132, 188), set(2, 114, 172), set(3, 100, 157), set(4, 90, 142);
  const float xs[] = {134, 154, 174, 194};
  for (int f = 0; f < 4; ++f) {
    set(5 + 4 * f, xs[f], 140), set(6 + 4 * f, xs[f], 112), set(7 + 4 * f, xs[f], 94), set(8 + 4 * f, xs[f], 78);
  }
  return uv;
}

struct Scene {
  std::vector<uint8_t> rgb = std::vector<uint8_t>(static_cast<size_t>(kW) * kH * 3);
  std::vector<uint8_t> grey = std::vector<uint8_t>(static_cast<size_t>(kW) * kH);
  std::vector<uint8_t> hand = std::vector<uint8_t>(static_cast<size_t>(kW) * kH);  // 1: hand (not forearm)
  RgbView view() const { return {rgb.data(), kW, kH, kW * 3}; }
  GreyView grey_view() const { return {grey.data(), kW, kH, kW}; }
};

// Clutter of coloured stripes (blue, green, purple, grey: no skin tone), the
// hand of `region` in skin colour with noise, and a forearm of the same
// colour below the wrist.
Scene make_scene(const HandRegion& region, uint32_t seed) {
  Scene s;
  std::mt19937 rng(seed);
  std::normal_distribution<float> noise(0.f, 4.f);
  const std::array<std::array<int, 3>, 4> clutter = {{{40, 60, 170}, {50, 150, 70}, {120, 60, 150}, {128, 128, 128}}};
  for (int y = 0; y < kH; ++y)
    for (int x = 0; x < kW; ++x) {
      const size_t i = static_cast<size_t>(y) * kW + x;
      std::array<int, 3> c = clutter[static_cast<size_t>(((x + 2 * y) / 12) % 4)];
      const bool hand = region.inside_hand(static_cast<float>(x), static_cast<float>(y)) &&
                        !region.beyond_wrist(static_cast<float>(x), static_cast<float>(y));
      const bool forearm = std::abs(x - 160) < 22 && y > 200;
      if (hand || forearm) c = {205, 150, 120};
      s.hand[i] = hand ? 1 : 0;
      for (int k = 0; k < 3; ++k)
        s.rgb[3 * i + static_cast<size_t>(k)] =
            static_cast<uint8_t>(std::clamp(static_cast<int>(std::lround(c[static_cast<size_t>(k)] + noise(rng))), 0, 255));
      s.grey[i] = static_cast<uint8_t>((77 * s.rgb[3 * i] + 150 * s.rgb[3 * i + 1] + 29 * s.rgb[3 * i + 2]) >> 8);
    }
  return s;
}

// The open hand's scene, a model learned from it and an extractor with its
// maps, as the real-scene path starts.
struct Learned {
  HandRegion region;
  Scene scene;
  HandColourModel model;
  EdgeExtractor extractor;
  EdgeMaps maps;
  explicit Learned(uint32_t seed, const EdgeParams& params = {}) {
    const auto uv = open_hand();
    region = make_hand_region(uv.data(), kW, kH);
    scene = make_scene(region, seed);
    EXPECT_TRUE(model.learn(scene.view(), region));
    extractor.configure(kW, kH, params);
    extractor.prepare(maps);
  }
  EdgeStatus process_scene() {
    return extractor.process_scene(scene.grey_view(), scene.view(), region, model, maps);
  }
};

}  // namespace

TEST(KernelsHandColour, ChromaBinsFollowBt601AndSetAsideDarkAndBrightPixels) {
  EXPECT_EQ(HandColourModel::bin_of(128, 128, 128, 24, 250), 16 * 32 + 16);  // grey: Cr = Cb = 128
  EXPECT_EQ(HandColourModel::bin_of(0, 0, 0, 24, 250), HandColourModel::kBins - 1);
  EXPECT_EQ(HandColourModel::bin_of(255, 255, 255, 24, 250), HandColourModel::kBins - 1);
  const int skin = HandColourModel::bin_of(205, 150, 120, 24, 250);
  EXPECT_GT(skin / 32, 16);  // Cr above neutral
  EXPECT_LT(skin % 32, 16);  // Cb below
  EXPECT_NE(skin, HandColourModel::bin_of(40, 60, 170, 24, 250));
}

TEST(KernelsHandColour, RegionHoldsPalmAndFingersCutsTheForearmAndRefusesBadPoints) {
  const auto uv = open_hand();
  const HandRegion r = make_hand_region(uv.data(), kW, kH);
  ASSERT_TRUE(r.valid);
  EXPECT_TRUE(r.inside_hand(164, 170));   // palm
  EXPECT_TRUE(r.inside_hand(154, 95));    // middle finger
  EXPECT_FALSE(r.inside_hand(164, 100));  // between middle and ring
  EXPECT_FALSE(r.inside_hand(40, 40));
  EXPECT_TRUE(r.beyond_wrist(160, 225));
  EXPECT_FALSE(r.beyond_wrist(160, 195));
  EXPECT_TRUE(r.inside_hull(164, 100));
  EXPECT_LE(r.box.x0, 90);
  EXPECT_GE(r.box.y1, 200);
  EXPECT_LE(r.box.x1, kW - 1);
  auto bad = uv;
  bad[7] = std::nanf("");
  EXPECT_FALSE(make_hand_region(bad.data(), kW, kH).valid);
  std::array<float, 42> tiny{};
  EXPECT_FALSE(make_hand_region(tiny.data(), kW, kH).valid);
}

TEST(KernelsHandColour, LearnsTheHandAgainstClutterAndHoldsWithoutEvidence) {
  const auto uv = open_hand();
  const HandRegion r = make_hand_region(uv.data(), kW, kH);
  const Scene s = make_scene(r, 1);
  HandColourModel model;
  EXPECT_FALSE(model.learned());
  ASSERT_TRUE(model.learn(s.view(), r));
  EXPECT_GT(model.table(HandColourModel::bin_of(205, 150, 120, 24, 250)), 230);
  for (const auto& c : {std::array<int, 3>{40, 60, 170}, {50, 150, 70}, {120, 60, 150}, {128, 128, 128}})
    EXPECT_LT(model.table(HandColourModel::bin_of(static_cast<uint8_t>(c[0]), static_cast<uint8_t>(c[1]),
                                                  static_cast<uint8_t>(c[2]), 24, 250)),
              30);
  // A region in an empty corner has no hand samples: nothing learned, the table stays.
  HandRegion off = r;
  off.capsule_count = 0;
  off.palm_count = 0;
  const uint8_t before = model.table(HandColourModel::bin_of(205, 150, 120, 24, 250));
  EXPECT_FALSE(model.learn(s.view(), off));
  EXPECT_EQ(model.frames(), 1);
  EXPECT_EQ(model.table(HandColourModel::bin_of(205, 150, 120, 24, 250)), before);
}

TEST(KernelsHandColour, SceneSilhouetteIsTheHandWithoutForearmAndEdgesLieOnItsOutline) {
  Learned l(2);
  const Scene& s = l.scene;
  const EdgeMaps& maps = l.maps;
  ASSERT_EQ(l.process_scene(), EdgeStatus::kOk);
  EXPECT_TRUE(maps.scene);
  int both = 0, either = 0, forearm = 0;
  for (int y = 0; y < kH; ++y)
    for (int x = 0; x < kW; ++x) {
      const size_t i = static_cast<size_t>(y) * kW + x;
      const bool sil = maps.silhouette[i] != 0, hand = s.hand[i] != 0;
      both += sil && hand;
      either += sil || hand;
      forearm += sil && y > 215;
    }
  EXPECT_GT(static_cast<double>(both) / either, 0.9);
  EXPECT_EQ(forearm, 0);
  int sil_total = 0;
  for (const uint8_t v : maps.silhouette) sil_total += v != 0;
  EXPECT_EQ(maps.silhouette_area, sil_total);
  // The edges kept are the hand's outline, within 3 px (the stripes' own
  // edges carry no hand colour on either side; the forearm's first pixels
  // inside the wrist margin make the few others).
  ASSERT_GT(maps.edge_count, 100);
  int far = 0;
  for (int y = 0; y < kH; ++y)
    for (int x = 0; x < kW; ++x) {
      if (maps.edge[static_cast<size_t>(y) * kW + x] == 0) continue;
      bool in = false, out = false;
      for (int v = std::max(0, y - 3); v <= std::min(kH - 1, y + 3); ++v)
        for (int u = std::max(0, x - 3); u <= std::min(kW - 1, x + 3); ++u)
          (s.hand[static_cast<size_t>(v) * kW + u] ? in : out) = true;
      far += !(in && out);
    }
  EXPECT_LE(far, maps.edge_count / 25) << far << " of " << maps.edge_count;
  // Without the colour filter the stripes' edges come back.
  EdgeParams all;
  all.colour_edge_contrast = 0;
  Learned unfiltered(2, all);
  unfiltered.process_scene();
  EXPECT_GT(unfiltered.maps.edge_count, 2 * maps.edge_count);
}

TEST(KernelsHandColour, ACleanFrameAfterASceneFrameLeavesNoHandProbabilityBehind) {
  Learned l(3);
  const Scene& s = l.scene;
  EdgeMaps& maps = l.maps;
  EdgeExtractor& extractor = l.extractor;
  l.process_scene();
  EXPECT_GT(std::count_if(maps.hand_probability.begin(), maps.hand_probability.end(), [](uint8_t v) { return v > 0; }),
            1000);
  extractor.process(s.grey_view(), maps);
  EXPECT_FALSE(maps.scene);
  EXPECT_EQ(std::count_if(maps.hand_probability.begin(), maps.hand_probability.end(), [](uint8_t v) { return v > 0; }),
            0);
  // Bad sizes leave the maps alone.
  const RgbView small{s.rgb.data(), kW / 2, kH, kW * 3};
  EXPECT_EQ(extractor.process_scene(s.grey_view(), small, l.region, l.model, maps), EdgeStatus::kBadSize);
}
