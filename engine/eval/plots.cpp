#include "engine/eval/plots.hpp"

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <functional>
#include <map>

#include <fmt/format.h>
#include <opencv2/imgproc.hpp>

#include "engine/eval/overlay.hpp"
#include "platform/errors.hpp"
#include "platform/image/image_files.hpp"

namespace handcap {

namespace {

struct Series {
  std::string title;
  std::string file;
  std::function<double(const PoseRecord&)> value;
};

void write_png(const std::string& path, const cv::Mat& img, std::vector<std::string>& written) {
  // SUB filter, Z_RLE, level 1: the settings of the imwrite call this replaced.
  platform::image::PngWriteOptions png;
  png.compression_level = 1;
  png.fast = true;
  platform::image::write_png_file(path, img, png);
  written.push_back(path);
}

// One panel: axes, ticks, truth dashed (grey), estimate solid (blue).
cv::Mat draw_panel(const Series& s, const std::vector<PoseRecord>& truth, const std::vector<PoseRecord>& est) {
  const int W = 640, H = 300, left = 60, right = 15, top = 30, bottom = 40;
  cv::Mat img(H, W, CV_8UC3, cv::Scalar(255, 255, 255));
  double lo = 1e300, hi = -1e300;
  int f0 = 1 << 30, f1 = -(1 << 30);
  for (const auto* set : {&truth, &est})
    for (const auto& r : *set) {
      const double v = s.value(r);
      lo = std::min(lo, v);
      hi = std::max(hi, v);
      f0 = std::min(f0, r.frame);
      f1 = std::max(f1, r.frame);
    }
  if (!(hi >= lo)) lo = 0, hi = 1;
  if (hi - lo < 1e-6) lo -= 1, hi += 1;
  const double pad = 0.08 * (hi - lo);
  lo -= pad;
  hi += pad;
  if (f1 <= f0) f1 = f0 + 1;
  auto px = [&](int frame, double v) {
    return cv::Point(left + static_cast<int>((frame - f0) * (W - left - right) / double(f1 - f0)),
                     top + static_cast<int>((hi - v) * (H - top - bottom) / (hi - lo)));
  };
  const cv::Scalar axis(60, 60, 60);
  cv::rectangle(img, {left, top}, {W - right, H - bottom}, axis, 1);
  for (int k = 0; k <= 4; ++k) {
    const double v = lo + (hi - lo) * k / 4.0;
    const cv::Point p = px(f0, v);
    cv::line(img, {left - 4, p.y}, {left, p.y}, axis);
    cv::putText(img, fmt::format("{:.1f}", v), {4, p.y + 4}, cv::FONT_HERSHEY_SIMPLEX, 0.38, axis, 1, cv::LINE_AA);
    const int f = f0 + (f1 - f0) * k / 4;
    const cv::Point q = px(f, lo);
    cv::line(img, {q.x, H - bottom}, {q.x, H - bottom + 4}, axis);
    cv::putText(img, std::to_string(f), {q.x - 10, H - bottom + 18}, cv::FONT_HERSHEY_SIMPLEX, 0.38, axis, 1,
                cv::LINE_AA);
  }
  cv::putText(img, s.title, {left, 20}, cv::FONT_HERSHEY_SIMPLEX, 0.5, cv::Scalar(0, 0, 0), 1, cv::LINE_AA);
  cv::putText(img, "frame", {W / 2 - 20, H - 6}, cv::FONT_HERSHEY_SIMPLEX, 0.4, axis, 1, cv::LINE_AA);
  // Truth: dashed.
  for (size_t i = 1; i < truth.size(); ++i)
    if ((i / 3) % 2 == 0)
      cv::line(img, px(truth[i - 1].frame, s.value(truth[i - 1])), px(truth[i].frame, s.value(truth[i])),
               cv::Scalar(90, 90, 90), 2, cv::LINE_AA);
  for (size_t i = 1; i < est.size(); ++i)
    cv::line(img, px(est[i - 1].frame, s.value(est[i - 1])), px(est[i].frame, s.value(est[i])),
             cv::Scalar(200, 80, 20), 1, cv::LINE_AA);
  cv::putText(img, "truth (dashed)  estimate (solid)", {W - 260, 20}, cv::FONT_HERSHEY_SIMPLEX, 0.4, axis, 1,
              cv::LINE_AA);
  return img;
}

}  // namespace

std::vector<std::string> write_figure4(const std::string& dir, const std::vector<PoseRecord>& truth,
                                       const std::vector<PoseRecord>& estimate) {
  std::error_code ec;
  std::filesystem::create_directories(dir, ec);
  if (ec) throw OutputError(dir + ": cannot create folder: " + ec.message());
  const std::vector<Series> series = {
      {"x translation (px)", "fig4_x_translation.png", [](const PoseRecord& r) { return r.pose.tx; }},
      {"rotation (deg)", "fig4_rotation.png", [](const PoseRecord& r) { return in_plane_rotation_deg(r.pose.R); }},
      {"index PIP (deg)", "fig4_index_pip.png", [](const PoseRecord& r) { return r.joints[joint_index(kIndex, kFlex2)]; }},
      {"middle MCP flexion (deg)", "fig4_middle_mcp_flexion.png",
       [](const PoseRecord& r) { return r.joints[joint_index(kMiddle, kFlex1)]; }},
      {"ring PIP (deg)", "fig4_ring_pip.png", [](const PoseRecord& r) { return r.joints[joint_index(kRing, kFlex2)]; }},
      {"ring MCP abduction (deg)", "fig4_ring_mcp_abduction.png",
       [](const PoseRecord& r) { return r.joints[joint_index(kRing, kAbd)]; }},
  };
  std::vector<std::string> written;
  std::vector<cv::Mat> panels;
  for (const auto& s : series) {
    panels.push_back(draw_panel(s, truth, estimate));
    write_png((std::filesystem::path(dir) / s.file).string(), panels.back(), written);
  }
  cv::Mat row0, row1, grid;
  cv::hconcat(std::vector<cv::Mat>{panels[0], panels[1], panels[2]}, row0);
  cv::hconcat(std::vector<cv::Mat>{panels[3], panels[4], panels[5]}, row1);
  cv::vconcat(row0, row1, grid);
  write_png((std::filesystem::path(dir) / "figure4.png").string(), grid, written);
  return written;
}

std::vector<std::string> write_figure3(const std::string& dir, const SequenceSpec& sequence, const HandModel& model,
                                       const std::vector<PoseRecord>& estimate, int count) {
  std::error_code ec;
  std::filesystem::create_directories(dir, ec);
  if (ec) throw OutputError(dir + ": cannot create folder: " + ec.message());
  std::vector<std::string> written;
  if (estimate.empty() || sequence.frames_pattern.empty()) return written;
  count = std::clamp(count, 1, static_cast<int>(estimate.size()));
  for (int k = 0; k < count; ++k) {
    const size_t idx = static_cast<size_t>((estimate.size() - 1) * (k + 0.5) / count);
    const PoseRecord& r = estimate[idx];
    cv::Mat grey;
    try {
      grey = platform::image::read_grey_image_file(sequence.frame_path(r.frame));
    } catch (const InputError&) {
      continue;  // a missing or bad frame has no figure
    }
    cv::Mat a, b;
    cv::cvtColor(grey, a, cv::COLOR_GRAY2BGR);
    b = a.clone();
    draw_model_overlay(b, model, r.pose, r.joints, cv::Scalar(40, 220, 40), 1);
    cv::putText(a, "(a) frame " + std::to_string(r.frame), {10, 24}, cv::FONT_HERSHEY_SIMPLEX, 0.7,
                cv::Scalar(255, 255, 255), 1, cv::LINE_AA);
    cv::putText(b, "(b) model aligned", {10, 24}, cv::FONT_HERSHEY_SIMPLEX, 0.7, cv::Scalar(255, 255, 255), 1,
                cv::LINE_AA);
    cv::Mat both;
    cv::hconcat(a, b, both);
    write_png((std::filesystem::path(dir) / fmt::format("figure3_frame{:06d}.png", r.frame)).string(), both, written);
  }
  return written;
}

}  // namespace handcap
