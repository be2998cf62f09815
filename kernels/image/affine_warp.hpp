// Bilinear affine warp of an 8-bit RGB image into a preallocated one: the
// crop and the letterbox of the hand networks (engine/keypoints), with no
// allocation per call, which cv::warpAffine cannot promise (it allocates its
// coordinate maps on every call; docs/keypoints.md, "Speed").
//
//   dst(i, j) = sum over the 4 neighbours of src(x, y) of their bilinear
//   weights times the pixel, rounded half up, where (x, y) = M (i, j, 1)^T
//   in pixel-centre coordinates (OpenCV's WARP_INVERSE_MAP convention),
//   rounded to 1/1024 px, the weights in 1/1024 (integer arithmetic);
//   taps outside the image: the nearest edge pixel (kReplicate) or 0 (kZero).
// Matches cv::warpAffine(INTER_LINEAR) to two grey levels (OpenCV rounds the
// position to 1/32 px); its cost beside OpenCV's: docs/keypoints.md, "Speed".
#pragma once

#include <cstdint>

#include "kernels/image/rgb_image.hpp"

namespace handcap::kernels {

enum class WarpBorder : uint8_t { kReplicate, kZero };

// `inverse`: {m00, m01, m02, m10, m11, m12}, source = M * destination.
// Writes every pixel of dst (w x h, row stride dst_stride bytes). No
// allocation; non-finite map entries give an all-zero image.
void warp_affine_rgb(const RgbView& src, const double inverse[6], uint8_t* dst, int w, int h, std::ptrdiff_t dst_stride,
                     WarpBorder border) noexcept;

// The inverse of a forward map dst = A src (for a forward letterbox
// scale); false when A is singular.
bool invert_affine(const double forward[6], double inverse[6]) noexcept;

}  // namespace handcap::kernels
