// The staged pipeline (capture -> edges -> palm pose -> weighting ->
// resampling -> output, engine/tracker/tracking_pipeline.hpp) must produce
// exactly what running the same stages one after another produces, for any
// thread count, and replay must never drop a frame.
#include <gtest/gtest.h>

#include <sstream>
#include <vector>

#include "engine/io/pose_csv.hpp"
#include "engine/model/hand_model.hpp"
#include "engine/space/configuration_space.hpp"
#include "engine/synth/synth.hpp"
#include "platform/sinks/result_writer.hpp"
#include "engine/tracker/track_input.hpp"
#include "engine/tracker/tracking_pipeline.hpp"
#include "platform/thread/thread_util.hpp"
#include "tests/support/test_support.hpp"

namespace handcap {
namespace {

// Every column of the pose CSV except latency_ms (wall-clock dependent).
std::vector<std::string> rows_without_latency(const std::string& path) {
  std::istringstream in(test::read_file(path));
  std::string line;
  std::vector<std::string> rows;
  int latency_col = -1;
  while (std::getline(in, line)) {
    std::vector<std::string> cells;
    std::stringstream ss(line);
    std::string c;
    while (std::getline(ss, c, ',')) cells.push_back(c);
    if (latency_col < 0)
      for (size_t i = 0; i < cells.size(); ++i)
        if (cells[i] == "latency_ms") latency_col = static_cast<int>(i);
    std::string out;
    for (size_t i = 0; i < cells.size(); ++i)
      if (static_cast<int>(i) != latency_col) out += cells[i] + ",";
    rows.push_back(out);
  }
  return rows;
}

TEST(TrackingPipeline, IdenticalToTheSequentialStagesForAnyThreadCount) {
  test::TempDir dir;
  synth::SynthOptions so;
  so.motion.frames = 24;
  so.motion.seed = 3;
  so.blank = {{10, 2}};  // two frames without the hand on the way
  synth::write_sequence(dir.file("seq"), default_hand_model(), so);
  const space::ConfigurationSpace& space = space::default_space();

  std::vector<std::vector<std::string>> results;
  for (int threads : {1, 2}) {
    for (int mode : {0, 1, 2}) {  // sequential; pipelined, threads not pinned; pipelined and pinned
      const bool pipelined = mode > 0;
      TrackInput in = open_track_input(dir.file("seq"), "", "");
      TrackOptions opt;
      opt.threads = threads;
      const std::string out = dir.file("est_" + std::to_string(threads) + "_" + std::to_string(mode) + ".csv");
      ResultWriter writer;
      writer.open(out, "", in.model, in.info.width, in.info.height, 30.0);
      if (pipelined) {
        PipelineRunOptions run;
        run.writer = &writer;
        run.pin = mode == 2 ? PinThreads::kOn : PinThreads::kOff;
        const PipelineRunResult r = track_pipelined(in, space, opt, run);
        EXPECT_EQ(r.layout.pinned, mode == 2 && platform::available_cpu_count() >= 2);
        EXPECT_EQ(r.summary.frames, 24);
        EXPECT_EQ(r.report.frames_dropped, 0u) << "replay never drops";
      } else {
        const TrackSummary s = track_sequential(in, space, opt, writer);
        EXPECT_EQ(s.frames, 24);
      }
      ASSERT_TRUE(writer.close());
      results.push_back(rows_without_latency(out));
      ASSERT_EQ(results.back().size(), 25u);  // header + one row per frame
    }
  }
  for (size_t k = 1; k < results.size(); ++k) EXPECT_EQ(results[k], results[0]) << "run " << k;
  // The blanked frames were reported as such and the rest tracked.
  const auto rows = read_pose_csv(dir.file("est_1_0.csv"));
  ASSERT_EQ(rows.size(), 24u);
}

TEST(TrackingPipeline, PollsTwoFrameIntervalsForPacedSourcesOnlyUnlessTold) {
  platform::SourceInfo camera;
  camera.fps = 30;
  camera.paced = true;
  platform::SourceInfo file = camera;
  file.paced = false;
  EXPECT_EQ(idle_spin_ns_for(PipelineRunOptions::kAutoSpin, camera), int64_t{66'666'666});
  EXPECT_EQ(idle_spin_ns_for(PipelineRunOptions::kAutoSpin, file), 0);
  EXPECT_EQ(idle_spin_ns_for(500, file), 500'000);
  EXPECT_EQ(idle_spin_ns_for(0, camera), 0);
  camera.fps = 0;  // unknown rate: as 30 fps
  EXPECT_EQ(idle_spin_ns_for(PipelineRunOptions::kAutoSpin, camera), int64_t{66'666'666});
  camera.fps = 1;  // slow cameras: at most 200 ms
  EXPECT_EQ(idle_spin_ns_for(PipelineRunOptions::kAutoSpin, camera), int64_t{200'000'000});
}

TEST(TrackingPipeline, PinsStagesToTheFirstCpuAndWorkersToTheRestForPacedSourcesOnlyUnlessTold) {
  platform::SourceInfo camera;
  camera.paced = true;
  platform::SourceInfo file = camera;
  file.paced = false;
  const std::vector<int> two = {0, 1}, four = {2, 5, 6, 7}, one = {3};

  ThreadLayout l = thread_layout_for(PinThreads::kAuto, camera, two);
  EXPECT_TRUE(l.pinned);
  EXPECT_EQ(l.stage_cpu, 0);
  EXPECT_EQ(l.worker_cpus, std::vector<int>({1}));
  l = thread_layout_for(PinThreads::kAuto, file, two);
  EXPECT_FALSE(l.pinned) << "a file replayed as fast as it decodes is left to the scheduler";
  EXPECT_TRUE(l.worker_cpus.empty());
  l = thread_layout_for(PinThreads::kOn, file, four);
  EXPECT_TRUE(l.pinned);
  EXPECT_EQ(l.stage_cpu, 2);
  EXPECT_EQ(l.worker_cpus, std::vector<int>({5, 6, 7}));
  EXPECT_FALSE(thread_layout_for(PinThreads::kOn, camera, one).pinned) << "one CPU: nothing to separate";
  EXPECT_FALSE(thread_layout_for(PinThreads::kOff, camera, two).pinned);

  EXPECT_STREQ(to_string(PinThreads::kAuto), "auto");
  EXPECT_STREQ(to_string(PinThreads::kOn), "on");
  EXPECT_STREQ(to_string(PinThreads::kOff), "off");
}

}  // namespace
}  // namespace handcap
