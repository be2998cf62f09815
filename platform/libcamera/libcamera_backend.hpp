// The real libcamera backend (libcamera 0.0.3, Debian 12) and camera listing
// for `handcap devices`. Declared without libcamera types; defined in
// libcamera_backend.cpp, which is built only when HANDCAP_WITH_LIBCAMERA is on.
#pragma once

#include <memory>
#include <string>
#include <vector>

#include "platform/libcamera/camera_backend.hpp"

namespace handcap::platform::camera {

struct CameraDescription {
  std::string id;
  std::string model;     // properties::Model
  std::string location;  // front / back / external
  struct Format {
    std::string name;                // "NV12"
    bool supported = false;          // readable by CameraStreamSource
    std::vector<std::string> sizes;  // "640x480"
  };
  std::vector<Format> formats;  // of the Viewfinder role
};

std::unique_ptr<CameraBackend> make_libcamera_backend();

// Throws DeviceError when the camera a spec names ("" first, "N", or an id) is
// not there: "libcamera: no cameras found", "libcamera:3: no such camera ...".
void check_libcamera_camera(const std::string& which);

// Every camera libcamera sees (an empty list when there is none). Throws
// DeviceError when the camera manager cannot start.
std::vector<CameraDescription> list_libcamera_cameras();

}  // namespace handcap::platform::camera
