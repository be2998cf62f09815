// handcap's public C++ API: hand motion capture from a single camera (Lin, Wu
// & Huang, "Capturing Human Hand Motion in Image Sequences"). Per frame: the
// hand's global pose, its 20 finger joint angles and its 21 keypoints.
//
//   handcap::Source source;
//   source.open("seq/", handcap::PixelFormat::kRgb8);     // or "file:clip.mp4", "v4l2:/dev/video0"
//   handcap::Tracker tracker;
//   tracker.configure(source.tracker_settings());        // size, start state, hand model
//   handcap::Frame frame;
//   handcap::HandResult result;
//   while (source.read(frame) != handcap::ReadStatus::kEnd)
//     if (tracker.process(frame, result)) use(result);
//
// Contracts:
// - configure() and open() size every buffer and throw handcap::Error; read()
//   and process() allocate nothing after the first frame, never throw and
//   return a status.
// - Results depend on the frames, the settings and the seed only, not on the
//   thread count; they are those of `handcap track --sequential` with the
//   same settings (the program's pipelined path reproduces them too).
// - A Tracker or Source is used by one thread at a time; distinct objects are
//   independent. Frames pushed by the caller are copied: the caller's buffer
//   is free again when process() returns.
// Nothing here includes a third-party header: the library links its own
// dependencies privately (libhandcap.so).
#pragma once

#include <array>
#include <cstddef>
#include <cstdint>
#include <memory>
#include <stdexcept>
#include <string>
#include <vector>

#include "handcap/version.hpp"

#if defined(_WIN32)
#define HANDCAP_API
#else
#define HANDCAP_API __attribute__((visibility("default")))
#endif

namespace handcap {

inline constexpr int kJointCount = 20;     // 5 fingers x (flex1, abd, flex2, flex3), section 2 of the paper
inline constexpr int kKeypointCount = 21;  // wrist, then 4 per finger from thumb to little (MediaPipe's order)

// Why configure() or open() refused. what() is one line naming the input
// ("seq/hand.json: line 3: ..."); exit_code() is the code `handcap` exits
// with for it (README, "Exit codes").
class HANDCAP_API Error : public std::runtime_error {
 public:
  enum class Kind { kInput, kDevice, kOutput, kInternal };
  Error(Kind kind, const std::string& what);
  Kind kind() const noexcept { return kind_; }
  int exit_code() const noexcept;  // 3, 4, 5, 1

 private:
  Kind kind_;
};

// The pose CSV's status column (formats.md section 3).
enum class HandStatus : int {
  kOk = 0,
  kNoHand = 1,      // the frame shows no hand
  kLost = 2,        // the estimate does not explain the frame; tracking goes on
  kPoseFailed = 3,  // the palm pose could not be determined; pose held
  kBadFrame = 4,    // the frame could not be read or does not match configure(); estimate held
  kSearching = 5,   // automatic start: no hand found yet
};
HANDCAP_API const char* to_string(HandStatus status) noexcept;  // "ok", "no_hand", ...
// The pose CSV column of joint `joint` in [0, kJointCount) ("thumb_cmc_flex",
// ...); nullptr out of range.
HANDCAP_API const char* joint_name(int joint) noexcept;

// The hand's global pose (formats.md section 3): image point of the palm
// centre (tx, ty) in pixels, scale s in pixels per millimetre, rotation hand
// -> camera as a unit quaternion (w first, w >= 0). Weak perspective:
// (u, v) = s * (R X).xy + (tx, ty).
struct HandPose {
  double tx = 0, ty = 0, s = 1;
  double qw = 1, qx = 0, qy = 0, qz = 0;
};

struct HandResult {
  std::uint64_t frame = 0;  // the frame's index in its source
  HandStatus status = HandStatus::kSearching;
  HandPose pose;
  std::array<double, kJointCount> joints_deg{};               // joint_name(i) order, degrees
  std::array<std::array<double, 2>, kKeypointCount> keypoints_px{};  // (u, v) of the model's keypoints
  double score = 0;       // silhouette IoU of the estimate, in [0, 1]
  double latency_ms = 0;  // time process() took for this frame
};

enum class PixelFormat : int { kGrey8 = 0, kRgb8 = 1 };

// A frame the caller owns: `height` rows of `width` pixels, `stride` bytes
// from one row to the next (>= width * channels), 1 byte per channel.
struct ImageView {
  const std::uint8_t* data = nullptr;
  int width = 0, height = 0;
  std::ptrdiff_t stride = 0;
  PixelFormat format = PixelFormat::kGrey8;
};

// A frame a Source read into its own buffer: `image` stays valid until the
// next read() or close().
struct Frame {
  ImageView image;
  std::uint64_t index = 0;  // position in the source (the CSV's frame column)
};

// What the learned hand networks (MediaPipe Hands' palm detector and landmark
// model, run in process) do for the tracker.
enum class Keypoints : int {
  kOff = 0,   // the paper's tracker alone: edges and silhouette
  kInit = 1,  // keypoints start and recover the tracker; tracking on the image terms
  kOn = 2,    // start, palm pose and likelihood (needs kRgb8 frames)
};

struct TrackerSettings {
  int width = 0, height = 0;  // every frame's size, in [16, 8192]
  Keypoints keypoints = Keypoints::kOn;
  bool lite_landmarks = false;  // the lite landmark network (faster, less accurate)
  std::string method = "manifold";  // manifold (the paper's), condensation, random
  int particles = 0;                // 0: the method's default
  int threads = 2;                  // particle-weighting threads, [1, 256]
  std::uint64_t seed = 1;
  int iterations = 2;               // divide-and-conquer passes per frame, [1, 8]
  bool refine = true;               // joint-space refinement after the filter
  std::vector<std::string> params;  // NAME=VALUE, as `handcap params` lists them
  std::string hand_model;           // hand.json path; empty: the built-in hand
  std::string space;                // space.json path; empty: the shipped configuration space
  // A known start (the hand's state on the first frame, as init.csv gives
  // it); without one the tracker searches for the hand.
  bool has_start = false;
  HandPose start_pose;
  std::array<double, kJointCount> start_joints_deg{};
};

class HANDCAP_API Tracker {
 public:
  Tracker();
  ~Tracker();
  Tracker(Tracker&&) noexcept;
  Tracker& operator=(Tracker&&) noexcept;
  Tracker(const Tracker&) = delete;
  Tracker& operator=(const Tracker&) = delete;

