// 8-bit RGB images (three bytes a pixel, R first): an owning buffer sized
// once (configure) and a borrowed view (image8.hpp with three channels).
#pragma once

#include "kernels/image/image8.hpp"

namespace handcap::kernels {

using RgbView = View8<3>;
using RgbImage = Image8<3>;

}  // namespace handcap::kernels
