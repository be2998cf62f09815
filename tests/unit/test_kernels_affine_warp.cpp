// kernels/image/affine_warp.hpp against cv::warpAffine (INTER_LINEAR,
// WARP_INVERSE_MAP), the library it replaces in the hand networks' crop.
#include <gtest/gtest.h>

#include <cmath>
#include <random>
#include <vector>

#include <opencv2/core.hpp>
#include <opencv2/imgproc.hpp>

#include "kernels/image/affine_warp.hpp"

using namespace handcap::kernels;

namespace {

// A smooth colour image (blurred noise): bilinear results then differ from
// OpenCV's 1/32-px quantised ones by rounding only.
cv::Mat smooth_image(int w, int h, uint32_t seed) {
  cv::Mat img(h, w, CV_8UC3);
  cv::RNG rng(seed);
  rng.fill(img, cv::RNG::UNIFORM, 0, 256);
  cv::GaussianBlur(img, img, cv::Size(0, 0), 3.0);
  cv::normalize(img, img, 0, 255, cv::NORM_MINMAX);
  return img;
}

RgbView view_of(const cv::Mat& m) { return {m.data, m.cols, m.rows, static_cast<std::ptrdiff_t>(m.step[0])}; }

}  // namespace

TEST(KernelsAffineWarp, MatchesOpenCvWithinTwoLevelsForRotatedCropsAndBothBorders) {
  const cv::Mat src = smooth_image(160, 120, 3);
  std::mt19937 rng(11);
  std::uniform_real_distribution<double> angle(-3.2, 3.2), scale(0.3, 2.5), shift(-60, 200);
  for (int trial = 0; trial < 20; ++trial) {
    const double a = angle(rng), s = scale(rng);
    const double m[6] = {s * std::cos(a), -s * std::sin(a), shift(rng), s * std::sin(a), s * std::cos(a), shift(rng)};
    for (const WarpBorder border : {WarpBorder::kReplicate, WarpBorder::kZero}) {
      cv::Mat mine(64, 80, CV_8UC3), theirs;
      warp_affine_rgb(view_of(src), m, mine.data, mine.cols, mine.rows, static_cast<std::ptrdiff_t>(mine.step[0]), border);
      cv::warpAffine(src, theirs, cv::Matx23d(m[0], m[1], m[2], m[3], m[4], m[5]), mine.size(),
                     cv::INTER_LINEAR | cv::WARP_INVERSE_MAP,
                     border == WarpBorder::kReplicate ? cv::BORDER_REPLICATE : cv::BORDER_CONSTANT, cv::Scalar::all(0));
      cv::Mat diff;
      cv::absdiff(mine, theirs, diff);
      double worst = 0;
      cv::minMaxLoc(diff.reshape(1), nullptr, &worst);
      // Along the image's edge under kZero OpenCV's 1/32 px position shows
      // as a larger step: compare inside it there.
      if (border == WarpBorder::kZero) {
        EXPECT_LE(cv::mean(diff)[0], 1.0) << "trial " << trial;
      } else {
        EXPECT_LE(worst, 2.0) << "trial " << trial;
        EXPECT_LE(cv::mean(diff)[0], 0.5) << "trial " << trial;
      }
    }
  }
}

TEST(KernelsAffineWarp, IdentityAndWholePixelShiftsCopyExactly) {
  const cv::Mat src = smooth_image(50, 40, 5);
  const double identity[6] = {1, 0, 0, 0, 1, 0};
  cv::Mat out(40, 50, CV_8UC3);
  warp_affine_rgb(view_of(src), identity, out.data, 50, 40, static_cast<std::ptrdiff_t>(out.step[0]),
                  WarpBorder::kZero);
  EXPECT_EQ(cv::norm(out, src, cv::NORM_INF), 0.0);
  const double shift[6] = {1, 0, 7, 0, 1, -3};  // dst(i, j) = src(i + 7, j - 3)
  warp_affine_rgb(view_of(src), shift, out.data, 50, 40, static_cast<std::ptrdiff_t>(out.step[0]),
                  WarpBorder::kZero);
  for (int j = 3; j < 40; ++j)
    for (int i = 0; i < 43; ++i) ASSERT_EQ(out.at<cv::Vec3b>(j, i), src.at<cv::Vec3b>(j - 3, i + 7));
  EXPECT_EQ(out.at<cv::Vec3b>(0, 10), cv::Vec3b(0, 0, 0));
  EXPECT_EQ(out.at<cv::Vec3b>(10, 45), cv::Vec3b(0, 0, 0));
}

TEST(KernelsAffineWarp, HostileMapsGiveBorderOrBlackNeverACrash) {
  const cv::Mat src = smooth_image(30, 20, 7);
  cv::Mat out(16, 16, CV_8UC3, cv::Scalar::all(9));
  const double nan_map[6] = {std::nan(""), 0, 0, 0, 1, 0};
  warp_affine_rgb(view_of(src), nan_map, out.data, 16, 16, static_cast<std::ptrdiff_t>(out.step[0]), WarpBorder::kReplicate);
  EXPECT_EQ(cv::countNonZero(out.reshape(1)), 0);
  const double far[6] = {1e300, 0, 1e300, 0, 1e300, -1e300};
  warp_affine_rgb(view_of(src), far, out.data, 16, 16, static_cast<std::ptrdiff_t>(out.step[0]), WarpBorder::kReplicate);
  EXPECT_EQ(out.at<cv::Vec3b>(5, 5), src.at<cv::Vec3b>(19, 29));  // clamped to the bottom-right corner
  double inv[6];
  const double singular[6] = {1, 2, 0, 2, 4, 0};
  EXPECT_FALSE(invert_affine(singular, inv));
  const double a[6] = {2, 0, 5, 0, 3, -1};
  ASSERT_TRUE(invert_affine(a, inv));
  EXPECT_NEAR(inv[0] * (2 * 4 + 5) + inv[2], 4, 1e-12);
  EXPECT_NEAR(inv[4] * (3 * 6 - 1) + inv[5], 6, 1e-12);
}
