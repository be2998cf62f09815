#include <cstring>

#include <sys/stat.h>

#include "platform/errors.hpp"
#include "platform/libcamera/camera_stream_source.hpp"
#include "platform/sources/frame_source.hpp"
#include "platform/sources/image_list_source.hpp"
#include "platform/sources/video_file_source.hpp"
#include "platform/v4l2/v4l2_source.hpp"
#ifdef HANDCAP_WITH_LIBCAMERA
#include "platform/libcamera/libcamera_backend.hpp"
#endif

namespace handcap::platform {

const char* to_string(FrameStatus status) noexcept {
  switch (status) {
    case FrameStatus::kOk: return "ok";
    case FrameStatus::kEndOfStream: return "end of stream";
    case FrameStatus::kBadFrame: return "bad frame";
    case FrameStatus::kDeviceLost: return "device lost";
    case FrameStatus::kTimeout: return "timeout";
  }
  return "unknown";
}

const char* to_string(FrameLayout layout) noexcept {
  switch (layout) {
    case FrameLayout::kGrey8: return "grey8";
    case FrameLayout::kRgb8: return "rgb8";
  }
  return "unknown";
}

std::unique_ptr<FrameSource> open_source(const std::string& spec, const SourceOptions& options) {
  const size_t colon = spec.find(':');
  const std::string scheme = spec.substr(0, colon);
  const std::string rest = colon == std::string::npos ? std::string() : spec.substr(colon + 1);
  if (scheme == "dir") {
    if (colon == std::string::npos || rest.empty())
      throw InputError("\"" + spec + "\": expected dir:PATTERN (e.g. dir:frames/%06d.png or dir:frames/*.png)");
    return std::make_unique<ImageListSource>(expand_frame_spec(rest), options.fps > 0 ? options.fps : 30.0, options,
                                             spec);
  }
  if (scheme == "file") {
    if (colon == std::string::npos || rest.empty()) throw InputError("\"" + spec + "\": expected file:PATH");
    return std::make_unique<VideoFileSource>(rest, options);
  }
  if (scheme == "v4l2") {
    if (colon == std::string::npos || rest.empty()) throw InputError("\"" + spec + "\": expected v4l2:/dev/videoN");
    // Checked here so the error comes when the spec is opened, before configure().
    struct stat st {};
    if (::stat(rest.c_str(), &st) != 0) throw DeviceError(spec + ": no such device");
    if (!S_ISCHR(st.st_mode)) throw DeviceError(spec + ": not a character device");
    return std::make_unique<V4l2Source>(rest, options);
  }
  if (scheme == "libcamera") {
#ifdef HANDCAP_WITH_LIBCAMERA
    camera::check_libcamera_camera(rest);  // "libcamera: no cameras found" here, not at configure()
    auto backend = camera::make_libcamera_backend();
    auto source = std::make_unique<CameraStreamSource>(std::move(backend), rest, options, spec);
    return source;
#else
    throw DeviceError(spec + ": this build has no libcamera support (configure with -DHANDCAP_WITH_LIBCAMERA=ON)");
#endif
  }
  throw InputError("\"" + spec +
                   "\": unknown source (expected dir:PATTERN, file:PATH, v4l2:/dev/videoN, libcamera or libcamera:ID)");
}

}  // namespace handcap::platform
