// The interface between handcap and its video plug-in, libhandcap_video.so
// (platform/video/plugin/opencv_video_plugin.cpp: OpenCV videoio, FFMPEG
// backend first, GStreamer as the fallback). Video decoding pulls in ffmpeg,
// GStreamer and their ~100 shared libraries; keeping them in a module that is
// dlopen()ed on first use (platform/video/video_io.hpp) lets every other run
// of handcap - and every test process - start without them.
//
// Both sides are built from this header by the same build (same compiler and
// standard library), so plain C++ virtual interfaces cross the boundary; the
// plug-in exports one C symbol, kVideoPluginEntry, returning a VideoPluginApi
// whose abi_version the loader checks. Objects are created by the plug-in and
// destroyed through their virtual destructors; the plug-in is never unloaded.
#pragma once

#include <cstddef>
#include <cstdint>
#include <string>

namespace handcap::platform::video {

// Facts of an opened video. frame_count is the container's estimate (-1 when
// it has none); the stream ends where the frames end, whatever it says.
struct VideoInfo {
  int width = 0, height = 0;
  double fps = 0;  // 0 when the container gives none
  long long frame_count = -1;
  std::string backend;  // "FFMPEG", "GSTREAMER"
};

enum class VideoReadStatus : uint8_t {
  kOk,
  kEndOfStream,
  kOtherSize,    // this frame's size differs from the first frame's
  kBadFormat,    // this frame is not 8-bit grey, BGR or BGRA
  kDecodeError,  // the backend failed (threw) on this frame
};

class VideoReader {
 public:
  virtual ~VideoReader() = default;
  // Opens `path` and decodes its first frame (kept for the first read), which
  // gives the true frame size. False with a reason for the user in `error`
  // ("cannot open (no FFMPEG/GStreamer demuxer accepted it)", "no decodable
  // video frame", "frames are not 8-bit grey or colour").
  virtual bool open(const std::string& path, VideoInfo& info, std::string& error) = 0;
  // The next frame as 8-bit grey (cvtColor BGR2GRAY) into `dst`: info.height
  // rows of info.width bytes, `stride` bytes apart. Reuses one decoded frame
  // buffer; never throws.
  virtual VideoReadStatus read_grey(uint8_t* dst, std::ptrdiff_t stride) noexcept = 0;
  // The next frame as 8-bit RGB, R first (cvtColor BGR2RGB; grey frames
  // replicated) into `dst`: info.height rows of 3 * info.width bytes, `stride`
  // bytes apart. Same buffer reuse and statuses as read_grey(); never throws.
  virtual VideoReadStatus read_rgb(uint8_t* dst, std::ptrdiff_t stride) noexcept = 0;
  virtual void close() noexcept = 0;
};

class VideoWriter {
 public:
  virtual ~VideoWriter() = default;
  // Opens `path` for writing MPEG-4 part 2 ("mp4v") frames of width x height
  // at `fps`. False with a reason in `error`.
  virtual bool open(const std::string& path, double fps, int width, int height, std::string& error) = 0;
  // Appends one 8-bit BGR frame of the opened size (rows `stride` bytes apart).
  // False when the backend failed; never throws.
  virtual bool write_bgr(const uint8_t* bgr, std::ptrdiff_t stride) noexcept = 0;
  // Finishes the file (idempotent). False when the backend failed.
  virtual bool close() noexcept = 0;
};

inline constexpr uint32_t kVideoPluginAbiVersion = 2;

struct VideoPluginApi {
  uint32_t abi_version;      // kVideoPluginAbiVersion of the plug-in's build
  const char* description;   // e.g. "OpenCV 4.6.0 videoio (FFMPEG, GStreamer)"
  VideoReader* (*create_reader)();  // new objects, owned by the caller
  VideoWriter* (*create_writer)();
};

// The C symbol the plug-in exports: const VideoPluginApi* handcap_video_plugin().
inline constexpr const char* kVideoPluginEntry = "handcap_video_plugin";
inline constexpr const char* kVideoPluginFile = "libhandcap_video.so";
using VideoPluginEntryFn = const VideoPluginApi* (*)();

}  // namespace handcap::platform::video
