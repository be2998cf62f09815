// CameraStreamSource (the libcamera consumer) against a fake CameraBackend:
// request recycling, status mapping, timeouts, a camera that disappears; and
// the real libcamera backend on this machine, which has no camera.
#include <gtest/gtest.h>

#include <algorithm>
#include <atomic>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <array>
#include <mutex>
#include <thread>

#include "platform/clock/monotonic_clock.hpp"
#include "platform/errors.hpp"
#include "platform/libcamera/camera_stream_source.hpp"
#include "platform/sources/bad_frame_reasons.hpp"
#ifdef HANDCAP_WITH_LIBCAMERA
#include "platform/libcamera/libcamera_backend.hpp"
#endif
#include "tests/unit/test_platform_alloc.hpp"
#include "tests/unit/test_yuv.hpp"

using namespace handcap;
using namespace handcap::platform;
using camera::BufferStatus;
using camera::CompletedBuffer;

namespace {

uint8_t luma(int x, int y, long long frame) { return static_cast<uint8_t>(x * 7 + y * 3 + frame * 11 + 5); }
// Chroma of the 2x2 (NV12) or 2x1 (YUYV) block at (cx, cy), far apart from each other.
uint8_t chroma_u(int cx, int cy, long long frame) { return static_cast<uint8_t>(200 - cx * 5 - cy - frame); }
uint8_t chroma_v(int cx, int cy, long long frame) { return static_cast<uint8_t>(40 + cx * 3 + cy * 2 + frame); }

// FIFO of buffer indices with fixed capacity: the fake's bookkeeping must not
// allocate inside the tests' allocation-counting windows (std::deque would).
class IndexQueue {
 public:
  bool empty() const { return count_ == 0; }
  size_t size() const { return count_; }
  void clear() { head_ = count_ = 0; }
  void push_back(int v) { slots_[(head_ + count_++) % slots_.size()] = v; }
  int front() const { return slots_[head_]; }
  void pop_front() {
    head_ = (head_ + 1) % slots_.size();
    --count_;
  }
  bool contains(int v) const {
    for (size_t i = 0; i < count_; ++i)
      if (slots_[(head_ + i) % slots_.size()] == v) return true;
    return false;
  }
  template <typename F>
  void for_each(F f) const {
    for (size_t i = 0; i < count_; ++i) f(slots_[(head_ + i) % slots_.size()]);
  }

 private:
  std::array<int, 64> slots_{};
  size_t head_ = 0, count_ = 0;
};

// A camera in memory. Requests are completed by the test (complete_next), from
// its own thread or another, like libcamera's camera manager thread.
class FakeCameraBackend final : public camera::CameraBackend {
 public:
  struct Shared {  // observations that outlive the backend (owned by the source)
    std::mutex mutex;
    IndexQueue queued;               // buffers owned by the "camera", in queue order
    std::vector<int> requeued;       // every requeue() call's buffer
    int configures = 0, starts = 0, stops = 0;
    bool gone = false;               // requeue() fails
    camera::CameraListener* listener = nullptr;
    Shared() { requeued.reserve(4096); }
  };

  FakeCameraBackend(std::shared_ptr<Shared> shared, camera::PlaneFormat format, int buffers)
      : shared_(std::move(shared)), format_(format), buffer_count_(buffers) {}

