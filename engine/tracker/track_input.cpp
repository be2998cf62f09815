#include "engine/tracker/track_input.hpp"

#include <filesystem>
#include <optional>

#include <fmt/format.h>

#include "engine/io/hand_json.hpp"
#include "platform/errors.hpp"
#include "platform/sources/image_list_source.hpp"

namespace handcap {

namespace fs = std::filesystem;

namespace {
bool is_sequence_folder(const std::string& input) {
  std::error_code ec;
  const fs::path p(input);
  if (fs::is_directory(p, ec)) return fs::exists(p / "sequence.json", ec);
  return p.filename() == "sequence.json" && fs::is_regular_file(p, ec);
}
}  // namespace

void check_frame_sides(const std::string& what, int width, int height) {
  if (width < kMinFrameSide || height < kMinFrameSide || width > kMaxFrameSide || height > kMaxFrameSide)
    throw InputError(fmt::format("{}: frames of {}x{}; the tracker needs {} to {} px a side", what, width, height,
                                 kMinFrameSide, kMaxFrameSide));
}

TrackInput open_track_input(const std::string& input, const std::string& hand_path, const std::string& init_path,
                            const platform::SourceOptions& options, bool colour_without_init) {
  TrackInput in;
  std::string seq_hand, seq_init;
  // The source is opened once the initial state is known (its layout may depend on it).
  std::optional<platform::FramePattern> frames;
  std::string frames_name, source_spec;
  double fps = 0;
  if (is_sequence_folder(input)) {
    SequenceSpec spec = read_sequence_json(input);
    in.sequence_path = fs::is_directory(input) ? (fs::path(input) / "sequence.json").string() : input;
    if (!spec.frames_pattern.empty()) {
      // Paths are made frame by frame (count may be up to kMaxSequenceFrames).
      // path_of() appends the pattern verbatim to the folder (or takes it
      // alone when absolute): what precedes it is a literal prefix, which may
      // hold a '%' the pattern must not see.
      const std::string full = spec.path_of(spec.frames_pattern);
      frames.emplace();
      frames->pattern = spec.frames_pattern;
      frames->count = spec.count;
      if (full.size() >= frames->pattern.size() &&
          full.compare(full.size() - frames->pattern.size(), frames->pattern.size(), frames->pattern) == 0)
        frames->prefix = full.substr(0, full.size() - frames->pattern.size());
      else
        throw InputError(full + ": cannot split the frame pattern from its folder");
      frames_name = full;
      fps = options.fps > 0 ? options.fps : spec.fps;  // a replay paced at another rate
    } else {
      source_spec = "file:" + spec.path_of(spec.video);
    }
    seq_hand = spec.path_of(spec.hand);
    seq_init = spec.path_of(spec.init);
    if (!spec.truth.empty()) in.truth_path = spec.path_of(spec.truth);
    in.sequence = std::move(spec);
  } else {
    std::error_code ec;
    if (fs::is_directory(input, ec))
      throw InputError(input + ": not a sequence folder (no sequence.json); use dir:" + input +
                       " for a folder of images");
    source_spec = input;
  }
  const std::string hand = hand_path.empty() ? seq_hand : hand_path;
  in.model = hand.empty() ? default_hand_model() : read_hand_json(hand);
  in.hand_path = hand;
  const std::string init = init_path.empty() ? seq_init : init_path;
  if (init != "auto") in.init_path = init;
  if (!init.empty() && init != "auto") {
    const auto rows = read_pose_csv(init);
    if (rows.empty()) throw InputError(init + ": no rows (the initial hand state is needed)");
    in.init = rows.front();
  }
  platform::SourceOptions source_options = options;
  if (colour_without_init && !in.init) source_options.layout = platform::FrameLayout::kRgb8;
  in.source = frames ? platform::ImageListSource::numbered(std::move(*frames), fps, source_options, frames_name)
                     : platform::open_source(source_spec, source_options);
  in.info = in.source->configure();
  const std::string what = in.sequence ? input : in.info.description;
  check_frame_sides(what, in.info.width, in.info.height);
  if (in.init) check_pose_in_view(*in.init, in.model, in.info.width, in.info.height, init);
  return in;
}

}  // namespace handcap
