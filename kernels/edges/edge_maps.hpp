// Per-frame image observations of the pipeline's edge stage, consumed by the
// palm ICP (paper 3.2) and the articulation likelihood (paper 4.2). All maps
// have the frame's size and are allocated once (EdgeMaps::allocate); a frame
// fills only its region of interest `roi` (outside it the maps hold "no edge",
// "background", zero gradient), except `silhouette` (whole frame) and
// `distance`/`nearest` (filled in `distance_box`, capped / -1 outside it).
// Filled by kernels::EdgeExtractor (kernels/edges/edge_extractor.hpp, docs/edges.md).
#pragma once

#include <cstddef>
#include <cstdint>
#include <vector>

#include "kernels/raster/depth_raster.hpp"  // PixelBox

namespace handcap::kernels {

struct EdgeMaps {
  int width = 0, height = 0;
  PixelBox roi;                      // region processed this frame (inclusive)

  std::vector<uint8_t> smooth;       // Gaussian-smoothed grey image
  std::vector<int16_t> gx, gy;       // Sobel gradient of `smooth` (3x3, unnormalised)
  std::vector<uint16_t> magnitude;   // |gx| + |gy| (L1 gradient magnitude, the Canny strength)
  std::vector<uint8_t> edge;         // 255 at edge pixels (Canny-style), else 0
  std::vector<uint8_t> silhouette;   // 255 where the pixel differs from the background (clean background),
                                     // or where the hand colour is likelier than not (real scenes)
  std::vector<uint8_t> hand_probability;  // P(hand) * 255 from the hand-colour model inside roi (real
                                          // scenes, EdgeExtractor::process_scene), 0 elsewhere
  std::vector<float> distance;       // Euclidean distance to the nearest edge pixel, capped at max_distance
  std::vector<int32_t> nearest;      // index y*width+x of that edge pixel, -1 when none within the cap
  PixelBox distance_box;             // region where distance/nearest were computed this frame (inclusive;
                                     // the edges' box grown by max_distance); outside: capped / -1

  int edge_count = 0;                // number of edge pixels in roi
  int silhouette_area = 0;           // number of silhouette pixels (A_I of paper 4.2)
  PixelBox silhouette_box;           // bounding box of the silhouette
  float background_level = 0.f;      // estimated background grey level
  float noise_sigma = 0.f;           // estimated sensor noise sigma (grey levels, robust, from the border)
  int silhouette_threshold = 0;      // |I - background| above this is foreground (before the 3x3 majority)
  int edge_low = 0, edge_high = 0;   // hysteresis thresholds on `magnitude` used this frame
  bool scene = false;                // filled by process_scene (colour silhouette, roi from the keypoints)
  float max_distance = 32.f;

  // Without the distance transform `distance` and `nearest` stay empty
  // (8 of the 17 bytes per pixel, zeroed and faulted in for every frame slot).
  void allocate(int w, int h, bool with_distance = true) {
    width = w;
    height = h;
    const std::size_t n = static_cast<std::size_t>(w) * static_cast<std::size_t>(h);
    smooth.assign(n, 0);
    gx.assign(n, 0);
    gy.assign(n, 0);
    magnitude.assign(n, 0);
    edge.assign(n, 0);
    silhouette.assign(n, 0);
    hand_probability.assign(n, 0);
    if (with_distance) {
      distance.assign(n, max_distance);
      nearest.assign(n, -1);
    } else {
      std::vector<float>().swap(distance);
      std::vector<int32_t>().swap(nearest);
    }
    roi = PixelBox{};
    silhouette_box = PixelBox{};
    distance_box = PixelBox{};
  }
  std::size_t index(int x, int y) const noexcept { return static_cast<std::size_t>(y) * width + x; }
};

}  // namespace handcap::kernels