  camera::StreamSetup configure(const std::string& which, int width, int height, double fps, int,
                                const std::string&, FrameLayout layout) override {
    if (which == "absent") throw DeviceError("libcamera:absent: no such camera (found: fake0)");
    ++shared_->configures;
    camera::StreamSetup s;
    s.width = width > 0 ? width : 40;
    s.height = height > 0 ? height : 30;
    s.format = format_;
    s.stride = (format_ == camera::PlaneFormat::kGrey ? s.width : 2 * s.width) + 16;  // padded lines
    s.format_name = format_ == camera::PlaneFormat::kGrey ? "NV12" : "YUYV";
    s.fps = fps;
    s.buffer_count = buffer_count_;
    s.description = "fake0, Fake Sensor";
    // NV12: the plane-0 length is the Y plane only; the chroma follows in the same dmabuf.
    planes_.assign(static_cast<size_t>(buffer_count_), std::vector<uint8_t>(s.stride * s.height, 0xee));
    chroma_planes_.clear();
    if (layout == FrameLayout::kRgb8) {
      s.rgb = format_ == camera::PlaneFormat::kGrey   ? RgbSource::kNv12
              : format_ == camera::PlaneFormat::kYuyv ? RgbSource::kYuyv
                                                      : RgbSource::kNone;
      if (s.rgb == RgbSource::kNv12) {
        s.chroma_stride = s.stride;
        const size_t chroma_bytes = s.chroma_stride * static_cast<size_t>(s.height / 2) - chroma_cut;
        chroma_planes_.assign(static_cast<size_t>(buffer_count_), std::vector<uint8_t>(chroma_bytes, 0xee));
      }
    }
    setup_ = s;
    return s;
  }
  const uint8_t* plane(int buffer, size_t* length) const noexcept override {
    if (buffer < 0 || buffer >= buffer_count_) return nullptr;
    *length = planes_[static_cast<size_t>(buffer)].size();
    return planes_[static_cast<size_t>(buffer)].data();
  }
  const uint8_t* chroma(int buffer, size_t* length) const noexcept override {
    if (buffer < 0 || static_cast<size_t>(buffer) >= chroma_planes_.size()) return nullptr;
    *length = chroma_planes_[static_cast<size_t>(buffer)].size();
    return chroma_planes_[static_cast<size_t>(buffer)].data();
  }
  void start(camera::CameraListener* listener) override {
    std::lock_guard lock(shared_->mutex);
    ++shared_->starts;
    shared_->listener = listener;
    for (int i = 0; i < buffer_count_; ++i) shared_->queued.push_back(i);
  }
  bool requeue(int buffer) noexcept override {
    std::lock_guard lock(shared_->mutex);
    shared_->requeued.push_back(buffer);
    if (shared_->gone) return false;
    shared_->queued.push_back(buffer);
    return true;
  }
  void stop() noexcept override {
    std::lock_guard lock(shared_->mutex);
    ++shared_->stops;
    // libcamera completes pending requests as cancelled during stop().
    if (shared_->listener)
      shared_->queued.for_each(
          [&](int b) { shared_->listener->on_buffer_complete({b, BufferStatus::kCancelled, 0, 0, 0}); });
    shared_->queued.clear();
    shared_->listener = nullptr;
  }

  // Completes the oldest queued request with frame `frame` (the camera thread's job).
  bool complete_next(long long frame, BufferStatus status = BufferStatus::kOk, size_t bytes = SIZE_MAX) {
    camera::CameraListener* listener = nullptr;
    int buffer = -1;
    {
      std::lock_guard lock(shared_->mutex);
      if (shared_->queued.empty() || !shared_->listener) return false;
      buffer = shared_->queued.front();
      shared_->queued.pop_front();
      listener = shared_->listener;
    }
    auto& p = planes_[static_cast<size_t>(buffer)];
    const bool colour = setup_.rgb != RgbSource::kNone;
    for (int y = 0; y < setup_.height; ++y) {
      uint8_t* row = p.data() + static_cast<size_t>(y) * setup_.stride;
      for (int x = 0; x < setup_.width; ++x) {
        if (format_ == camera::PlaneFormat::kGrey) {
          row[x] = luma(x, y, frame);
        } else {
          row[2 * x] = luma(x, y, frame);
          row[2 * x + 1] = !colour ? 0x80 : x % 2 == 0 ? chroma_u(x / 2, y, frame) : chroma_v(x / 2, y, frame);
        }
      }
    }
    if (!chroma_planes_.empty()) {  // NV12: U, V pairs per 2x2 block
      auto& c = chroma_planes_[static_cast<size_t>(buffer)];
      for (int cy = 0; cy < setup_.height / 2; ++cy)
        for (int cx = 0; cx < setup_.width / 2; ++cx) {
          const size_t at = static_cast<size_t>(cy) * setup_.chroma_stride + 2 * static_cast<size_t>(cx);
          if (at + 1 >= c.size()) continue;  // a cut chroma plane (chroma_cut)
          c[at] = chroma_u(cx, cy, frame);
          c[at + 1] = chroma_v(cx, cy, frame);
        }
    }
    listener->on_buffer_complete(
        {buffer, status, steady_now_ns(), static_cast<uint32_t>(frame), bytes == SIZE_MAX ? p.size() : bytes});
    return true;
  }
  void disconnect() {
    camera::CameraListener* listener = nullptr;
    {
      std::lock_guard lock(shared_->mutex);
      shared_->gone = true;
      listener = shared_->listener;
    }
    if (listener) listener->on_camera_disconnected();
  }

