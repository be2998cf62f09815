#include <fmt/format.h>

#include "platform/errors.hpp"
#include "platform/sources/frame_source.hpp"

namespace handcap::platform {

void check_frame_budget(const std::string& what, int width, int height, const SourceOptions& options) {
  const long long pixels = static_cast<long long>(width) * height;
  if (pixels > options.max_frame_pixels)
    throw InputError(fmt::format("{}: frames of {}x{} ({} px) are over the memory budget of {} px per frame "
                                 "(--max-frame-pixels)",
                                 what, width, height, pixels, options.max_frame_pixels));
}

}  // namespace handcap::platform
