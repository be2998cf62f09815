// Whole-file image reading and writing for tools (synth, plots, tests): these
// allocate and throw at the boundary (InputError / OutputError with one line
// naming the file), unlike the per-frame GreyDecoder.
#pragma once

#include <string>
#include <vector>

#include <opencv2/core/mat.hpp>

#include "platform/image/image_codecs.hpp"

namespace handcap::platform::image {

// A view of a cv::Mat for the encoders: CV_8UC1 (grey), CV_16UC1 (16-bit grey)
// or CV_8UC3 (BGR, OpenCV's channel order). Throws std::invalid_argument for
// other types. Borrows the Mat's pixels.
ImageView view_of(const cv::Mat& image);

// Reads PNG, JPEG, PGM/PPM or BMP as an 8-bit grey image (colour converted as
// GreyDecoder does). Throws InputError ("frames/000001.png: truncated PNG ...").
cv::Mat read_grey_image_file(const std::string& path);

// Encodes `image` (see view_of) as PNG / JPEG into a byte vector. Throws
// std::invalid_argument for an unsupported Mat, std::runtime_error when the
// codec fails.
std::vector<uint8_t> encode_png(const cv::Mat& image, const PngWriteOptions& options = {});
std::vector<uint8_t> encode_jpeg(const cv::Mat& image, const JpegWriteOptions& options = {});

// Writes `image` as a PNG file. Throws OutputError ("out/plot.png: cannot write
// the PNG: No such file or directory").
void write_png_file(const std::string& path, const cv::Mat& image, const PngWriteOptions& options = {});

}  // namespace handcap::platform::image