  // Bytes the chroma planes of the next configure() lack (a short plane 1).
  size_t chroma_cut = 0;

 private:
  std::shared_ptr<Shared> shared_;
  camera::PlaneFormat format_;
  int buffer_count_;
  camera::StreamSetup setup_;
  std::vector<std::vector<uint8_t>> planes_;
  std::vector<std::vector<uint8_t>> chroma_planes_;  // NV12 in colour mode
};

struct Rig {
  std::shared_ptr<FakeCameraBackend::Shared> shared = std::make_shared<FakeCameraBackend::Shared>();
  FakeCameraBackend* fake = nullptr;  // owned by `source`
  std::unique_ptr<CameraStreamSource> source;
  SourceInfo info;
  std::vector<uint8_t> frame;
  camera::PlaneFormat fake_format = camera::PlaneFormat::kGrey;

  explicit Rig(camera::PlaneFormat format = camera::PlaneFormat::kGrey, int buffers = 4, int timeout_ms = 30,
               FrameLayout layout = FrameLayout::kGrey8, size_t chroma_cut = 0) {
    fake_format = format;
    auto backend = std::make_unique<FakeCameraBackend>(shared, format, buffers);
    fake = backend.get();
    fake->chroma_cut = chroma_cut;
    SourceOptions o;
    o.timeout_ms = timeout_ms;
    o.buffer_count = buffers;
    o.layout = layout;
    source = std::make_unique<CameraStreamSource>(std::move(backend), "", o, "libcamera:fake0");
    info = source->configure();
    source->start();
    frame.resize(info.frame_bytes());
  }
  FrameStatus read(FrameMeta& meta) { return source->read(frame.data(), meta); }
  // The largest difference of the RGB frame from the fake's YUV of frame `index`.
  int worst_rgb_error(long long index) const {
    int worst = 0;
    const bool nv12 = fake_format == camera::PlaneFormat::kGrey;
    for (int y = 0; y < info.height; ++y)
      for (int x = 0; x < info.width; ++x) {
        const int cy = nv12 ? y / 2 : y;
        const int u = chroma_u(x / 2, cy, index), v = chroma_v(x / 2, cy, index);
        for (int c = 0; c < 3; ++c)
          worst = std::max(worst, std::abs(frame[3 * (static_cast<size_t>(y) * info.width + x) + c] -
                                           test::yuv_to_rgb(luma(x, y, index), u, v, c)));
      }
    return worst;
  }
  int wrong_pixels(long long index) const {
    int wrong = 0;
    for (int y = 0; y < info.height; ++y)
      for (int x = 0; x < info.width; ++x) wrong += frame[static_cast<size_t>(y) * info.width + x] != luma(x, y, index);
    return wrong;
  }
};

}  // namespace

