#include "engine/synth/postures.hpp"

namespace handcap::synth {

namespace {

// Per finger: flex1, abd, flex2, flex3. DIP follows PIP at about 2/3
// (the anatomical coupling the paper uses before PCA).
struct F {
  double mcp, abd, pip, dip;
};

JointAngles make(F thumb, F index, F middle, F ring, F little) {
  JointAngles j{};
  const F all[5] = {thumb, index, middle, ring, little};
  for (int f = 0; f < kFingers; ++f) {
    j[joint_index(f, kFlex1)] = all[f].mcp;
    j[joint_index(f, kAbd)] = all[f].abd;
    j[joint_index(f, kFlex2)] = all[f].pip;
    j[joint_index(f, kFlex3)] = all[f].dip;
  }
  return j;
}

constexpr F kOpen[5] = {{5, 10, 5, 5}, {3, 5, 4, 3}, {3, 0, 4, 3}, {3, -4, 4, 3}, {3, -8, 4, 3}};
constexpr F kCurled[5] = {{35, 0, 40, 35}, {80, 0, 95, 63}, {82, 0, 98, 65}, {80, 0, 96, 64}, {78, 0, 92, 61}};
constexpr F kSpread[5] = {{5, 35, 5, 5}, {3, 15, 4, 3}, {3, 0, 4, 3}, {3, -10, 4, 3}, {3, -20, 4, 3}};

}  // namespace

const std::vector<NamedPosture>& natural_postures() {
  static const std::vector<NamedPosture> postures = {
      {"open", make(kOpen[0], kOpen[1], kOpen[2], kOpen[3], kOpen[4])},
      {"fist", make(kCurled[0], kCurled[1], kCurled[2], kCurled[3], kCurled[4])},
      {"point", make(kCurled[0], kOpen[1], kCurled[2], kCurled[3], kCurled[4])},
      {"victory", make(kCurled[0], {3, 12, 4, 3}, {3, -8, 4, 3}, kCurled[3], kCurled[4])},
      {"spread", make(kSpread[0], kSpread[1], kSpread[2], kSpread[3], kSpread[4])},
      {"three", make(kCurled[0], kOpen[1], kOpen[2], kOpen[3], kCurled[4])},
      {"four", make(kCurled[0], kOpen[1], kOpen[2], kOpen[3], kOpen[4])},
      {"thumbs_up", make({0, 30, 0, 0}, kCurled[1], kCurled[2], kCurled[3], kCurled[4])},
      {"pinch", make({30, 10, 25, 20}, {45, 5, 50, 33}, kOpen[2], kOpen[3], kOpen[4])},
      {"grasp", make({25, 15, 20, 15}, {40, 3, 50, 33}, {42, 0, 52, 35}, {40, -3, 50, 33}, {38, -6, 48, 32})},
      {"hook", make(kOpen[0], {0, 3, 90, 60}, {0, 0, 92, 61}, {0, -3, 90, 60}, {0, -6, 88, 58})},
      {"call", make({0, 35, 0, 0}, kCurled[1], kCurled[2], kCurled[3], {3, -15, 4, 3})},
  };
  return postures;
}

const JointAngles& open_posture() { return natural_postures().front().joints; }

}  // namespace handcap::synth
