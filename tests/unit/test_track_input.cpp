// What `handcap track` opens (engine/tracker/track_input.hpp): a sequence
// folder's frames are made path by path as they are read, whatever the count.
#include <gtest/gtest.h>

#include <filesystem>

#include "engine/io/sequence_json.hpp"
#include "engine/model/hand_model.hpp"
#include "engine/synth/synth.hpp"
#include "engine/tracker/track_input.hpp"
#include "platform/sources/bad_frame_reasons.hpp"
#include "tests/support/test_support.hpp"
#include "tests/unit/test_platform_alloc.hpp"

namespace handcap {
namespace {

namespace fs = std::filesystem;

std::string make_sequence(const std::string& dir, int frames) {
  synth::SynthOptions so;
  so.motion.frames = frames;
  so.motion.width = 64;
  so.motion.height = 48;
  synth::write_sequence(dir, default_hand_model(), so);
  return dir;
}

TEST(TrackInput, HugeSequenceCountMakesFramePathsOnDemand) {
  // count may be up to kMaxSequenceFrames: listing every path up front took
  // about 1 GB and ten million allocations before the first frame.
  test::TempDir d;
  const std::string seq = make_sequence(d.file("seq"), 3);
  SequenceSpec spec = read_sequence_json(seq);
  spec.count = kMaxSequenceFrames;
  write_sequence_json(seq, spec);
  const bool counting = test::allocation_counting_works();
  test::begin_counting_allocations();
  TrackInput in = open_track_input(seq, "", "");
  const long long allocations = test::end_counting_allocations();
  if (counting) {
    EXPECT_LT(allocations, 100000) << "paths must not be listed up front";
  }
  EXPECT_EQ(in.info.frame_count, kMaxSequenceFrames);
  in.source->start();
  std::vector<uint8_t> frame(static_cast<size_t>(in.info.width) * in.info.height);
  platform::FrameMeta meta;
  for (int i = 0; i < 3; ++i) {
    ASSERT_EQ(in.source->read(frame.data(), meta), platform::FrameStatus::kOk) << i << ": " << meta.reason;
    EXPECT_EQ(meta.index, i);
  }
  EXPECT_EQ(in.source->read(frame.data(), meta), platform::FrameStatus::kBadFrame);
  EXPECT_STREQ(meta.reason, platform::reason::kMissingFile);
  EXPECT_EQ(meta.index, 3);
}

TEST(TrackInput, FramePatternsBehindAPercentInTheFolderName) {
  // The folder part is literal: only the pattern's own conversion is formatted.
  test::TempDir d;
  const std::string dir = d.file("100%d");
  fs::create_directories(dir);
  make_sequence(dir + "/seq", 2);
  TrackInput in = open_track_input(dir + "/seq", "", "");
  in.source->start();
  std::vector<uint8_t> frame(static_cast<size_t>(in.info.width) * in.info.height);
  platform::FrameMeta meta;
  EXPECT_EQ(in.source->read(frame.data(), meta), platform::FrameStatus::kOk) << meta.reason;
  EXPECT_EQ(in.source->read(frame.data(), meta), platform::FrameStatus::kOk) << meta.reason;
  EXPECT_EQ(in.source->read(frame.data(), meta), platform::FrameStatus::kEndOfStream);
}

}  // namespace
}  // namespace handcap
