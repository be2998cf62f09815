#include "apps/handcap/debug_maps.hpp"

#include <filesystem>
#include <memory>

#include <fmt/format.h>
#include <opencv2/core.hpp>
#include <opencv2/imgproc.hpp>
#include <spdlog/spdlog.h>

#include "platform/errors.hpp"
#include "platform/image/image_files.hpp"

namespace handcap::app {

decltype(TrackOptions::inspect_maps) debug_maps_writer(const std::string& dir, int every) {
  std::error_code ec;
  std::filesystem::create_directories(dir, ec);
  if (ec) throw OutputError(dir + ": cannot create the --debug-maps folder: " + ec.message());
  auto failed = std::make_shared<bool>(false);
  return [dir, every, failed](uint64_t index, const uint8_t* rgb, const kernels::GreyView& grey,
                              const kernels::EdgeMaps& maps) {
    if (*failed || every <= 0 || index % static_cast<uint64_t>(every) != 0) return;
    try {
      const int w = maps.width, h = maps.height;
      cv::Mat panels(h, 4 * w, CV_8UC3, cv::Scalar(0, 0, 0));
      cv::Mat frame = panels(cv::Rect(0, 0, w, h));
      if (rgb != nullptr)
        cv::cvtColor(cv::Mat(h, w, CV_8UC3, const_cast<uint8_t*>(rgb)), frame, cv::COLOR_RGB2BGR);
      else
        cv::cvtColor(cv::Mat(h, w, CV_8UC1, const_cast<uint8_t*>(grey.data), static_cast<size_t>(grey.stride)), frame,
                     cv::COLOR_GRAY2BGR);
      if (!maps.roi.empty())
        cv::rectangle(frame, cv::Point(maps.roi.x0, maps.roi.y0), cv::Point(maps.roi.x1, maps.roi.y1),
                      cv::Scalar(0, 200, 255), 1);
      auto plane = [&](int k, const std::vector<uint8_t>& p) {
        cv::cvtColor(cv::Mat(h, w, CV_8UC1, const_cast<uint8_t*>(p.data())), panels(cv::Rect(k * w, 0, w, h)),
                     cv::COLOR_GRAY2BGR);
      };
      plane(1, maps.hand_probability);
      plane(2, maps.silhouette);
      cv::Mat edges = panels(cv::Rect(3 * w, 0, w, h));
      cv::cvtColor(cv::Mat(h, w, CV_8UC1, const_cast<uint8_t*>(maps.smooth.data())), edges, cv::COLOR_GRAY2BGR);
      edges *= 0.4;
      edges.setTo(cv::Scalar(255, 255, 255), cv::Mat(h, w, CV_8UC1, const_cast<uint8_t*>(maps.edge.data())));
      const char* labels[] = {"frame", "P(hand)", "silhouette", "edges"};
      for (int k = 0; k < 4; ++k)
        cv::putText(panels, labels[k], cv::Point(k * w + 6, 18), cv::FONT_HERSHEY_SIMPLEX, 0.5, cv::Scalar(0, 255, 0), 1,
                    cv::LINE_AA);
      platform::image::write_png_file(fmt::format("{}/frame_{:06d}.png", dir, index), panels);
    } catch (const std::exception& e) {
      *failed = true;
      spdlog::warn("--debug-maps: {} (no more pictures)", e.what());
    }
  };
}

}  // namespace handcap::app