  // Loads the hand model and configuration space, checks every setting and
  // sizes every buffer. Throws Error (kInput for a bad setting or file).
  void configure(const TrackerSettings& settings);
  bool configured() const noexcept;
  const TrackerSettings& settings() const noexcept;

  // Tracks one frame of the configured size: kRgb8 when keypoints are not
  // kOff, else kGrey8 or kRgb8 (made grey with OpenCV's BGR2GRAY weights on
  // R, G, B). `index` is written to out.frame. A frame of another size or
  // format, a null pointer or a short stride gives out.status = kBadFrame
  // with the estimate held, and false. True otherwise (whatever the status).
  bool process(const ImageView& frame, std::uint64_t index, HandResult& out) noexcept;
  bool process(const Frame& frame, HandResult& out) noexcept { return process(frame.image, frame.index, out); }
  // A frame that could not be read: the estimate is held, out.status = kBadFrame.
  void skip(std::uint64_t index, HandResult& out) noexcept;
  // Back to the configured start (the known state, or searching).
  void restart() noexcept;

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

enum class ReadStatus : int {
  kFrame = 0,       // `frame` holds the next frame
  kBadFrame = 1,    // a frame that could not be decoded; frame.index says which (pass it to Tracker::skip)
  kTimeout = 2,     // a live source gave no frame in time; read again
  kEnd = 3,         // end of the sequence or file
  kDeviceLost = 4,  // the camera went away
};

class HANDCAP_API Source {
 public:
  Source();
  ~Source();
  Source(Source&&) noexcept;
  Source& operator=(Source&&) noexcept;
  Source(const Source&) = delete;
  Source& operator=(const Source&) = delete;

  // `input` as `handcap track` takes it: a sequence folder (sequence.json,
  // formats.md) or a source spec ("dir:frames/%04d.png", "file:clip.mp4",
  // "v4l2:/dev/video0", "libcamera"). Frames are delivered in `format`.
  // Starts the source. Throws Error (kInput, kDevice).
  void open(const std::string& input, PixelFormat format = PixelFormat::kRgb8);
  bool is_open() const noexcept;
  int width() const noexcept;
  int height() const noexcept;
  double fps() const noexcept;            // 0 when unknown
  long long frame_count() const noexcept;  // -1 when unknown (cameras)
  // Settings for tracking this source: its frame size, the sequence's hand
  // model and start state when it has them, keypoints kOn for an RGB source
  // without a start and kOff otherwise (as `handcap track --keypoints auto`).
  TrackerSettings tracker_settings() const;

  ReadStatus read(Frame& frame) noexcept;
  void close() noexcept;

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

// "0.1.0": the library's version (the header's is HANDCAP_VERSION_STRING).
HANDCAP_API const char* version() noexcept;

}  // namespace handcap
