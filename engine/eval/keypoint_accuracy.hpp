// Scores of 2-D keypoints against human labels (formats.md section 6): per
// keypoint and overall the mean distance (px) over the labelled points that
// were predicted; PCK@10 and PCK@20 px, the fraction of all labelled points
// predicted within 10 / 20 px (a distance equal to the threshold is within; a
// point not predicted is a miss); the counts of labelled points and of
// labelled frames not predicted. Predictions of points nobody labelled are
// not scored.
#pragma once

#include <array>
#include <string>
#include <vector>

#include "engine/io/keypoint_csv.hpp"
#include "engine/io/pose_csv.hpp"
#include "engine/model/hand_model.hpp"

namespace handcap {

struct KeypointCounts {
  int labelled = 0;    // labelled points
  int predicted = 0;   // of them, the ones with a prediction
  int within10 = 0;    // of them, predicted at most 10 px away
  int within20 = 0;    // ... at most 20 px away
  double sum_px = 0;   // sum of the distances of the predicted ones

  int missing() const { return labelled - predicted; }
  double mean_px() const;  // NaN when none was predicted
  double pck10() const;    // NaN when none was labelled
  double pck20() const;
};

struct KeypointScore {
  KeypointCounts all;
  std::array<KeypointCounts, kKeypoints> per_kp{};
  int frames_labelled = 0;  // frames with at least one labelled point
  int frames_missing = 0;   // of them, frames none of whose labelled points was predicted
};

// `labels` and `estimate` each sorted by (frame, kp), each pair once (as
// parse_keypoint_csv returns them).
KeypointScore score_keypoints(const std::vector<KeypointPoint>& labels, const std::vector<KeypointPoint>& estimate);

// The keypoints of a pose CSV's tracked rows: those with keypoint columns
// that hold numbers and, where the file has a status column, status "ok"
// (a held or default pose is not an observation). Sorted by (frame, kp).
std::vector<KeypointPoint> tracked_keypoints(const std::vector<PoseRecord>& rows);

// An estimate to score, read from `path`:
//   a file: a keypoint file (`frame,kp,u,v` header) or a pose CSV (its tracked rows);
//   a folder of stills' estimates: every file named by its image index,
//   `NNNNNN.csv` (digits only; other names are skipped), each a one-frame
//   estimate of either kind whose points are all frame 0, taken as frame NNNNNN.
// Throws FormatError (InputError) naming the file and the line.
std::vector<KeypointPoint> read_keypoint_estimate(const std::string& path);

// Name of keypoint k ("wrist", "thumb_cmc", ... "little_tip").
const char* keypoint_name(int k);

std::string keypoint_score_table(const KeypointScore& s);  // human-readable, for stdout
std::string keypoint_score_json(const KeypointScore& s);   // one JSON object (null where undefined)

}  // namespace handcap
