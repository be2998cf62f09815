// Video files for the rest of handcap: loads the video plug-in on first use
// (see video_plugin_api.hpp for why it is a plug-in) and hands out readers and
// writers. Lookup order for libhandcap_video.so:
//   1. $HANDCAP_VIDEO_PLUGIN, a path to the file (when set, the only place);
//   2. the path given to set_video_plugin_path() (tests: the build folder);
//   3. the folder of the running executable (the build folder, where CMake
//      puts handcap and the plug-in side by side);
//   4. the install folder, <prefix>/<libdir>/handcap.
// Failure is a DeviceError of one line, e.g. "video support
// (libhandcap_video.so) not found next to handcap (/opt/hc/bin) nor in
// /usr/local/lib/handcap: reinstall handcap or set HANDCAP_VIDEO_PLUGIN".
#pragma once

#include <memory>
#include <string>

#include "platform/video/video_plugin_api.hpp"

namespace handcap::platform::video {

// The loaded plug-in (loaded once per process, thread-safe, never unloaded).
// Throws DeviceError when it cannot be found or loaded.
const VideoPluginApi& video_plugin();

// Loads the plug-in file at `path` (no search) and checks its ABI version.
// Throws DeviceError naming the file and the reason. Exposed for tests.
const VideoPluginApi& load_video_plugin(const std::string& path);

// Overrides step 2 of the lookup (the test binary points it at the build
// folder). Call before the first video_plugin(); "" removes the override.
void set_video_plugin_path(std::string path);

// New reader / writer from the plug-in (throws DeviceError like video_plugin()).
std::unique_ptr<VideoReader> make_video_reader();
std::unique_ptr<VideoWriter> make_video_writer();

}  // namespace handcap::platform::video
