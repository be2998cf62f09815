// Where tracked frames go (the program's ResultSink,
// engine/tracker/result_sink.hpp): the pose CSV (file or stdout, with
// keypoints, score and status columns), optionally an overlay video (the model
// drawn over the frame, written through the video plug-in, platform/video),
// a live JSON line per frame over UDP (udp_sink.hpp, `handcap track --udp`)
// and one MQTT message per frame to a broker (mqtt_sink.hpp, `--mqtt`). Every
// output sees the same rows in the same order, whichever path (sequential or
// pipelined) produced them.
#pragma once

#include <memory>
#include <string>

#include <opencv2/core/mat.hpp>

#include "engine/io/pose_csv.hpp"
#include "engine/tracker/hand_tracker.hpp"
#include "engine/tracker/result_sink.hpp"
#include "kernels/image/grey_image.hpp"
#include "platform/files/output_file.hpp"
#include "platform/sinks/json_line.hpp"
#include "platform/sinks/mqtt_sink.hpp"
#include "platform/sinks/udp_sink.hpp"
#include "platform/video/video_plugin_api.hpp"

namespace handcap {

class ResultWriter final : public ResultSink {
 public:
  // How long close() waits for the broker to take the messages still queued.
  static constexpr int kMqttDrainMs = 2000;

  ResultWriter();
  ~ResultWriter() override;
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
  // OutputError. The object is format_result_json()'s (result_json.hpp). A
  // datagram the kernel does not take is dropped and counted (udp_stats()),
  // never an output failure: a live consumer that goes away must not stop the
  // capture.
  void add_udp(const std::string& target);
  // Also publishes every row's JSON object as one MQTT message to
  // "HOST[:PORT]/TOPIC" (mqtt_sink.hpp). After open(); throws OutputError for
  // a bad target or a host that does not resolve. Messages the broker does
  // not get are counted (mqtt_stats()), never an output failure.
  void add_mqtt(const std::string& target, const platform::MqttOptions& options = {});
  // Writes one frame's row (and overlay frame). Returns false once an output
  // failed (disk full, closed pipe); the failure is sticky. No allocation for
  // the CSV and UDP paths (libmosquitto allocates each queued MQTT message).
  bool write(const FrameResult& result, const kernels::GreyView* image, double latency_ms) noexcept override;
  bool flush() noexcept override { return csv_.flush() && ok_; }
  // Finishes every output and, when all were written whole (the overlay is
  // read back to check that it opens), renames them onto their targets
  // (the MQTT queue gets kMqttDrainMs to empty);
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
  bool has_mqtt() const noexcept { return mqtt_.is_open(); }
  platform::MqttSinkStats mqtt_stats() const noexcept { return mqtt_.stats(); }
  const std::string& mqtt_peer() const noexcept { return mqtt_.peer(); }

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
  platform::MqttSink mqtt_;
  platform::JsonLine line_{8192};  // one frame's JSON, formatted in place (about 1.6 kB)
  bool ok_ = true;
};

}  // namespace handcap