TEST(PlatformLibcamera, CompletedRequestsBecomeFramesAndAreRequeued) {
  for (const auto format : {camera::PlaneFormat::kGrey, camera::PlaneFormat::kYuyv}) {
    Rig rig(format);
    EXPECT_EQ(rig.info.width, 40);
    EXPECT_TRUE(rig.info.live);
    EXPECT_NE(rig.info.description.find("Fake Sensor"), std::string::npos) << rig.info.description;
    for (long long i = 0; i < 12; ++i) {
      ASSERT_TRUE(rig.fake->complete_next(i));
      FrameMeta meta;
      ASSERT_EQ(rig.read(meta), FrameStatus::kOk) << meta.reason;
      EXPECT_EQ(meta.index, i);
      EXPECT_EQ(rig.wrong_pixels(i), 0) << "frame " << i;
    }
    // Each read gave its buffer back, round robin over the same four.
    const std::vector<int> expected = {0, 1, 2, 3, 0, 1, 2, 3, 0, 1, 2, 3};
    EXPECT_EQ(rig.shared->requeued, expected);
    EXPECT_EQ(rig.shared->queued.size(), 4u);
    EXPECT_EQ(rig.shared->configures, 1);
  }
}

TEST(PlatformLibcamera, AFrameOverTheMemoryBudgetIsRefusedAndTheCameraReleased) {
  auto shared = std::make_shared<FakeCameraBackend::Shared>();
  SourceOptions o;
  o.width = 40;
  o.height = 30;
  o.max_frame_pixels = 40 * 30 - 1;
  CameraStreamSource source(std::make_unique<FakeCameraBackend>(shared, camera::PlaneFormat::kGrey, 4), "", o,
                            "libcamera:fake0");
  try {
    source.configure();
    ADD_FAILURE() << "a 40x30 stream configured under a budget of 1199 px";
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find("40x30"), std::string::npos) << e.what();
    EXPECT_NE(std::string(e.what()).find("--max-frame-pixels"), std::string::npos) << e.what();
  }
  EXPECT_EQ(shared->configures, 1);
  EXPECT_GE(shared->stops, 1);
  EXPECT_EQ(shared->starts, 0);
}

TEST(PlatformLibcamera, ReadAllocatesNothing) {
  Rig rig;
  FrameMeta meta;
  ASSERT_TRUE(rig.fake->complete_next(0));
  ASSERT_EQ(rig.read(meta), FrameStatus::kOk);
  if (!test::allocation_counting_works())
    GTEST_SKIP() << "no allocation counter in effect in this binary (see tests/unit/test_platform_alloc.hpp)";
  long long allocations = 0;
  for (long long i = 1; i < 20; ++i) {
    ASSERT_TRUE(rig.fake->complete_next(i));  // the fake's own bookkeeping may allocate: not counted
    test::begin_counting_allocations();
    const FrameStatus s = rig.read(meta);
    allocations += test::end_counting_allocations();
    ASSERT_EQ(s, FrameStatus::kOk);
  }
  EXPECT_EQ(allocations, 0);
}

TEST(PlatformLibcamera, FramesFromTheCameraThreadWakeTheReader) {
  Rig rig(camera::PlaneFormat::kGrey, 4, 2000);
  std::atomic<bool> stop{false};
  std::thread camera_thread([&] {
    for (long long i = 0; i < 30 && !stop;) {
      if (rig.fake->complete_next(i)) ++i;
      std::this_thread::yield();
    }
  });
  int ok = 0;
  for (int i = 0; i < 30; ++i) {
    FrameMeta meta;
    const FrameStatus s = rig.read(meta);
    ok += s == FrameStatus::kOk;
    if (s == FrameStatus::kOk) {
      EXPECT_EQ(rig.wrong_pixels(meta.index), 0) << meta.index;
    }
  }
  stop = true;
  camera_thread.join();
  EXPECT_EQ(ok, 30);
}

