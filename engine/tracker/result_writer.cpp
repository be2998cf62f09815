#include "engine/tracker/result_writer.hpp"

#include <opencv2/imgproc.hpp>
#include <opencv2/videoio.hpp>

#include "engine/eval/overlay.hpp"
#include "platform/errors.hpp"

namespace handcap {

ResultWriter::ResultWriter() = default;
ResultWriter::~ResultWriter() { close(); }

void ResultWriter::open(const std::string& csv_path, const std::string& overlay_path, const HandModel& model,
                        int width, int height, double fps) {
  PoseCsvWriter::Columns cols;
  cols.keypoints = cols.score = cols.status = cols.latency = true;
  csv_.open(csv_path, cols);
  model_ = model;
  ok_ = true;
  record_.status.reserve(32);
  if (!overlay_path.empty()) {
    video_ = std::make_unique<cv::VideoWriter>();
    const int fourcc = cv::VideoWriter::fourcc('m', 'p', '4', 'v');
    if (!video_->open(overlay_path, cv::CAP_FFMPEG, fourcc, fps > 0 ? fps : 30.0, cv::Size(width, height), true))
      throw OutputError(overlay_path + ": cannot open the overlay video for writing (FFMPEG backend, mp4v)");
  }
}

bool ResultWriter::write(const FrameResult& r, const kernels::GreyView* image, double latency_ms) noexcept {
  record_.frame = static_cast<int>(r.frame);
  record_.pose = r.pose;
  record_.joints = r.joints;
  record_.score = r.score;
  record_.status.assign(status_text(r.status));
  if (!csv_.write(record_, &r.keypoints, latency_ms)) ok_ = false;
  if (video_ && image && !image->empty()) {
    try {
      cv::Mat grey(image->height, image->width, CV_8UC1, const_cast<uint8_t*>(image->data),
                   static_cast<size_t>(image->stride));
      cv::Mat bgr;
      cv::cvtColor(grey, bgr, cv::COLOR_GRAY2BGR);
      const cv::Scalar colour = r.status == TrackStatus::kOk ? cv::Scalar(40, 220, 40) : cv::Scalar(40, 40, 230);
      if (r.status != TrackStatus::kSearching && r.status != TrackStatus::kNoHand)
        draw_model_overlay(bgr, model_, r.pose, r.joints, colour, 1);
      video_->write(bgr);
    } catch (...) {
      ok_ = false;
    }
  }
  return ok_;
}

bool ResultWriter::close() noexcept {
  if (video_) {
    try {
      video_->release();
    } catch (...) {
      ok_ = false;
    }
    video_.reset();
  }
  if (!csv_.close()) ok_ = false;
  return ok_;
}

}  // namespace handcap
