// Evaluation pictures: Figure 4 style time plots (estimate solid, truth
// dashed) and Figure 3 style overlays, written as PNG with OpenCV drawing.
#pragma once

#include <string>
#include <vector>

#include "engine/io/pose_csv.hpp"
#include "engine/io/sequence_json.hpp"
#include "engine/model/hand_model.hpp"

namespace handcap {

// One PNG per quantity plus figure4.png with all six panels:
// x translation, rotation, index PIP, middle MCP flexion, ring PIP, ring MCP abduction.
// Returns the files written. Throws OutputError.
std::vector<std::string> write_figure4(const std::string& dir, const std::vector<PoseRecord>& truth,
                                       const std::vector<PoseRecord>& estimate);

// figure3_frameNNNNNN.png for `count` frames spread over the sequence: the
// frame (a) beside the frame with the estimated model drawn over it (b).
std::vector<std::string> write_figure3(const std::string& dir, const SequenceSpec& sequence, const HandModel& model,
                                       const std::vector<PoseRecord>& estimate, int count = 4);

}  // namespace handcap
