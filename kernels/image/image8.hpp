// 8-bit images of C interleaved channels (grey: 1, RGB: 3, R first): a
// borrowed read-only view and an owning buffer sized once (configure).
// grey_image.hpp and rgb_image.hpp name the two the code uses.
#pragma once

#include <cstddef>
#include <cstdint>
#include <vector>

namespace handcap::kernels {

// Borrowed, read-only view (rows `stride` bytes apart, >= width * C).
template <int C>
struct View8 {
  static constexpr int kChannels = C;
  const uint8_t* data = nullptr;
  int width = 0;
  int height = 0;
  std::ptrdiff_t stride = 0;
  const uint8_t* row(int y) const noexcept { return data + static_cast<std::ptrdiff_t>(y) * stride; }
  // Channel 0 of pixel (x, y); no bounds check.
  uint8_t at(int x, int y) const noexcept { return row(y)[static_cast<std::ptrdiff_t>(x) * C]; }
  bool empty() const noexcept { return data == nullptr || width <= 0 || height <= 0; }
};

// Owning image with stride == C * width. allocate() is the only call that
// allocates; reuse it across frames.
template <int C>
class Image8 {
 public:
  void allocate(int width, int height) {
    width_ = width;
    height_ = height;
    pixels_.assign(static_cast<std::size_t>(width) * static_cast<std::size_t>(height) * C, 0);
  }
  int width() const noexcept { return width_; }
  int height() const noexcept { return height_; }
  uint8_t* data() noexcept { return pixels_.data(); }
  const uint8_t* data() const noexcept { return pixels_.data(); }
  uint8_t* row(int y) noexcept { return pixels_.data() + static_cast<std::size_t>(y) * row_bytes(); }
  const uint8_t* row(int y) const noexcept { return pixels_.data() + static_cast<std::size_t>(y) * row_bytes(); }
  View8<C> view() const noexcept {
    return {pixels_.data(), width_, height_, static_cast<std::ptrdiff_t>(row_bytes())};
  }
  std::size_t size_bytes() const noexcept { return pixels_.size(); }

 private:
  std::size_t row_bytes() const noexcept { return static_cast<std::size_t>(width_) * C; }

  int width_ = 0, height_ = 0;
  std::vector<uint8_t> pixels_;
};

}  // namespace handcap::kernels
