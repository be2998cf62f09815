// handcap devices: the capture devices this machine offers, as the source specs
// that open them (v4l2:/dev/videoN, libcamera:ID) with their formats and sizes.
// No device is a normal answer: exit 0, "no capture devices found" on stderr,
// and `[]` on stdout with --json.
#include <cstdio>
#include <string>

#include <nlohmann/json.hpp>
#include <spdlog/spdlog.h>

#include "apps/handcap/command.hpp"
#include "platform/errors.hpp"
#include "platform/v4l2/v4l2_devices.hpp"
#ifdef HANDCAP_WITH_LIBCAMERA
#include "platform/libcamera/libcamera_backend.hpp"
#endif

namespace handcap::app {
namespace {

struct DevicesArgs {
  bool json = false;
};

std::string join(const std::vector<std::string>& items) {
  std::string s;
  for (const auto& i : items) s += (s.empty() ? "" : " ") + i;
  return s;
}

int run_devices(const DevicesArgs& a) {
  nlohmann::json list = nlohmann::json::array();
  std::string text;

  for (const platform::V4l2DeviceInfo& d : platform::list_v4l2_devices()) {
    nlohmann::json formats = nlohmann::json::array();
    text += "v4l2:" + d.path + "  " + d.driver + "  '" + d.card + "'  " + d.bus + "\n";
    for (const auto& f : d.formats) {
      formats.push_back({{"format", f.fourcc}, {"description", f.description}, {"supported", f.supported},
                         {"sizes", f.sizes}});
      text += "  " + f.fourcc + " (" + f.description + ")" + (f.supported ? "" : " [not readable]") + ": " +
              join(f.sizes) + "\n";
    }
    list.push_back({{"spec", "v4l2:" + d.path}, {"kind", "v4l2"}, {"path", d.path}, {"driver", d.driver},
                    {"card", d.card}, {"bus", d.bus}, {"formats", formats}});
  }

#ifdef HANDCAP_WITH_LIBCAMERA
  try {
    for (const platform::camera::CameraDescription& c : platform::camera::list_libcamera_cameras()) {
      nlohmann::json formats = nlohmann::json::array();
      text += "libcamera:" + c.id + "  '" + c.model + "'" + (c.location.empty() ? "" : "  " + c.location) + "\n";
      for (const auto& f : c.formats) {
        formats.push_back({{"format", f.name}, {"supported", f.supported}, {"sizes", f.sizes}});
        text += "  " + f.name + (f.supported ? "" : " [not readable]") + ": " + join(f.sizes) + "\n";
      }
      list.push_back({{"spec", "libcamera:" + c.id}, {"kind", "libcamera"}, {"id", c.id}, {"model", c.model},
                      {"location", c.location}, {"formats", formats}});
    }
  } catch (const DeviceError& e) {
    spdlog::warn("{}", e.what());  // the V4L2 list above still stands
  }
#endif

  if (list.empty()) spdlog::info("no capture devices found");
  if (a.json) {
    std::fputs((list.dump(2) + "\n").c_str(), stdout);
  } else {
    std::fputs(text.c_str(), stdout);
  }
  return 0;
}

const RegisterCommand reg(
    "devices", "List the capture devices (V4L2 nodes, libcamera cameras) and their formats",
    [](CLI::App& sub) -> RunFn {
      auto a = std::make_shared<DevicesArgs>();
      sub.add_flag("--json", a->json, "Print a JSON list on stdout");
      return [a] { return run_devices(*a); };
    },
    70);

}  // namespace
}  // namespace handcap::app
