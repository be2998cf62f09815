// Enumeration of V4L2 capture nodes for `handcap devices`.
#pragma once

#include <string>
#include <vector>

#include "platform/v4l2/v4l2_io.hpp"

namespace handcap::platform {

struct V4l2FormatInfo {
  std::string fourcc;                // "YUYV"
  std::string description;           // the driver's name for it
  bool supported = false;            // readable by V4l2Source
  std::vector<std::string> sizes;    // "640x480", or "160x120-1920x1080" for stepwise ranges
};

struct V4l2DeviceInfo {
  std::string path;       // /dev/video0
  std::string driver;     // uvcvideo
  std::string card;       // the camera's name
  std::string bus;        // usb-0000:00:14.0-1
  std::vector<V4l2FormatInfo> formats;
};

// Describes one node; returns false (and leaves `out` partial) when the node
// cannot be opened or is not a single-planar video capture device.
bool describe_v4l2_device(V4l2Io& io, const std::string& path, V4l2DeviceInfo& out);

// Every /dev/video* capture node (under `dev_dir`), sorted by number. Nodes
// that are not capture devices (UVC metadata nodes, encoders) are left out.
std::vector<V4l2DeviceInfo> list_v4l2_devices(V4l2Io& io = system_v4l2_io(), const std::string& dev_dir = "/dev");

}  // namespace handcap::platform
