// What `handcap track` reads: a sequence folder of the spec (sequence.json
// with frames, hand, init and maybe truth) or any platform source spec
// (dir:, file:, v4l2:, libcamera), with the hand model and initial state
// given separately or found automatically.
#pragma once

#include <memory>
#include <optional>
#include <string>
#include <vector>

#include "engine/io/pose_csv.hpp"
#include "engine/io/sequence_json.hpp"
#include "engine/model/hand_model.hpp"
#include "engine/tracker/keypoint_fit.hpp"
#include "platform/sources/frame_source.hpp"

namespace handcap {

struct TrackInput {
  std::unique_ptr<platform::FrameSource> source;
  platform::SourceInfo info;
  std::optional<SequenceSpec> sequence;  // when the input is a sequence folder
  HandModel model;
  std::optional<PoseRecord> init;        // empty: automatic initialisation
  std::string truth_path;                // sequence's ground truth, if any
  // The files read (empty: none): outputs must not overwrite them.
  std::string sequence_path, hand_path, init_path;
};

// Frame sides the tracker works on (its edge maps, rasters and search
// windows); frames outside [kMinFrameSide, kMaxFrameSide] are an input error.
inline constexpr int kMinFrameSide = 16;
inline constexpr int kMaxFrameSide = 8192;
// Throws InputError ("WHAT: frames of WxH; the tracker needs 16 to 8192 px a
// side") when a side is outside [kMinFrameSide, kMaxFrameSide].
void check_frame_sides(const std::string& what, int width, int height);

// `input`: a sequence folder (or its sequence.json) or a source spec.
// `hand_path` / `init_path` override the sequence's (empty: the sequence's, or
// the built-in model / automatic initialisation; "auto" forces automatic
// initialisation). Configures the source; checks the frame size (kMinFrameSide,
// kMaxFrameSide, options.max_frame_pixels) and the initial pose
// (check_pose_in_view, engine/io/pose_csv.hpp). `colour_without_init`: the
// source delivers RGB (FrameLayout::kRgb8) when no initial state is found,
// else options.layout. Throws InputError / DeviceError.
TrackInput open_track_input(const std::string& input, const std::string& hand_path, const std::string& init_path,
                            const platform::SourceOptions& options = {}, bool colour_without_init = false);

// The keypoint use an input gets when none is asked for (`--keypoints auto`,
// the public API's Source::tracker_settings()): the networks guide the tracker
// when its start is automatic (no initial state); the paper's manual start
// (an initial state given) runs the paper's tracker alone.
inline KeypointUse default_keypoint_use(const TrackInput& in) noexcept {
  return in.init ? KeypointUse::kOff : KeypointUse::kFull;
}

}  // namespace handcap
