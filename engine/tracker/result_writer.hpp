// Where tracked frames go: the pose CSV (file or stdout, with keypoints, score
// and status columns), optionally an overlay video (the model drawn over the
// frame, written through the video plug-in, platform/video) and a live JSON
// line per frame over UDP (platform/net, `handcap track --udp`). Every output
// sees the same rows in the same order, whichever path (sequential or
// pipelined) produced them.
#pragma once

#include <memory>
#include <string>

#include <opencv2/core/mat.hpp>

#include "engine/io/pose_csv.hpp"
#include "engine/tracker/hand_tracker.hpp"
#include "kernels/image/grey_image.hpp"
#include "platform/files/output_file.hpp"
#include "platform/net/udp_sink.hpp"
#include "platform/video/video_plugin_api.hpp"

namespace handcap {

class ResultWriter {
 public:
  ResultWriter();
  ~ResultWriter();
  // Opens the outputs (throws OutputError; DeviceError when an overlay is
  // asked for and the video plug-in is missing). `overlay` empty: no video.
  // File outputs are written under temporary names and renamed onto their
  // targets by close() (platform::OutputFile); `csv_mode` kInPlace writes the
  // CSV itself, row by row, for a program that follows it. The CSV on
  // stdout ("-") is flushed row by row.
  void open(const std::string& csv_path, const std::string& overlay_path, const HandModel& model, int width,
            int height, double fps, platform::OutputFile::Mode csv_mode = platform::OutputFile::Mode::kReplace);
  // Also sends every row as one JSON line (one datagram) to `target`
  // ("HOST:PORT", "[V6]:PORT" or "PORT" for loopback). After open(); throws
  // OutputError. The object mirrors the CSV row: frame, status, pose {tx, ty,
  // s, qw, qx, qy, qz}, joints {column: degrees}, keypoints [[u, v] x 21],
  // score, latency_ms. A datagram the kernel does not take is dropped and
  // counted (udp_stats()), never an output failure: a live consumer that goes
  // away must not stop the capture.
  void add_udp(const std::string& target);
  // Writes one frame's row (and overlay frame). Returns false once an output
  // failed (disk full, closed pipe); the failure is sticky. No allocation for
  // the CSV and UDP paths.
  bool write(const FrameResult& result, const kernels::GreyView* image, double latency_ms) noexcept;
  // The JSON line of one row, as add_udp() sends it (exposed for tests).
  std::string_view format_json(const FrameResult& result, double latency_ms) noexcept;
  bool flush() noexcept { return csv_.flush() && ok_; }
  // Finishes every output and, when all were written whole (the overlay is
  // read back to check that it opens), renames them onto their targets;
  // otherwise removes them, leaving the old targets whole. False on failure.
  bool close() noexcept;
  // Removes the outputs unfinished (the destructor's path when close() was
  // not called: a run that ended by an exception).
  void abandon() noexcept;
  const std::string& csv_path() const noexcept { return csv_.path(); }
  // One line naming the output that failed and why ("est.csv: write failed: No
  // space left on device"), for the app boundary.
  std::string error_message() const;
  bool has_udp() const noexcept { return udp_.is_open(); }
  const platform::UdpSinkStats& udp_stats() const noexcept { return udp_.stats(); }
  const std::string& udp_peer() const noexcept { return udp_.peer(); }

 private:
  bool close_outputs() noexcept;

  PoseCsvWriter csv_;
  platform::OutputFile csv_file_, overlay_file_;
  long long overlay_frames_ = 0;
  PoseRecord record_;
  std::unique_ptr<platform::video::VideoWriter> video_;  // created by the plug-in, owned here
  cv::Mat overlay_bgr_;  // the frame drawn for the overlay, sized in open()
  HandModel model_;
  std::string overlay_path_;
  bool overlay_failed_ = false;
  bool rename_failed_ = false;
  int rename_errno_ = 0;
  std::string rename_target_;
  platform::UdpSink udp_;
  platform::JsonLine line_{8192};  // one frame's JSON, formatted in place (about 1.6 kB)
  bool ok_ = true;
};

}  // namespace handcap
