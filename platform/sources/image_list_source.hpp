// Frames from image files: an explicit list of paths (the engine builds it from
// sequence.json), or the "dir:" spec expanded by expand_frame_spec().
#pragma once

#include <memory>
#include <optional>
#include <string>
#include <vector>

#include "platform/clock/monotonic_clock.hpp"
#include "platform/sources/frame_pattern.hpp"
#include "platform/sources/frame_source.hpp"
#include "platform/sources/image_decoder.hpp"

namespace handcap::platform {

// Frames `prefix + pattern % i` for i = 0 .. count-1 (sequence.json's
// "frames" and "count"), each path made when its frame is read: a sequence of
// 10 million frames costs no more memory than one of ten. `pattern` must pass
// frame_pattern_error(); `prefix` is literal (it may hold '%').
struct FramePattern {
  std::string prefix;
  std::string pattern;
  long long count = 0;
};

class ImageListSource final : public FrameSource {
 public:
  // `fps` is the sequence's rate (reported, and used for pacing when
  // options.paced). `description` names the stream in errors (default: the
  // first path). A path that is missing or bad at read time is a kBadFrame.
  ImageListSource(std::vector<std::string> paths, double fps, SourceOptions options = {},
                  std::string description = {});
  // The same over a numbered pattern, without listing the paths (a factory:
  // a constructor would make `{"a.png", "b.png"}` ambiguous).
  static std::unique_ptr<ImageListSource> numbered(FramePattern frames, double fps, SourceOptions options = {},
                                                   std::string description = {});

  // Learns the size from options.width/height or else from the first frame whose
  // header reads; throws InputError naming the list when no frame can be read
  // among the first kProbeLimit.
  SourceInfo configure() override;
  void start() override;
  FrameStatus read(uint8_t* dst, FrameMeta& meta) noexcept override;
  void stop() noexcept override {}
  bool reads_file(const std::string& path) const override;
  std::string early_end() const override;

  static constexpr int kProbeLimit = 32;

 private:
  ImageListSource(double fps, SourceOptions options, std::string description);
  long long frame_count() const noexcept;
  // Path of frame i: the listed one, or formatted into path_ (reused; its
  // capacity is reserved in configure(), so reading allocates no path).
  const char* path_at(long long i) noexcept;

  std::vector<std::string> paths_;
  std::optional<FramePattern> pattern_;
  std::string path_;
  double fps_;
  SourceOptions options_;
  std::string description_;
  GreyFrameDecoder decoder_;
  FramePacer pacer_;
  size_t next_ = 0;
  bool configured_ = false;
  long long missing_run_ = 0;    // consecutive missing files before next_
  long long ended_early_at_ = -1;  // first of the missing run that ended the stream
};

// Paths of a "dir:" spec (without the prefix):
//  - a printf pattern with one integer conversion (frames/%06d.png): indices
//    0, 1, 2, ... until the first missing file (starting at 1 when 0 is missing,
//    as ffmpeg numbers its output);
//  - a glob (frames/*.png): the matches in byte order;
//  - a folder: its PNG/JPEG/PGM/PPM/PNM/BMP files in byte order.
// Throws InputError ("dir:frames/%06d.png: no file matches").
std::vector<std::string> expand_frame_spec(const std::string& pattern);

inline constexpr long long kMaxListedFrames = 10'000'000;

}  // namespace handcap::platform
