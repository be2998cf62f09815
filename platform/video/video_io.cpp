#include "platform/video/video_io.hpp"

#include <cstdlib>
#include <mutex>
#include <string_view>
#include <vector>

#include <dlfcn.h>
#include <sys/stat.h>
#include <unistd.h>

#include <fmt/format.h>

#include "platform/errors.hpp"

#ifndef HANDCAP_VIDEO_PLUGIN_INSTALL_DIR
#define HANDCAP_VIDEO_PLUGIN_INSTALL_DIR "/usr/local/lib/handcap"
#endif

namespace handcap::platform::video {

namespace {

std::mutex& plugin_mutex() {
  static std::mutex m;
  return m;
}
const VideoPluginApi* g_plugin = nullptr;  // guarded by plugin_mutex()
std::string& override_path() {             // guarded by plugin_mutex()
  static std::string path;
  return path;
}

// The running executable's path (/proc/self/exe), "" when unknown.
std::string executable_path() {
  std::vector<char> buf(4096);
  const ssize_t n = ::readlink("/proc/self/exe", buf.data(), buf.size() - 1);
  return n > 0 ? std::string(buf.data(), static_cast<size_t>(n)) : std::string();
}

bool is_file(const std::string& path) {
  struct stat st {};
  return !path.empty() && ::stat(path.c_str(), &st) == 0 && S_ISREG(st.st_mode);
}

const VideoPluginApi& load_locked(const std::string& path) {
  ::dlerror();
  // RTLD_LOCAL: ffmpeg's and GStreamer's symbols stay out of the global scope.
  void* handle = ::dlopen(path.c_str(), RTLD_NOW | RTLD_LOCAL);
  if (handle == nullptr) {
    const char* why = ::dlerror();
    throw DeviceError(fmt::format("video support ({}) cannot be loaded: {}", path, why ? why : "dlopen failed"));
  }
  auto entry = reinterpret_cast<VideoPluginEntryFn>(::dlsym(handle, kVideoPluginEntry));
  if (entry == nullptr) {
    ::dlclose(handle);
    throw DeviceError(
        fmt::format("video support ({}) is not a handcap video plug-in (no {} symbol)", path, kVideoPluginEntry));
  }
  const VideoPluginApi* api = entry();
  if (api == nullptr || api->abi_version != kVideoPluginAbiVersion || api->create_reader == nullptr ||
      api->create_writer == nullptr) {
    const unsigned found = api ? api->abi_version : 0;
    ::dlclose(handle);
    throw DeviceError(fmt::format("video support ({}) belongs to another handcap build (plug-in ABI {}, expected {})",
                                  path, found, kVideoPluginAbiVersion));
  }
  // The handle stays open for the life of the process: readers and writers
  // created by the plug-in may live until exit.
  return *api;
}

}  // namespace

const VideoPluginApi& load_video_plugin(const std::string& path) {
  std::lock_guard<std::mutex> lock(plugin_mutex());
  return load_locked(path);
}

void set_video_plugin_path(std::string path) {
  std::lock_guard<std::mutex> lock(plugin_mutex());
  override_path() = std::move(path);
}

const VideoPluginApi& video_plugin() {
  std::lock_guard<std::mutex> lock(plugin_mutex());
  if (g_plugin != nullptr) return *g_plugin;
  if (const char* env = std::getenv("HANDCAP_VIDEO_PLUGIN"); env != nullptr && *env != '\0') {
    try {
      g_plugin = &load_locked(env);
    } catch (const DeviceError& e) {
      throw DeviceError(fmt::format("{} (from HANDCAP_VIDEO_PLUGIN)", e.what()));
    }
    return *g_plugin;
  }
  const std::string exe = executable_path();
  const std::string_view exe_view(exe);
  const size_t slash = exe_view.rfind('/');
  const std::string exe_dir = slash == std::string_view::npos ? std::string(".") : exe.substr(0, slash);
  const std::string exe_name = slash == std::string_view::npos ? std::string("handcap") : exe.substr(slash + 1);
  const std::string install_dir = HANDCAP_VIDEO_PLUGIN_INSTALL_DIR;
  for (const std::string& candidate : {override_path(), exe_dir + "/" + kVideoPluginFile,
                                       install_dir + "/" + kVideoPluginFile}) {
    if (is_file(candidate)) {
      g_plugin = &load_locked(candidate);
      return *g_plugin;
    }
  }
  throw DeviceError(fmt::format(
      "video support ({}) not found next to {} ({}) nor in {}: reinstall handcap or set HANDCAP_VIDEO_PLUGIN",
      kVideoPluginFile, exe_name, exe_dir, install_dir));
}

std::unique_ptr<VideoReader> make_video_reader() {
  std::unique_ptr<VideoReader> reader(video_plugin().create_reader());
  if (!reader) throw DeviceError("video support: the plug-in could not create a video reader");
  return reader;
}

std::unique_ptr<VideoWriter> make_video_writer() {
  std::unique_ptr<VideoWriter> writer(video_plugin().create_writer());
  if (!writer) throw DeviceError("video support: the plug-in could not create a video writer");
  return writer;
}

}  // namespace handcap::platform::video
