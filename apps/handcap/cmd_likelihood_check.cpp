// handcap likelihood-check: can the likelihood (eq. 8) tell the truth from
// an estimate (docs/sampler.md)? For every frame of a synthetic sequence,
// at the TRUE global pose, each finger's likelihood terms
// (HandLikelihood::evaluate with that finger's mask, the rest of the hand
// at the truth) with the finger at its true joints against the finger at
// the estimate's joints. Per finger, over the frames where the estimate is
// more than --min-error deg off the truth (mean over the finger's joints):
// how often the truth scores higher (the sampler's fault: a search
// failure) or lower (the likelihood's: an ambiguity the image does not
// resolve), and the median difference in nats.
#include <algorithm>
#include <array>
#include <cmath>
#include <cstdio>
#include <string>
#include <vector>

#include <fmt/format.h>
#include <nlohmann/json.hpp>

#include "apps/handcap/command.hpp"
#include "engine/filter/hand_likelihood.hpp"
#include "engine/io/hand_json.hpp"
#include "engine/io/pose_csv.hpp"
#include "engine/io/sequence_json.hpp"
#include "engine/tracker/track_loop.hpp"
#include "kernels/edges/edge_extractor.hpp"
#include "platform/errors.hpp"
#include "platform/image/image_files.hpp"

namespace handcap::app {
namespace {

struct LikelihoodCheckArgs {
  std::string sequence, estimate;
  double min_error = 5.0;
  bool json = false;
};

int run_likelihood_check(const LikelihoodCheckArgs& a) {
  const SequenceSpec spec = read_sequence_json(a.sequence);
  if (spec.truth.empty()) throw InputError(a.sequence + ": the sequence has no ground truth");
  const HandModel model = read_hand_json(spec.path_of(spec.hand));
  const auto truth = read_pose_csv(spec.path_of(spec.truth));
  const auto est = read_pose_csv(a.estimate);
  if (truth.empty()) throw InputError(a.sequence + ": empty ground truth");
  const cv::Mat first = platform::image::read_grey_image_file(spec.frame_path(0));
  const int width = first.cols, height = first.rows;
  const TrackOptions defaults;  // the tracker's default likelihood and edge stage
  HandLikelihood like;
  like.configure(model, width, height, defaults.params.likelihood, 1);
  kernels::EdgeExtractor extractor;
  extractor.configure(width, height, edge_params_for(defaults));
  kernels::EdgeMaps maps;
  extractor.prepare(maps);
  struct FingerStat {
    int off = 0, truth_higher = 0;
    std::vector<double> margin;  // L(truth) - L(estimate), nats
  };
  std::array<FingerStat, kFingers> stats{};
  const size_t n = std::min(truth.size(), est.size());
  for (size_t f = 0; f < n; ++f) {
    const cv::Mat grey = platform::image::read_grey_image_file(spec.frame_path(static_cast<int>(truth[f].frame)));
    if (grey.cols != width || grey.rows != height ||
        extractor.process({grey.data, width, height, static_cast<std::ptrdiff_t>(grey.step)}, maps) !=
        kernels::EdgeStatus::kOk)
      continue;
    like.prepare_frame(maps);
    const Pose& pose = truth[f].pose;
    for (int finger = 0; finger < kFingers; ++finger) {
      double err = 0.0;
      JointAngles mixed = truth[f].joints;
      for (int k = 0; k < kJointsPerFinger; ++k) {
        const int j = joint_index(finger, k);
        err += std::fabs(truth[f].joints[j] - est[f].joints[j]) / kJointsPerFinger;
        mixed[j] = est[f].joints[j];
      }
      if (err <= a.min_error) continue;
      const uint32_t mask = 1u << finger;
      const double lt = like.evaluate(pose, truth[f].joints, 0, mask).total;
      const double le = like.evaluate(pose, clamp_to_limits(model, mixed), 0, mask).total;
      FingerStat& st = stats[static_cast<size_t>(finger)];
      ++st.off;
      if (lt > le) ++st.truth_higher;
      st.margin.push_back(lt - le);
    }
  }
  static constexpr std::array<const char*, kFingers> kNames = {"thumb", "index", "middle", "ring", "little"};
  nlohmann::ordered_json j;
  j["frames"] = n;
  j["min_error_deg"] = a.min_error;
  for (int finger = 0; finger < kFingers; ++finger) {
    FingerStat& st = stats[static_cast<size_t>(finger)];
    std::sort(st.margin.begin(), st.margin.end());
    const double median = st.margin.empty() ? 0.0 : st.margin[st.margin.size() / 2];
    j[kNames[static_cast<size_t>(finger)]] = {{"frames_off", st.off},
                                              {"truth_scores_higher", st.truth_higher},
                                              {"median_margin_nats", median}};
  }
  if (a.json) {
    std::printf("%s\n", j.dump(2).c_str());
    return 0;
  }
  std::printf("%zu frames; per finger, frames whose estimate is > %.1f deg off: how many, in how many the truth "
              "scores higher, median L(truth) - L(estimate) in nats\n",
              n, a.min_error);
  for (const char* name : kNames) {
    const auto& e = j[name];
    std::printf("%-7s %4d off, truth higher in %4d, median margin %8.2f\n", name, e["frames_off"].get<int>(),
                e["truth_scores_higher"].get<int>(), e["median_margin_nats"].get<double>());
  }
  return 0;
}

const RegisterCommand reg(
    "likelihood-check", "Per finger: does the likelihood score the true articulation above an estimate's?",
    [](CLI::App& sub) -> RunFn {
      auto a = std::make_shared<LikelihoodCheckArgs>();
      sub.add_option("SEQ_DIR", a->sequence, "Synthetic sequence folder (frames, hand.json, truth.csv)")->required();
      sub.add_option("EST", a->estimate, "Pose CSV of an estimate of the same frames")->required();
      sub.add_option("--min-error", a->min_error, "Only fingers off by more than this (deg, mean over its joints)")
          ->capture_default_str();
      sub.add_flag("--json", a->json, "Print JSON instead of the table");
      return [a] { return run_likelihood_check(*a); };
    },
    93);

}  // namespace
}  // namespace handcap::app
