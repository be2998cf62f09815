// HandLikelihood::evaluate_finger() (one finger moving over a rest of the
// hand rasterised once, used by the refinement) must equal the full
// evaluate() restricted to that finger, term for term, for any posture of the
// finger: same painter's order, same pixels, same visible sample points.
#include <gtest/gtest.h>

#include <random>

#include "engine/filter/hand_likelihood.hpp"
#include "engine/model/kinematics.hpp"
#include "engine/synth/synth.hpp"
#include "kernels/edges/edge_extractor.hpp"

namespace handcap {
namespace {

TEST(HandLikelihoodPerFinger, EqualsTheFullEvaluationOfThatFinger) {
  const HandModel m = default_hand_model();
  synth::MotionOptions mo;
  mo.frames = 60;
  const auto truth = synth::make_motion(m, mo);
  synth::FrameRenderer renderer(m, 640, 480, synth::RenderOptions{});
  kernels::EdgeParams ep;
  ep.distance_transform = false;
  kernels::EdgeExtractor extractor;
  extractor.configure(640, 480, ep);
  kernels::EdgeMaps maps;
  extractor.prepare(maps);
  std::mt19937 rng(5);
  int compared = 0, differing_from_rest = 0;
  for (int frame : {10, 40}) {
    const cv::Mat image = renderer.render(truth[frame], 3);
    extractor.process({image.data, 640, 480, 640}, maps);
    HandLikelihood like;
    like.configure(m, 640, 480, LikelihoodParams{}, 2);  // slot 0 per-finger, slot 1 full
    like.prepare_frame(maps);
    const Pose& pose = truth[frame].pose;
    for (int f = 0; f < kFingers; ++f) {
      const JointAngles base = truth[frame].joints;
      like.begin_finger(pose, base, f, 0);
      const auto& lim = m.fingers[f].limits;
      for (int trial = 0; trial < 40; ++trial) {
        JointAngles j = base;
        for (int s = 0; s < kJointsPerFinger; ++s) {
          std::uniform_real_distribution<double> u(lim[s].lo, lim[s].hi);
          j[joint_index(f, s)] = trial == 0 ? base[joint_index(f, s)] : u(rng);
        }
        const LikelihoodTerms part = like.evaluate_finger(pose, j, 0);
        const LikelihoodTerms full = like.evaluate(pose, j, 1, 1u << f);
        ASSERT_EQ(part.model_area, full.model_area) << "finger " << f << " trial " << trial;
        ASSERT_EQ(part.overlap_area, full.overlap_area) << "finger " << f << " trial " << trial;
        ASSERT_EQ(part.visible_points, full.visible_points) << "finger " << f << " trial " << trial;
        ASSERT_DOUBLE_EQ(part.edge, full.edge) << "finger " << f << " trial " << trial;
        ASSERT_DOUBLE_EQ(part.total, full.total) << "finger " << f << " trial " << trial;
        ++compared;
        const LikelihoodTerms at_rest = like.evaluate(pose, base, 1, 1u << f);
        differing_from_rest += at_rest.total != full.total;
      }
    }
  }
  EXPECT_EQ(compared, 2 * kFingers * 40);
  EXPECT_GT(differing_from_rest, compared / 2);  // the finger really moved
}

}  // namespace
}  // namespace handcap
