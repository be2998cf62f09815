#include "engine/tracker/image_observer.hpp"

#include <array>

namespace handcap {

void ImageObserver::configure(int width, int height, const kernels::EdgeParams& edges, const SceneParams& scene,
                              bool colour_frames) {
  extractor_.configure(width, height, edges);
  scene_ = scene;
  colour_.set_params(scene.colour);
  colour_.reset();
  colour_frames_ = colour_frames;
  region_ = {};
}

kernels::EdgeStatus ImageObserver::observe(const uint8_t* rgb, const kernels::GreyView& grey,
                                           const KeypointObservation* keypoints, kernels::EdgeMaps& out) noexcept {
  if (!scene_.colour_silhouette || !colour_frames_ || rgb == nullptr || keypoints == nullptr || !keypoints->hand)
    return extractor_.process(grey, out);
  std::array<float, 2 * kKeypoints> uv{};
  double weight = 0.0;
  for (int k = 0; k < kKeypoints; ++k) {
    const auto i = static_cast<size_t>(k);
    uv[2 * i] = static_cast<float>(keypoints->uv[i].x());
    uv[2 * i + 1] = static_cast<float>(keypoints->uv[i].y());
    weight += keypoints->weight[i];
  }
  const int width = extractor_.width(), height = extractor_.height();
  region_ = kernels::make_hand_region(uv.data(), width, height, scene_.region_margin);
  if (!region_.valid) return extractor_.process(grey, out);
  const kernels::RgbView view{rgb, width, height, static_cast<std::ptrdiff_t>(width) * 3};
  if (weight / kKeypoints >= scene_.learn_min_presence) colour_.learn(view, region_);
  if (!colour_.learned()) return extractor_.process(grey, out);
  return extractor_.process_scene(grey, view, region_, colour_, out);
}

}  // namespace handcap
