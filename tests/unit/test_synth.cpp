// Synthetic sequences: determinism for a seed, files readable by the format
// readers, rendered silhouette matching the model.
#include <filesystem>

#include <gtest/gtest.h>

#include "engine/io/hand_json.hpp"
#include "engine/io/pose_csv.hpp"
#include "engine/io/sequence_json.hpp"
#include "engine/model/kinematics.hpp"
#include "engine/synth/synth.hpp"
#include "platform/sources/image_header.hpp"
#include "tests/support/test_support.hpp"

using namespace handcap;

namespace {
synth::SynthOptions small_options(uint64_t seed) {
  synth::SynthOptions o;
  o.motion.frames = 6;
  o.motion.seed = seed;
  o.motion.width = 160;
  o.motion.height = 120;
  return o;
}
}  // namespace

TEST(Synth, SameSeedSameFilesOtherSeedOtherFrames) {
  test::TempDir a, b, c;
  synth::write_sequence(a.path(), default_hand_model(), small_options(3));
  synth::write_sequence(b.path(), default_hand_model(), small_options(3));
  synth::write_sequence(c.path(), default_hand_model(), small_options(4));
  for (const char* f : {"sequence.json", "hand.json", "init.csv", "truth.csv", "frames/000000.png", "frames/000005.png"})
    EXPECT_EQ(test::read_file(a.file(f)), test::read_file(b.file(f))) << f;
  EXPECT_NE(test::read_file(a.file("truth.csv")), test::read_file(c.file("truth.csv")));
}

TEST(Synth, FolderFollowsTheSpec) {
  test::TempDir a;
  synth::write_sequence(a.path(), default_hand_model(), small_options(5));
  const SequenceSpec spec = read_sequence_json(a.path());
  EXPECT_EQ(spec.count, 6);
  const HandModel m = read_hand_json(spec.path_of(spec.hand));
  const auto init = read_pose_csv(spec.path_of(spec.init));
  const auto truth = read_pose_csv(spec.path_of(spec.truth));
  ASSERT_EQ(init.size(), 1u);
  ASSERT_EQ(truth.size(), 6u);
  EXPECT_EQ(init[0].frame, 0);
  EXPECT_NEAR(init[0].pose.tx, truth[0].pose.tx, 1e-3);
  for (int i = 0; i < 6; ++i) {
    // An 8-bit grey PNG of the motion's size, complete up to IEND.
    const std::string png = test::read_file(spec.frame_path(i));
    const auto* bytes = reinterpret_cast<const uint8_t*>(png.data());
    platform::ImageHeader header;
    ASSERT_EQ(platform::probe_image_header(bytes, png.size(), header), nullptr) << spec.frame_path(i);
    EXPECT_EQ(platform::check_image_complete(header, bytes, png.size()), nullptr);
    EXPECT_EQ(header.kind, platform::ImageKind::kPng);
    EXPECT_EQ(header.channels, 1);
    EXPECT_EQ(header.bit_depth, 8);
    EXPECT_EQ(header.width, 160);
    EXPECT_EQ(header.height, 120);
    EXPECT_TRUE(within_limits(m, truth[i].joints, 1e-3));
  }
}

TEST(Synth, SilhouetteOfFramesMatchesIndependentRasterOfTruth) {
  // Threshold the noisy frame and compare with a plain raster of truth.csv:
  // the IoU an independent implementation of the spec would measure.
  const HandModel& m = default_hand_model();
  synth::MotionOptions mo;
  mo.frames = 40;
  mo.seed = 9;
  const auto truth = synth::make_motion(m, mo);
  synth::RenderOptions ro;
  synth::FrameRenderer renderer(m, mo.width, mo.height, ro);
  HandRasterizer hr;
  hr.configure(m);
  kernels::DepthRaster r;
  r.configure(mo.width, mo.height, false);
  double iou_sum = 0;
  int n = 0;
  for (int f = 0; f < mo.frames; f += 13) {
    const cv::Mat img = renderer.render(truth[f], 77 + f);
    r.clear();
    hr.draw(m, forward_kinematics(m, truth[f].joints), truth[f].pose, RasterWindow{}, r);
    const double thr = 0.5 * (ro.background + 0.45 * ro.shading.albedo);
    long inter = 0, uni = 0;
    for (int y = 0; y < mo.height; ++y)
      for (int x = 0; x < mo.width; ++x) {
        const bool a = img.at<uint8_t>(y, x) > thr;
        const bool b = r.label_at(x, y) != 0;
        inter += a && b;
        uni += a || b;
      }
    iou_sum += static_cast<double>(inter) / static_cast<double>(uni);
    ++n;
  }
  EXPECT_GT(iou_sum / n, 0.95);
}
