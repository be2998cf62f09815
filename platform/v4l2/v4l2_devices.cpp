#include "platform/v4l2/v4l2_devices.hpp"

#include <algorithm>
#include <cstring>
#include <filesystem>

#include <fcntl.h>
#include <linux/videodev2.h>

#include <fmt/format.h>

namespace handcap::platform {

namespace {

std::string fixed_string(const uint8_t* s, size_t n) {
  return std::string(reinterpret_cast<const char*>(s), strnlen(reinterpret_cast<const char*>(s), n));
}

bool readable_format(uint32_t f) {
  return f == V4L2_PIX_FMT_GREY || f == V4L2_PIX_FMT_YUYV || f == V4L2_PIX_FMT_YVYU || f == V4L2_PIX_FMT_UYVY ||
         f == V4L2_PIX_FMT_VYUY || f == V4L2_PIX_FMT_MJPEG || f == V4L2_PIX_FMT_JPEG;
}

// N of a "videoN" node name (for numeric ordering); -1 for any other name.
long node_number(const std::string& name) {
  if (name.size() <= 5 || name.size() > 12 || name.compare(0, 5, "video") != 0) return -1;
  for (size_t i = 5; i < name.size(); ++i)
    if (name[i] < '0' || name[i] > '9') return -1;
  return std::stol(name.substr(5));
}

}  // namespace

bool describe_v4l2_device(V4l2Io& io, const std::string& path, V4l2DeviceInfo& out) {
  out = V4l2DeviceInfo{};
  out.path = path;
  const int fd = io.open(path.c_str(), O_RDWR | O_NONBLOCK | O_CLOEXEC);
  if (fd < 0) return false;
  bool capture = false;
  v4l2_capability cap{};
  if (io.ioctl(fd, VIDIOC_QUERYCAP, &cap) == 0) {
    const uint32_t caps = (cap.capabilities & V4L2_CAP_DEVICE_CAPS) ? cap.device_caps : cap.capabilities;
    capture = (caps & V4L2_CAP_VIDEO_CAPTURE) != 0;
    out.driver = fixed_string(cap.driver, sizeof cap.driver);
    out.card = fixed_string(cap.card, sizeof cap.card);
    out.bus = fixed_string(cap.bus_info, sizeof cap.bus_info);
  }
  for (uint32_t i = 0; capture && i < 64; ++i) {
    v4l2_fmtdesc desc{};
    desc.index = i;
    desc.type = V4L2_BUF_TYPE_VIDEO_CAPTURE;
    if (io.ioctl(fd, VIDIOC_ENUM_FMT, &desc) != 0) break;
    V4l2FormatInfo f;
    char c[5];
    fourcc_to_chars(desc.pixelformat, c);
    f.fourcc = c;
    f.description = fixed_string(desc.description, sizeof desc.description);
    f.supported = readable_format(desc.pixelformat);
    for (uint32_t k = 0; k < 256; ++k) {
      v4l2_frmsizeenum size{};
      size.index = k;
      size.pixel_format = desc.pixelformat;
      if (io.ioctl(fd, VIDIOC_ENUM_FRAMESIZES, &size) != 0) break;
      if (size.type == V4L2_FRMSIZE_TYPE_DISCRETE) {
        f.sizes.push_back(fmt::format("{}x{}", size.discrete.width, size.discrete.height));
      } else {
        f.sizes.push_back(fmt::format("{}x{}-{}x{}", size.stepwise.min_width, size.stepwise.min_height,
                                      size.stepwise.max_width, size.stepwise.max_height));
        break;  // stepwise and continuous ranges have a single entry
      }
    }
    out.formats.push_back(std::move(f));
  }
  io.close(fd);
  return capture;
}

std::vector<V4l2DeviceInfo> list_v4l2_devices(V4l2Io& io, const std::string& dev_dir) {
  std::vector<std::pair<long, std::string>> nodes;
  std::error_code ec;
  for (const auto& entry : std::filesystem::directory_iterator(dev_dir, ec)) {
    const std::string name = entry.path().filename().string();
    if (node_number(name) >= 0) nodes.emplace_back(node_number(name), entry.path().string());
  }
  std::sort(nodes.begin(), nodes.end());
  std::vector<V4l2DeviceInfo> devices;
  for (const auto& [number, path] : nodes) {
    V4l2DeviceInfo info;
    if (describe_v4l2_device(io, path, info)) devices.push_back(std::move(info));
  }
  return devices;
}

}  // namespace handcap::platform
