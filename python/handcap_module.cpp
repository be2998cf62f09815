// The Python module `handcap` (pybind11) over the public C++ API
// (include/handcap/handcap.hpp): frames in as NumPy uint8 arrays (H x W grey
// or H x W x 3 RGB), results out as NumPy arrays and plain fields. The GIL is
// released while a frame is read or tracked, so the tracker's threads and
// other Python threads run meanwhile. handcap.Error (a RuntimeError) carries
// the program's exit code.
#include <pybind11/numpy.h>
#include <pybind11/pybind11.h>
#include <pybind11/stl.h>

#include <cstring>
#include <string>

#include "handcap/handcap.hpp"

namespace py = pybind11;

namespace {

// The ImageView of a NumPy array: 2-D (grey) or 3-D with 3 channels (RGB),
// uint8, pixels of a row adjacent (any row stride). Raises TypeError /
// ValueError otherwise.
handcap::ImageView view_of(const py::array& a) {
  if (!py::isinstance<py::array_t<std::uint8_t>>(a) || a.dtype().kind() != 'u' || a.itemsize() != 1)
    throw py::type_error("frame: expected a uint8 array (H x W or H x W x 3), got dtype " +
                         std::string(py::str(a.dtype())));
  handcap::ImageView v;
  if (a.ndim() == 2) {
    v.format = handcap::PixelFormat::kGrey8;
    if (a.strides(1) != 1) throw py::value_error("frame: the pixels of a row must be adjacent (use np.ascontiguousarray)");
  } else if (a.ndim() == 3 && a.shape(2) == 3) {
    v.format = handcap::PixelFormat::kRgb8;
    if (a.strides(2) != 1 || a.strides(1) != 3)
      throw py::value_error("frame: the pixels of a row must be adjacent (use np.ascontiguousarray)");
  } else {
    throw py::value_error("frame: expected shape (H, W) or (H, W, 3)");
  }
  if (a.strides(0) <= 0) throw py::value_error("frame: rows must go forward in memory");
  if (a.shape(0) > 1 << 20 || a.shape(1) > 1 << 20) throw py::value_error("frame: too large");
  v.data = static_cast<const std::uint8_t*>(a.data());
  v.height = static_cast<int>(a.shape(0));
  v.width = static_cast<int>(a.shape(1));
  v.stride = a.strides(0);
  return v;
}

// One frame's result as Python values.
struct PyResult {
  std::uint64_t frame = 0;
  std::string status;
  py::array_t<double> pose;       // tx, ty, s, qw, qx, qy, qz
  py::array_t<double> joints;     // 20, degrees, handcap.JOINT_NAMES order
  py::array_t<double> keypoints;  // 21 x 2, pixels
  double score = 0, latency_ms = 0;
};

PyResult to_python(const handcap::HandResult& r) {
  PyResult p;
  p.frame = r.frame;
  p.status = handcap::to_string(r.status);
  p.pose = py::array_t<double>(7);
  auto pose = p.pose.mutable_unchecked<1>();
  const double values[7] = {r.pose.tx, r.pose.ty, r.pose.s, r.pose.qw, r.pose.qx, r.pose.qy, r.pose.qz};
  for (py::ssize_t i = 0; i < 7; ++i) pose(i) = values[i];
  p.joints = py::array_t<double>(handcap::kJointCount);
  auto joints = p.joints.mutable_unchecked<1>();
  for (py::ssize_t i = 0; i < handcap::kJointCount; ++i) joints(i) = r.joints_deg[static_cast<size_t>(i)];
  p.keypoints = py::array_t<double>({handcap::kKeypointCount, 2});
  auto kp = p.keypoints.mutable_unchecked<2>();
  for (py::ssize_t k = 0; k < handcap::kKeypointCount; ++k) {
    kp(k, 0) = r.keypoints_px[static_cast<size_t>(k)][0];
    kp(k, 1) = r.keypoints_px[static_cast<size_t>(k)][1];
  }
  p.score = r.score;
  p.latency_ms = r.latency_ms;
  return p;
}

// A Source that keeps the frame it read as a NumPy array (a copy: the
// source's buffer is reused by the next read).
class PySource {
 public:
  PySource(const std::string& input, bool rgb) {
    source_.open(input, rgb ? handcap::PixelFormat::kRgb8 : handcap::PixelFormat::kGrey8);
  }
  // (index, frame) of the next frame, frame None for one that could not be
  // decoded (pass the index to Tracker.skip); None at the end.
  py::object read() {
    handcap::Frame f;
    handcap::ReadStatus st;
    for (;;) {
      {
        py::gil_scoped_release release;
        st = source_.read(f);
      }
      if (st != handcap::ReadStatus::kTimeout) break;
      if (PyErr_CheckSignals() != 0) throw py::error_already_set();
    }
    if (st == handcap::ReadStatus::kEnd || st == handcap::ReadStatus::kDeviceLost) return py::none();
    if (st == handcap::ReadStatus::kBadFrame) return py::make_tuple(f.index, py::none());
    const handcap::ImageView& v = f.image;
    py::array frame = v.format == handcap::PixelFormat::kRgb8
                          ? py::array(py::array_t<std::uint8_t>({v.height, v.width, 3}))
                          : py::array(py::array_t<std::uint8_t>({v.height, v.width}));
    const size_t row = static_cast<size_t>(v.width) * (v.format == handcap::PixelFormat::kRgb8 ? 3 : 1);
    auto* dst = static_cast<std::uint8_t*>(frame.mutable_data());
    for (int y = 0; y < v.height; ++y) std::memcpy(dst + static_cast<size_t>(y) * row, v.data + y * v.stride, row);
    return py::make_tuple(f.index, frame);
  }
  handcap::Source& source() { return source_; }

