// Where tracked frames go: the pose CSV (file or stdout, with keypoints, score
// and status columns), optionally an overlay video (the model drawn over the
// frame, written through the video plug-in, platform/video). Network sinks
// (platform/net) are added by the caller.
#pragma once

#include <memory>
#include <string>

#include <opencv2/core/mat.hpp>

#include "engine/io/pose_csv.hpp"
#include "engine/tracker/hand_tracker.hpp"
#include "kernels/image/grey_image.hpp"
#include "platform/video/video_plugin_api.hpp"

namespace handcap {

class ResultWriter {
 public:
  ResultWriter();
  ~ResultWriter();
  // Opens the outputs (throws OutputError; DeviceError when an overlay is
  // asked for and the video plug-in is missing). `overlay` empty: no video.
  void open(const std::string& csv_path, const std::string& overlay_path, const HandModel& model, int width,
            int height, double fps);
  // Writes one frame's row (and overlay frame). Returns false once an output
  // failed (disk full, closed pipe); the failure is sticky. No allocation for
  // the CSV path.
  bool write(const FrameResult& result, const kernels::GreyView* image, double latency_ms) noexcept;
  bool flush() noexcept { return csv_.flush() && ok_; }
  bool close() noexcept;
  const std::string& csv_path() const noexcept { return csv_.path(); }

 private:
  PoseCsvWriter csv_;
  PoseRecord record_;
  std::unique_ptr<platform::video::VideoWriter> video_;  // created by the plug-in, owned here
  cv::Mat overlay_bgr_;  // the frame drawn for the overlay, sized in open()
  HandModel model_;
  bool ok_ = true;
};

}  // namespace handcap