TEST(PlatformLibcamera, NoCompletionGivesTimeout) {
  Rig rig(camera::PlaneFormat::kGrey, 4, 20);
  FrameMeta meta;
  const int64_t before = steady_now_ns();
  EXPECT_EQ(rig.read(meta), FrameStatus::kTimeout);
  EXPECT_GE(steady_now_ns() - before, 19'000'000) << "read() waited the configured timeout";
  ASSERT_TRUE(rig.fake->complete_next(0));
  EXPECT_EQ(rig.read(meta), FrameStatus::kOk);
  EXPECT_EQ(rig.source->stats().timeouts, 1);
}

TEST(PlatformLibcamera, FrameErrorsAndShortBuffersAreBadFramesAndRecycled) {
  Rig rig;
  FrameMeta meta;
  ASSERT_TRUE(rig.fake->complete_next(0, BufferStatus::kError));
  EXPECT_EQ(rig.read(meta), FrameStatus::kBadFrame);
  EXPECT_EQ(std::string(meta.reason), reason::kCameraFrameError);
  ASSERT_TRUE(rig.fake->complete_next(1, BufferStatus::kOk, 100));
  EXPECT_EQ(rig.read(meta), FrameStatus::kBadFrame);
  EXPECT_EQ(std::string(meta.reason), reason::kShortBuffer);
  ASSERT_TRUE(rig.fake->complete_next(2, BufferStatus::kOk, 0));
  EXPECT_EQ(rig.read(meta), FrameStatus::kBadFrame);
  EXPECT_EQ(std::string(meta.reason), reason::kEmptyBuffer);
  ASSERT_TRUE(rig.fake->complete_next(3));
  EXPECT_EQ(rig.read(meta), FrameStatus::kOk);
  EXPECT_EQ(rig.wrong_pixels(3), 0);
  EXPECT_EQ(rig.shared->requeued.size(), 4u);
}

TEST(PlatformLibcamera, DisconnectDeliversCompletedFramesThenDeviceLostThenEnd) {
  Rig rig;
  ASSERT_TRUE(rig.fake->complete_next(0));
  ASSERT_TRUE(rig.fake->complete_next(1));
  rig.fake->disconnect();
  FrameMeta meta;
  EXPECT_EQ(rig.read(meta), FrameStatus::kOk);
  EXPECT_EQ(rig.read(meta), FrameStatus::kOk);
  EXPECT_EQ(rig.wrong_pixels(1), 0);
  EXPECT_EQ(rig.read(meta), FrameStatus::kDeviceLost);
  EXPECT_EQ(rig.read(meta), FrameStatus::kEndOfStream);
  EXPECT_EQ(rig.read(meta), FrameStatus::kEndOfStream);
  rig.source->stop();
  rig.source->stop();
  EXPECT_EQ(rig.shared->stops, 1);
}

TEST(PlatformLibcamera, CancelledRequestsWhileRunningEndTheStream) {
  Rig rig;
  FrameMeta meta;
  ASSERT_TRUE(rig.fake->complete_next(0, BufferStatus::kCancelled));
  EXPECT_EQ(rig.read(meta), FrameStatus::kDeviceLost);
  EXPECT_EQ(rig.read(meta), FrameStatus::kEndOfStream);
}

TEST(PlatformLibcamera, StopDropsTheCancelledRequests) {
  Rig rig;
  rig.source->stop();  // the fake completes its 4 queued requests as cancelled
  FrameMeta meta;
  EXPECT_EQ(rig.read(meta), FrameStatus::kEndOfStream);
  // Configure and start again: the same backend, a fresh ring.
  rig.source->configure();
  rig.source->start();
  ASSERT_TRUE(rig.fake->complete_next(7));
  EXPECT_EQ(rig.read(meta), FrameStatus::kOk);
  EXPECT_EQ(meta.index, 0);
  EXPECT_EQ(rig.wrong_pixels(7), 0);
}

