// Natural hand postures for synthetic motion (paper section 6.1: "typical hand
// movements"). Angles in degrees for a right hand (abduction toward the thumb
// is positive); mirrored_joints() converts them for a left-hand model.
#pragma once

#include <string_view>
#include <vector>

#include "engine/model/hand_model.hpp"

namespace handcap::synth {

struct NamedPosture {
  std::string_view name;
  JointAngles joints;
};

// open, fist, point, victory, spread, three, four, thumbs_up, pinch, grasp, hook, call.
const std::vector<NamedPosture>& natural_postures();
const JointAngles& open_posture();

}  // namespace handcap::synth
