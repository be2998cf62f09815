// 8-bit grey images: an owning buffer sized once (configure) and a borrowed view.
#pragma once

#include <cstddef>
#include <cstdint>
#include <vector>

namespace handcap::kernels {

// Borrowed, read-only view of an 8-bit grey image (rows `stride` bytes apart).
struct GreyView {
  const uint8_t* data = nullptr;
  int width = 0;
  int height = 0;
  std::ptrdiff_t stride = 0;
  const uint8_t* row(int y) const noexcept { return data + static_cast<std::ptrdiff_t>(y) * stride; }
  uint8_t at(int x, int y) const noexcept { return row(y)[x]; }
  bool empty() const noexcept { return data == nullptr || width <= 0 || height <= 0; }
};

// Owning 8-bit grey image with stride == width. allocate() is the only call
// that allocates; reuse it across frames.
class GreyImage {
 public:
  void allocate(int width, int height) {
    width_ = width;
    height_ = height;
    pixels_.assign(static_cast<std::size_t>(width) * static_cast<std::size_t>(height), 0);
  }
  int width() const noexcept { return width_; }
  int height() const noexcept { return height_; }
  uint8_t* data() noexcept { return pixels_.data(); }
  const uint8_t* data() const noexcept { return pixels_.data(); }
  uint8_t* row(int y) noexcept { return pixels_.data() + static_cast<std::size_t>(y) * width_; }
  const uint8_t* row(int y) const noexcept { return pixels_.data() + static_cast<std::size_t>(y) * width_; }
  GreyView view() const noexcept { return {pixels_.data(), width_, height_, width_}; }
  std::size_t size_bytes() const noexcept { return pixels_.size(); }

 private:
  int width_ = 0, height_ = 0;
  std::vector<uint8_t> pixels_;
};

}  // namespace handcap::kernels
