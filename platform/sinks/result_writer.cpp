#include "platform/sinks/result_writer.hpp"

#include <cmath>
#include <cstring>

#include <opencv2/imgproc.hpp>

#include "engine/eval/overlay.hpp"
#include "platform/errors.hpp"
#include "platform/sinks/result_json.hpp"
#include "platform/video/video_io.hpp"

namespace handcap {

ResultWriter::ResultWriter() = default;
ResultWriter::~ResultWriter() { abandon(); }

void ResultWriter::open(const std::string& csv_path, const std::string& overlay_path, const HandModel& model,
                        int width, int height, double fps, platform::OutputFile::Mode csv_mode) {
  PoseCsvWriter::Columns cols;
  cols.keypoints = cols.score = cols.status = cols.latency = true;
  model_ = model;
  ok_ = true;
  overlay_failed_ = rename_failed_ = false;
  overlay_frames_ = 0;
  overlay_path_ = overlay_path;
  record_.status.reserve(32);
  if (csv_path == "-") {
    csv_.open(csv_path, cols);
    csv_.set_flush_each_row(true);
  } else {
    csv_file_.prepare(csv_path, csv_mode);
    csv_.open(csv_file_.write_path(), cols, csv_path);
    csv_.set_flush_each_row(csv_file_.in_place());
  }
  if (!overlay_path.empty()) {
    overlay_file_.prepare(overlay_path, platform::OutputFile::Mode::kReplace);
    video_ = platform::video::make_video_writer();
    std::string error;
    if (!video_->open(overlay_file_.write_path(), fps > 0 ? fps : 30.0, width, height, error))
      throw OutputError(overlay_path + ": cannot open the overlay video for writing (" + error + ")");
    overlay_bgr_.create(height, width, CV_8UC3);
  }
}

void ResultWriter::add_udp(const std::string& target) { udp_.configure(target); }

void ResultWriter::add_mqtt(const std::string& target, const platform::MqttOptions& options) {
  mqtt_.configure(target, options);
}

bool ResultWriter::write(const FrameResult& r, const kernels::GreyView* image, double latency_ms) noexcept {
  record_.frame = static_cast<int>(r.frame);
  record_.pose = r.pose;
  record_.joints = r.joints;
  record_.score = r.score;
  record_.status.assign(status_text(r.status));
  // Keypoints only where this frame was tracked (formats.md section 3).
  const bool tracked = r.status == TrackStatus::kOk;
  if (!csv_.write(record_, tracked ? &r.keypoints : nullptr, latency_ms)) ok_ = false;
  if (udp_.is_open() || mqtt_.is_open()) {
    // An overflowed line (cannot happen at 8 kB) is simply not sent.
    const std::string_view text = format_result_json(line_, r, latency_ms);
    if (!text.empty()) {
      if (udp_.is_open()) udp_.send(text);
      if (mqtt_.is_open()) mqtt_.publish(text.substr(0, text.size() - 1));  // one message: no line end
    }
  }
  // A frame of another size than opened is dropped, as the encoder would.
  if (video_ && image && !image->empty() && image->width == overlay_bgr_.cols && image->height == overlay_bgr_.rows) {
    try {
      cv::Mat grey(image->height, image->width, CV_8UC1, const_cast<uint8_t*>(image->data),
                   static_cast<size_t>(image->stride));
      cv::cvtColor(grey, overlay_bgr_, cv::COLOR_GRAY2BGR);  // in place when the size matches
      const cv::Scalar colour = r.status == TrackStatus::kOk ? cv::Scalar(40, 220, 40) : cv::Scalar(40, 40, 230);
      if (r.status != TrackStatus::kSearching && r.status != TrackStatus::kNoHand)
        draw_model_overlay(overlay_bgr_, model_, r.pose, r.joints, colour, 1);
      if (tracked)
        for (const Eigen::Vector2d& k : r.keypoints)
          if (k.allFinite() && std::abs(k.x()) < 1e6 && std::abs(k.y()) < 1e6)
            cv::circle(overlay_bgr_, cv::Point(static_cast<int>(std::lround(k.x())), static_cast<int>(std::lround(k.y()))),
                       2, cv::Scalar(0, 200, 255), cv::FILLED);
      // Every frame says what it is (ok, lost, no_hand, searching, ...).
      cv::putText(overlay_bgr_, status_text(r.status), cv::Point(8, 20), cv::FONT_HERSHEY_SIMPLEX, 0.6, colour, 1,
                  cv::LINE_AA);
      if (!video_->write_bgr(overlay_bgr_.data, static_cast<std::ptrdiff_t>(overlay_bgr_.step[0]))) {
        ok_ = false;
        overlay_failed_ = true;
      } else {
        ++overlay_frames_;
      }
    } catch (...) {
      ok_ = false;
      overlay_failed_ = true;
    }
  }
  return ok_;
}

std::string ResultWriter::error_message() const {
  if (!csv_.ok()) {
    const std::string name = csv_.path() == "-" ? std::string("stdout") : csv_.path();
    const int e = csv_.error_number();
    return name + ": write failed" + (e != 0 ? std::string(": ") + std::strerror(e) : std::string());
  }
  if (overlay_failed_) return overlay_path_ + ": writing the overlay video failed (the file is incomplete)";
  if (rename_failed_) return rename_target_ + ": cannot rename the finished output onto it: " + std::strerror(rename_errno_);
  return csv_.path() + ": write failed";
}

bool ResultWriter::close_outputs() noexcept {
  udp_.close();
  mqtt_.close(kMqttDrainMs);
  if (video_) {
    if (!video_->close()) {
      ok_ = false;
      overlay_failed_ = true;
    }
    video_.reset();
    // Encoders report few write errors (a full disk leaves an MP4 without its
    // index): the finished file must open again and hold every frame.
    if (ok_ && overlay_frames_ > 0) {
      try {
        auto reader = platform::video::make_video_reader();
        platform::video::VideoInfo info;
        std::string error;
        const bool readable = reader->open(overlay_file_.write_path(), info, error) &&
                              (info.frame_count < 0 || info.frame_count >= overlay_frames_);
        reader->close();
        if (!readable) {
          ok_ = false;
          overlay_failed_ = true;
        }
      } catch (...) {
        ok_ = false;
        overlay_failed_ = true;
      }
    }
  }
  if (!csv_.close()) ok_ = false;
  return ok_;
}

bool ResultWriter::close() noexcept {
  if (!close_outputs()) {
    abandon();
    return false;
  }
  for (platform::OutputFile* f : {&csv_file_, &overlay_file_}) {
    const std::string target = f->target();
    if (!f->commit() && !rename_failed_) {
      ok_ = false;
      rename_failed_ = true;
      rename_errno_ = f->error_number();
      rename_target_ = target;
    }
  }
  return ok_;
}

void ResultWriter::abandon() noexcept {
  close_outputs();
  csv_file_.discard();
  overlay_file_.discard();
}

}  // namespace handcap
