// The cardboard model fitted to one user's hand from learned keypoints seen
// in several frames, any posture (beyond the paper, which takes the model's
// dimensions as given; docs/calibration.md, "From keypoints").
//
// - Palm: the six keypoints of the palm plane (wrist, thumb base, finger
//   bases; keypoint_fit.hpp) are mapped back into the plane by the inverse of
//   each frame's affine fit (the factorization's B, section 3.1) and
//   averaged, frames weighted by how well B is conditioned (a palm seen
//   edge-on says little about its shape); twice, each round fitting B with
//   the shape of the round before. The palm outline follows the affine map
//   that takes the old palm points to the new ones. What an affine map
//   absorbs (overall size, shear) stays the start model's: one camera under
//   scaled orthography cannot see it.
// - Segment lengths: each segment's 3-D length from the keypoints lifted with
//   the pose and the network's depths, the median over the frames, bounded
//   to [0.6, 1.6] times the start model's.
// Widths, joint limits and the thumb's twist stay the start model's.
//
// Lifecycle: reset() with the start model, add() per frame (fixed capacity,
// no allocation), fit() once enough frames are in (allocates the result).
#pragma once

#include <array>

#include "engine/filter/keypoint_observation.hpp"
#include "engine/model/hand_model.hpp"

namespace handcap::calibration {

class KeypointCalibration {
 public:
  static constexpr int kCapacity = 32;

  void reset(const HandModel& start) {
    start_ = start;
    count_ = 0;
  }
  // Keeps the frame when its every keypoint is weighted at least
  // `min_weight` (false when full or refused).
  bool add(const KeypointObservation& kp, double min_weight = 0.9) noexcept;
  int frames() const noexcept { return count_; }
  // The fitted model; the start model when fewer than 3 frames were added.
  HandModel fit() const;

 private:
  HandModel start_;
  std::array<KeypointObservation, kCapacity> frames_{};
  int count_ = 0;
};

}  // namespace handcap::calibration
