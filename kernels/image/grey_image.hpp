// 8-bit grey images: an owning buffer sized once (configure) and a borrowed
// view (image8.hpp with one channel).
#pragma once

#include "kernels/image/image8.hpp"

namespace handcap::kernels {

using GreyView = View8<1>;
using GreyImage = Image8<1>;

}  // namespace handcap::kernels
