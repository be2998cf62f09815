// 8-bit RGB images (three bytes a pixel, R first): an owning buffer sized
// once (configure) and a borrowed view, the colour counterparts of
// grey_image.hpp.
#pragma once

#include <cstddef>
#include <cstdint>
#include <vector>

namespace handcap::kernels {

// Borrowed, read-only view of an RGB image (rows `stride` bytes apart).
struct RgbView {
  const uint8_t* data = nullptr;
  int width = 0;
  int height = 0;
  std::ptrdiff_t stride = 0;
  const uint8_t* row(int y) const noexcept { return data + static_cast<std::ptrdiff_t>(y) * stride; }
  bool empty() const noexcept { return data == nullptr || width <= 0 || height <= 0; }
};

// Owning RGB image with stride == 3 * width. allocate() is the only call
// that allocates; reuse it across frames.
class RgbImage {
 public:
  void allocate(int width, int height) {
    width_ = width;
    height_ = height;
    pixels_.assign(static_cast<std::size_t>(width) * static_cast<std::size_t>(height) * 3, 0);
  }
  int width() const noexcept { return width_; }
  int height() const noexcept { return height_; }
  uint8_t* data() noexcept { return pixels_.data(); }
  const uint8_t* data() const noexcept { return pixels_.data(); }
  RgbView view() const noexcept { return {pixels_.data(), width_, height_, static_cast<std::ptrdiff_t>(width_) * 3}; }
  std::size_t size_bytes() const noexcept { return pixels_.size(); }

 private:
  int width_ = 0, height_ = 0;
  std::vector<uint8_t> pixels_;
};

}  // namespace handcap::kernels
