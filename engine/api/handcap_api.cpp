// The public API (include/handcap/handcap.hpp) over the engine: Tracker is a
// SequentialTracker (engine/tracker/track_loop.hpp) with its settings made by
// TrackerConfig, as `handcap track` makes them; Source is the program's
// TrackInput. Internal exceptions become handcap::Error at this boundary.
#include "handcap/handcap.hpp"

#include <chrono>
#include <cstring>
#include <exception>
#include <memory>
#include <optional>

#include "engine/io/format_error.hpp"
#include "engine/io/hand_json.hpp"
#include "engine/model/hand_model.hpp"
#include "engine/space/configuration_space.hpp"
#include "engine/tracker/track_input.hpp"
#include "engine/tracker/track_loop.hpp"
#include "engine/tracker/tracker_config.hpp"
#include "platform/clock/monotonic_clock.hpp"
#include "platform/errors.hpp"
#include "platform/image/image_codecs.hpp"

namespace handcap {
namespace {

static_assert(kJointCount == kJoints && kKeypointCount == kKeypoints);
static_assert(static_cast<int>(HandStatus::kOk) == static_cast<int>(TrackStatus::kOk) &&
              static_cast<int>(HandStatus::kNoHand) == static_cast<int>(TrackStatus::kNoHand) &&
              static_cast<int>(HandStatus::kLost) == static_cast<int>(TrackStatus::kLost) &&
              static_cast<int>(HandStatus::kPoseFailed) == static_cast<int>(TrackStatus::kPoseFailed) &&
              static_cast<int>(HandStatus::kBadFrame) == static_cast<int>(TrackStatus::kBadFrame) &&
              static_cast<int>(HandStatus::kSearching) == static_cast<int>(TrackStatus::kSearching));

// Runs `f`, turning what it throws into handcap::Error.
template <class F>
void at_boundary(F&& f) {
  try {
    f();
  } catch (const Error&) {
    throw;
  } catch (const InputError& e) {
    throw Error(Error::Kind::kInput, e.what());
  } catch (const DeviceError& e) {
    throw Error(Error::Kind::kDevice, e.what());
  } catch (const OutputError& e) {
    throw Error(Error::Kind::kOutput, e.what());
  } catch (const std::bad_alloc&) {
    throw Error(Error::Kind::kInternal, "out of memory");
  } catch (const std::exception& e) {
    throw Error(Error::Kind::kInternal, e.what());
  }
}

Pose to_pose(const HandPose& p) {
  Pose pose;
  pose.tx = p.tx;
  pose.ty = p.ty;
  pose.s = p.s;
  pose.R = rotation_from_quaternion(Eigen::Quaterniond(p.qw, p.qx, p.qy, p.qz));
  return pose;
}

HandPose to_hand_pose(const Pose& pose) noexcept {
  const Eigen::Quaterniond q = quaternion_from_rotation(pose.R);
  return {pose.tx, pose.ty, pose.s, q.w(), q.x(), q.y(), q.z()};
}

void to_result(const FrameResult& r, double latency_ms, HandResult& out) noexcept {
  out.frame = r.frame;
  out.status = static_cast<HandStatus>(static_cast<int>(r.status));
  out.pose = to_hand_pose(r.pose);
  for (int j = 0; j < kJoints; ++j) out.joints_deg[static_cast<size_t>(j)] = r.joints[static_cast<size_t>(j)];
  for (int k = 0; k < kKeypoints; ++k)
    out.keypoints_px[static_cast<size_t>(k)] = {r.keypoints[static_cast<size_t>(k)].x(),
                                                r.keypoints[static_cast<size_t>(k)].y()};
  out.score = r.score;
  out.latency_ms = latency_ms;
}

int channels(PixelFormat f) noexcept { return f == PixelFormat::kRgb8 ? 3 : 1; }

}  // namespace

Error::Error(Kind kind, const std::string& what) : std::runtime_error(what), kind_(kind) {}

int Error::exit_code() const noexcept {
  switch (kind_) {
    case Kind::kInput: return exit_code::kInput;
    case Kind::kDevice: return exit_code::kDevice;
    case Kind::kOutput: return exit_code::kOutput;
    case Kind::kInternal: break;
  }
  return exit_code::kFailure;
}

const char* to_string(HandStatus status) noexcept {
  const int s = static_cast<int>(status);
  if (s < 0 || s > static_cast<int>(HandStatus::kSearching)) return "?";
  return status_text(static_cast<TrackStatus>(s));
}

const char* joint_name(int joint) noexcept {
  if (joint < 0 || joint >= kJoints) return nullptr;
  return kJointColumns[static_cast<size_t>(joint)].data();  // the names are NUL-terminated literals
}

const char* version() noexcept { return HANDCAP_VERSION_STRING; }

// ---------------------------------------------------------------- Tracker

struct Tracker::Impl {
  TrackerSettings settings;
  std::shared_ptr<space::ConfigurationSpace> space;  // loaded from settings.space, else the shipped one
  HandModel model;
  SequentialTracker tracker;
  FrameResult result;
};

Tracker::Tracker() = default;
Tracker::~Tracker() = default;
Tracker::Tracker(Tracker&&) noexcept = default;
Tracker& Tracker::operator=(Tracker&&) noexcept = default;

void Tracker::configure(const TrackerSettings& s) {
  at_boundary([&] {
    check_frame_sides("tracker settings", s.width, s.height);
    const int use = static_cast<int>(s.keypoints);
    if (use < 0 || use > static_cast<int>(Keypoints::kOn)) throw InputError("keypoints: not kOff, kInit or kOn");
    auto impl = std::make_unique<Impl>();
    impl->settings = s;
    TrackerConfig config;
    config.method = s.method;
    config.particles = s.particles;
    config.threads = s.threads;
    config.seed = s.seed;
    config.iterations = s.iterations;
    config.no_refine = !s.refine;
    config.params = s.params;
    TrackOptions options;
    config.apply(options);
    options.keypoints = s.keypoints == Keypoints::kOn     ? KeypointUse::kFull
                        : s.keypoints == Keypoints::kInit ? KeypointUse::kInit
                                                          : KeypointUse::kOff;
    options.landmarker.lite = s.lite_landmarks;
    impl->model = s.hand_model.empty() ? default_hand_model() : read_hand_json(s.hand_model);
    if (!s.space.empty()) impl->space = std::make_shared<space::ConfigurationSpace>(space::read_space_json(s.space));
    std::optional<PoseRecord> start;
    if (s.has_start) {
      PoseRecord row;
      row.pose = to_pose(s.start_pose);
      for (int j = 0; j < kJoints; ++j) row.joints[static_cast<size_t>(j)] = s.start_joints_deg[static_cast<size_t>(j)];
      check_pose_in_view(row, impl->model, s.width, s.height, "start pose");
      start = row;
    }
    impl->tracker.configure(impl->model, impl->space ? *impl->space : space::default_space(), s.width, s.height,
                            options, start);
    impl_ = std::move(impl);
  });
}

bool Tracker::configured() const noexcept { return impl_ != nullptr; }

const TrackerSettings& Tracker::settings() const noexcept {
  static const TrackerSettings kNone{};
  return impl_ ? impl_->settings : kNone;
}

bool Tracker::process(const ImageView& f, std::uint64_t index, HandResult& out) noexcept {
  const int fmt = static_cast<int>(f.format);
  const bool format_ok = fmt == 0 || fmt == 1;
  const bool fits = impl_ && format_ok && f.data != nullptr && f.width == impl_->settings.width &&
                    f.height == impl_->settings.height &&
                    f.stride >= static_cast<std::ptrdiff_t>(f.width) * channels(f.format) &&
                    (!impl_->tracker.colour_input() || f.format == PixelFormat::kRgb8);
  if (!fits) {
    skip(index, out);
    return false;
  }
  const int64_t start = platform::steady_now_ns();
  const int w = f.width, h = f.height;
  const bool colour = impl_->tracker.colour_input();
  uint8_t* dst = impl_->tracker.input();
  const size_t row_bytes = static_cast<size_t>(w) * (colour ? 3 : 1);
  for (int y = 0; y < h; ++y) {
    const uint8_t* src = f.data + static_cast<std::ptrdiff_t>(y) * f.stride;
    if (!colour && f.format == PixelFormat::kRgb8)
      platform::image::rgb_to_grey(src, w, 1, dst + static_cast<size_t>(y) * row_bytes);
    else
      std::memcpy(dst + static_cast<size_t>(y) * row_bytes, src, row_bytes);
  }
  impl_->tracker.process(index, impl_->result);
  to_result(impl_->result, (platform::steady_now_ns() - start) * 1e-6, out);
  return true;
}

void Tracker::skip(std::uint64_t index, HandResult& out) noexcept {
  if (!impl_) {
    out = HandResult{};
    out.frame = index;
    out.status = HandStatus::kBadFrame;
    return;
  }
  const int64_t start = platform::steady_now_ns();
  impl_->tracker.hold(index, impl_->result);
  to_result(impl_->result, (platform::steady_now_ns() - start) * 1e-6, out);
}

void Tracker::restart() noexcept {
  if (impl_) impl_->tracker.restart();
}

// ----------------------------------------------------------------- Source

struct Source::Impl {
  TrackInput input;
  std::vector<uint8_t> buffer;  // one frame, sized in open()
  PixelFormat format = PixelFormat::kRgb8;
};

Source::Source() = default;
Source::~Source() { close(); }
Source::Source(Source&&) noexcept = default;
Source& Source::operator=(Source&& other) noexcept {
  if (this != &other) {
    close();
    impl_ = std::move(other.impl_);
  }
  return *this;
}

void Source::open(const std::string& spec, PixelFormat format) {
  close();
  at_boundary([&] {
    const int fmt = static_cast<int>(format);
    if (fmt != 0 && fmt != 1) throw InputError("pixel format: not kGrey8 or kRgb8");
    auto impl = std::make_unique<Impl>();
    platform::SourceOptions options;
    options.layout = format == PixelFormat::kRgb8 ? platform::FrameLayout::kRgb8 : platform::FrameLayout::kGrey8;
    impl->input = open_track_input(spec, "", "", options);
    impl->format = format;
    impl->buffer.assign(impl->input.info.frame_bytes(), 0);
    impl->input.source->start();
    impl_ = std::move(impl);  // set only once started: close() stops every open source
  });
}

bool Source::is_open() const noexcept { return impl_ != nullptr; }
int Source::width() const noexcept { return impl_ ? impl_->input.info.width : 0; }
int Source::height() const noexcept { return impl_ ? impl_->input.info.height : 0; }
double Source::fps() const noexcept { return impl_ ? impl_->input.info.fps : 0.0; }
long long Source::frame_count() const noexcept { return impl_ ? impl_->input.info.frame_count : -1; }

TrackerSettings Source::tracker_settings() const {
  TrackerSettings s;
  if (!impl_) throw Error(Error::Kind::kInput, "source: not open");
  const TrackInput& in = impl_->input;
  s.width = in.info.width;
  s.height = in.info.height;
  s.hand_model = in.hand_path;
  // The networks see colour: a grey source gets the paper's tracker alone.
  s.keypoints = (impl_->format == PixelFormat::kRgb8 && default_keypoint_use(in) == KeypointUse::kFull)
                    ? Keypoints::kOn
                    : Keypoints::kOff;
  if (in.init) {
    s.has_start = true;
    s.start_pose = to_hand_pose(in.init->pose);
    for (int j = 0; j < kJoints; ++j) s.start_joints_deg[static_cast<size_t>(j)] = in.init->joints[static_cast<size_t>(j)];
  }
  return s;
}

ReadStatus Source::read(Frame& frame) noexcept {
  if (!impl_) return ReadStatus::kEnd;
  platform::FrameMeta meta;
  const platform::FrameStatus st = impl_->input.source->read(impl_->buffer.data(), meta);
  frame.index = static_cast<std::uint64_t>(meta.index < 0 ? 0 : meta.index);
  switch (st) {
    case platform::FrameStatus::kOk: {
      const int w = impl_->input.info.width;
      frame.image = {impl_->buffer.data(), w, impl_->input.info.height,
                     static_cast<std::ptrdiff_t>(w) * channels(impl_->format), impl_->format};
      return ReadStatus::kFrame;
    }
    case platform::FrameStatus::kBadFrame: return ReadStatus::kBadFrame;
    case platform::FrameStatus::kTimeout: return ReadStatus::kTimeout;
    case platform::FrameStatus::kDeviceLost: return ReadStatus::kDeviceLost;
    case platform::FrameStatus::kEndOfStream: break;
  }
  return ReadStatus::kEnd;
}

void Source::close() noexcept {
  if (impl_) impl_->input.source->stop();
  impl_.reset();
}

}  // namespace handcap
