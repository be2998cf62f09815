// The reference YUV -> RGB conversion the camera tests check the sources'
// colour mode against (test_platform_v4l2.cpp, test_platform_libcamera.cpp).
#pragma once

#include <algorithm>
#include <cmath>

namespace handcap::test {

// BT.601 limited-range YUV to one RGB channel (0 R, 1 G, 2 B), as OpenCV's
// COLOR_YUV2RGB_* define it (in floating point; OpenCV rounds its fixed point
// and takes Y below 16 as 16).
inline int yuv_to_rgb(int y, int u, int v, int channel) {
  const double l = 1.164 * std::max(0, y - 16);
  const double c = channel == 0 ? l + 1.596 * (v - 128)
                   : channel == 1 ? l - 0.813 * (v - 128) - 0.391 * (u - 128)
                                  : l + 2.018 * (u - 128);
  return static_cast<int>(std::lround(std::clamp(c, 0.0, 255.0)));
}

}  // namespace handcap::test