TEST(PlatformLibcamera, ColourModeConvertsNv12AndYuyvToRgb) {
  for (const auto format : {camera::PlaneFormat::kGrey, camera::PlaneFormat::kYuyv}) {
    SCOPED_TRACE(format == camera::PlaneFormat::kGrey ? "NV12" : "YUYV");
    Rig rig(format, 4, 30, FrameLayout::kRgb8);
    EXPECT_EQ(rig.info.layout, FrameLayout::kRgb8);
    ASSERT_EQ(rig.frame.size(), 3u * rig.info.width * rig.info.height);
    for (long long i = 0; i < 3; ++i) {
      ASSERT_TRUE(rig.fake->complete_next(i));
      FrameMeta meta;
      ASSERT_EQ(rig.read(meta), FrameStatus::kOk) << meta.reason;
      EXPECT_LE(rig.worst_rgb_error(i), 1) << "frame " << i;
    }
    // The conversion writes into the caller's frame: nothing allocated per frame.
    test::begin_counting_allocations();
    int ok = 0;
    for (long long i = 0; i < 8; ++i) {
      FrameMeta meta;
      ok += rig.fake->complete_next(i) && rig.read(meta) == FrameStatus::kOk;
    }
    const long long allocations = test::end_counting_allocations();
    EXPECT_EQ(ok, 8);
    test::expect_no_allocations(allocations, "the colour path allocated");
    // Bad frames stay bad frames, and the next frame is good.
    FrameMeta meta;
    ASSERT_TRUE(rig.fake->complete_next(3, BufferStatus::kError));
    EXPECT_EQ(rig.read(meta), FrameStatus::kBadFrame);
    ASSERT_TRUE(rig.fake->complete_next(4, BufferStatus::kOk, 10));
    EXPECT_EQ(rig.read(meta), FrameStatus::kBadFrame);
    EXPECT_STREQ(meta.reason, reason::kShortBuffer);
    ASSERT_TRUE(rig.fake->complete_next(5));
    EXPECT_EQ(rig.read(meta), FrameStatus::kOk) << meta.reason;
    EXPECT_LE(rig.worst_rgb_error(5), 1);
  }
  // A chroma plane shorter than the frame needs is a short buffer, not a read
  // past its end (the fake's lines carry 16 bytes of padding: 17 cut the last pixels).
  Rig cut(camera::PlaneFormat::kGrey, 4, 30, FrameLayout::kRgb8, /*chroma_cut=*/17);
  ASSERT_TRUE(cut.fake->complete_next(0));
  FrameMeta meta;
  EXPECT_EQ(cut.read(meta), FrameStatus::kBadFrame);
  EXPECT_STREQ(meta.reason, reason::kShortBuffer);
  // A layout without an RGB conversion is refused at configure().
  auto shared = std::make_shared<FakeCameraBackend::Shared>();
  SourceOptions o;
  o.layout = FrameLayout::kRgb8;
  CameraStreamSource uyvy(std::make_unique<FakeCameraBackend>(shared, camera::PlaneFormat::kUyvy, 4), "", o,
                          "libcamera:fake0");
  EXPECT_THROW(uyvy.configure(), DeviceError);
}

#ifdef HANDCAP_WITH_LIBCAMERA
// This machine (and CI) has no camera: the real backend says so in one line.
TEST(PlatformLibcamera, RealBackendWithoutCameraNamesWhatIsMissing) {
  if (!camera::list_libcamera_cameras().empty()) GTEST_SKIP() << "a camera is attached";
  try {
    open_source("libcamera");
    ADD_FAILURE() << "open_source(\"libcamera\") succeeded without a camera";
  } catch (const DeviceError& e) {
    EXPECT_STREQ(e.what(), "libcamera: no cameras found");
  }
  try {
    open_source("libcamera:/base/soc/i2c0mux/i2c@1/imx219@10");
    ADD_FAILURE() << "a camera id was accepted without a camera";
  } catch (const DeviceError& e) {
    EXPECT_STREQ(e.what(), "libcamera: no cameras found");
  }
  // The backend itself, as configure() would use it.
  auto backend = camera::make_libcamera_backend();
  EXPECT_THROW(backend->configure("", 640, 480, 30, 4, "", FrameLayout::kGrey8), DeviceError);
}
#endif
