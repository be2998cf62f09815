// Accuracy figures of a tracked sequence against ground truth, computed as
// docs/formats.md section 5 prescribes: over all frames, the mean absolute
// error of tx, ty (px), in-plane rotation psi (deg, wrapped to +-180), the
// 3-D rotation angle between R and the truth (deg), each of the 20 joint
// angles (deg), and the mean 2-D distance of the 21 keypoints (px).
#pragma once

#include <array>
#include <string>
#include <vector>

#include "engine/io/pose_csv.hpp"
#include "engine/model/hand_model.hpp"

namespace handcap {

struct AccuracyReport {
  int frames = 0;           // truth frames evaluated
  int missing = 0;          // truth frames without an estimate row (counted with the last estimate)
  int not_ok = 0;           // estimate rows whose status is not "ok" (still counted)
  double tx = 0, ty = 0, psi = 0, rotation3d = 0, keypoints = 0;
  std::array<double, kJoints> joints{};
  double joints_mean = 0;
  double max_keypoints = 0;  // worst frame's mean keypoint error

  // The paper's six figures (section 6.1) and its values.
  struct Figure {
    const char* name;
    double value;
    double paper;
  };
  std::array<Figure, 6> paper_six() const;
};

// Rows are matched by frame index. Throws InputError when there is no truth.
AccuracyReport evaluate_accuracy(const HandModel& model, const std::vector<PoseRecord>& truth,
                                 const std::vector<PoseRecord>& estimate);

std::string accuracy_table(const AccuracyReport& r);  // human-readable, for stdout
std::string accuracy_json(const AccuracyReport& r);   // one JSON object

}  // namespace handcap