 private:
  handcap::Source source_;
};

}  // namespace

PYBIND11_MODULE(handcap, m) {
  m.doc() = "Hand motion capture from a single camera (Lin, Wu & Huang): global pose, 20 joint angles, 21 keypoints";
  m.attr("__version__") = handcap::version();
  py::list names;
  for (int j = 0; j < handcap::kJointCount; ++j) names.append(handcap::joint_name(j));
  m.attr("JOINT_NAMES") = py::tuple(names);
  m.attr("POSE_FIELDS") = py::make_tuple("tx", "ty", "s", "qw", "qx", "qy", "qz");

  static py::exception<handcap::Error> error(m, "Error", PyExc_RuntimeError);
  py::register_exception_translator([](std::exception_ptr p) {
    try {
      if (p) std::rethrow_exception(p);
    } catch (const handcap::Error& e) {
      py::object exc = py::reinterpret_borrow<py::object>(error.ptr())(e.what());
      exc.attr("exit_code") = e.exit_code();
      PyErr_SetObject(error.ptr(), exc.ptr());
    }
  });

  py::class_<handcap::HandPose>(m, "HandPose", "Global pose: palm centre (tx, ty) px, scale s px/mm, rotation quaternion")
      .def(py::init<>())
      .def_readwrite("tx", &handcap::HandPose::tx)
      .def_readwrite("ty", &handcap::HandPose::ty)
      .def_readwrite("s", &handcap::HandPose::s)
      .def_readwrite("qw", &handcap::HandPose::qw)
      .def_readwrite("qx", &handcap::HandPose::qx)
      .def_readwrite("qy", &handcap::HandPose::qy)
      .def_readwrite("qz", &handcap::HandPose::qz);

  py::class_<handcap::TrackerSettings>(m, "TrackerSettings", "What Tracker.configure takes (include/handcap/handcap.hpp)")
      .def(py::init<>())
      .def_readwrite("width", &handcap::TrackerSettings::width)
      .def_readwrite("height", &handcap::TrackerSettings::height)
      .def_property(
          "keypoints",
          [](const handcap::TrackerSettings& s) {
            return s.keypoints == handcap::Keypoints::kOn ? "on" : s.keypoints == handcap::Keypoints::kInit ? "init" : "off";
          },
          [](handcap::TrackerSettings& s, const std::string& v) {
            if (v == "on") s.keypoints = handcap::Keypoints::kOn;
            else if (v == "init") s.keypoints = handcap::Keypoints::kInit;
            else if (v == "off") s.keypoints = handcap::Keypoints::kOff;
            else throw py::value_error("keypoints: '" + v + "' is not one of on, init, off");
          },
          "The hand networks: 'on' (start, pose, likelihood; RGB frames), 'init' (start and recovery), 'off'")
      .def_readwrite("lite_landmarks", &handcap::TrackerSettings::lite_landmarks)
      .def_readwrite("method", &handcap::TrackerSettings::method)
      .def_readwrite("particles", &handcap::TrackerSettings::particles)
      .def_readwrite("threads", &handcap::TrackerSettings::threads)
      .def_readwrite("seed", &handcap::TrackerSettings::seed)
      .def_readwrite("iterations", &handcap::TrackerSettings::iterations)
      .def_readwrite("refine", &handcap::TrackerSettings::refine)
      .def_readwrite("params", &handcap::TrackerSettings::params)
      .def_readwrite("hand_model", &handcap::TrackerSettings::hand_model)
      .def_readwrite("space", &handcap::TrackerSettings::space)
      .def_readwrite("has_start", &handcap::TrackerSettings::has_start)
      .def_readwrite("start_pose", &handcap::TrackerSettings::start_pose)
      .def_readwrite("start_joints_deg", &handcap::TrackerSettings::start_joints_deg);

  py::class_<PyResult>(m, "Result", "One frame's estimate")
      .def_readonly("frame", &PyResult::frame)
      .def_readonly("status", &PyResult::status, "ok, no_hand, lost, pose_failed, bad_frame, searching")
      .def_readonly("pose", &PyResult::pose, "tx, ty, s, qw, qx, qy, qz (handcap.POSE_FIELDS)")
      .def_readonly("joints", &PyResult::joints, "20 joint angles in degrees (handcap.JOINT_NAMES)")
      .def_readonly("keypoints", &PyResult::keypoints, "21 x 2 image points (u, v) in pixels")
      .def_readonly("score", &PyResult::score)
      .def_readonly("latency_ms", &PyResult::latency_ms)
      .def("__repr__", [](const PyResult& r) {
        return "<handcap.Result frame=" + std::to_string(r.frame) + " status=" + r.status + ">";
      });

  py::class_<handcap::Tracker>(m, "Tracker", "The tracker; configure() sizes it for one frame size")
      .def(py::init([](const handcap::TrackerSettings& s) {
             auto t = std::make_unique<handcap::Tracker>();
             t->configure(s);
             return t;
           }),
           py::arg("settings"))
      .def(
          "process",
          [](handcap::Tracker& t, const py::array& frame, std::uint64_t index) {
            const handcap::ImageView v = view_of(frame);
            handcap::HandResult r;
            {
              py::gil_scoped_release release;
              t.process(v, index, r);
            }
            return to_python(r);
          },
          py::arg("frame"), py::arg("index"),
          "Tracks one frame (uint8 H x W or H x W x 3 RGB of the configured size); a frame that does not match "
          "gives status 'bad_frame' with the estimate held")
      .def(
          "skip",
          [](handcap::Tracker& t, std::uint64_t index) {
            handcap::HandResult r;
            t.skip(index, r);
            return to_python(r);
          },
          py::arg("index"), "A frame that could not be read: the estimate held, status 'bad_frame'")
      .def("restart", &handcap::Tracker::restart, "Back to the configured start")
      .def_property_readonly("settings", &handcap::Tracker::settings);

  py::class_<PySource>(m, "Source", "Frames of a sequence folder or a source spec (file:, dir:, v4l2:, libcamera)")
      .def(py::init<const std::string&, bool>(), py::arg("input"), py::arg("rgb") = true)
      .def("read", &PySource::read, "(index, frame) of the next frame; frame None when it could not be decoded; None at the end")
      .def_property_readonly("width", [](PySource& s) { return s.source().width(); })
      .def_property_readonly("height", [](PySource& s) { return s.source().height(); })
      .def_property_readonly("fps", [](PySource& s) { return s.source().fps(); })
      .def_property_readonly("frame_count", [](PySource& s) { return s.source().frame_count(); })
      .def("tracker_settings", [](PySource& s) { return s.source().tracker_settings(); },
           "Settings for tracking this source (size, the sequence's hand model and start)")
      .def("__iter__", [](py::object self) { return self; })
      .def("__next__", [](PySource& s) {
        py::object item = s.read();
        if (item.is_none()) throw py::stop_iteration();
        return item;
      })
      .def("close", [](PySource& s) { s.source().close(); });
}
