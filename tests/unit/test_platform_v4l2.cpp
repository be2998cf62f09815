// The V4L2 source runs its real code path (negotiation, mmap buffers, QBUF/
// DQBUF recycling, poll timeouts, disconnects) against a fake device behind
// the V4l2Io interface; one hardware test uses /dev/video0 when it exists.
#include <gtest/gtest.h>

#include <algorithm>
#include <array>
#include <cerrno>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <filesystem>
#include <map>
#include <new>
#include <set>

#include <linux/videodev2.h>
#include <sys/mman.h>

#include <nlohmann/json.hpp>
#include <opencv2/core.hpp>
#include <opencv2/imgproc.hpp>

#include "platform/clock/monotonic_clock.hpp"
#include "platform/errors.hpp"
#include "platform/image/image_files.hpp"
#include "platform/sources/bad_frame_reasons.hpp"
#include "platform/v4l2/v4l2_devices.hpp"
#include "platform/v4l2/v4l2_source.hpp"
#include "tests/support/test_support.hpp"
#include "tests/unit/test_platform_alloc.hpp"
#include "tests/unit/test_yuv.hpp"

// ---- allocation counting (see test_platform_alloc.hpp) ---------------------
namespace {
thread_local bool g_counting = false;
thread_local long long g_allocations = 0;
uint64_t g_exported_start = 0;
bool g_use_exported = false;
}  // namespace

__attribute__((weak)) void* operator new(std::size_t size) {
  if (g_counting) ++g_allocations;
  if (void* p = std::malloc(size ? size : 1)) return p;
  throw std::bad_alloc();
}
__attribute__((weak)) void* operator new[](std::size_t size) {
  if (g_counting) ++g_allocations;
  if (void* p = std::malloc(size ? size : 1)) return p;
  throw std::bad_alloc();
}
// The matching deletes (malloc'ed memory goes back with free, also under ASan).
__attribute__((weak)) void operator delete(void* p) noexcept { std::free(p); }
__attribute__((weak)) void operator delete[](void* p) noexcept { std::free(p); }
__attribute__((weak)) void operator delete(void* p, std::size_t) noexcept { std::free(p); }
__attribute__((weak)) void operator delete[](void* p, std::size_t) noexcept { std::free(p); }
// The nothrow forms too (std::get_temporary_buffer uses them), so that every
// new of the binary pairs with these deletes.
__attribute__((weak)) void* operator new(std::size_t size, const std::nothrow_t&) noexcept {
  if (g_counting) ++g_allocations;
  return std::malloc(size ? size : 1);
}
__attribute__((weak)) void* operator new[](std::size_t size, const std::nothrow_t&) noexcept {
  if (g_counting) ++g_allocations;
  return std::malloc(size ? size : 1);
}
__attribute__((weak)) void operator delete(void* p, const std::nothrow_t&) noexcept { std::free(p); }
__attribute__((weak)) void operator delete[](void* p, const std::nothrow_t&) noexcept { std::free(p); }

namespace handcap::test {
namespace {
void* volatile g_probe_sink = nullptr;  // keeps the probe allocation from being elided
bool own_counter_works() {
  g_allocations = 0;
  g_counting = true;
  auto* probe = new int(1);
  g_probe_sink = probe;
  g_counting = false;
  delete probe;
  return g_allocations == 1;
}
}  // namespace

bool allocation_counting_works() {
  static const bool own = own_counter_works();
  g_use_exported = !own && handcap_test_allocation_count != nullptr;
  return own || g_use_exported;
}
void begin_counting_allocations() {
  allocation_counting_works();
  if (g_use_exported) g_exported_start = handcap_test_allocation_count();
  g_allocations = 0;
  g_counting = true;
}
long long end_counting_allocations() {
  g_counting = false;
  if (g_use_exported) return static_cast<long long>(handcap_test_allocation_count() - g_exported_start);
  return g_allocations;
}
void expect_no_allocations(long long allocations, const char* what) {
  if (allocation_counting_works()) {
    EXPECT_EQ(allocations, 0) << what;
  } else {
    std::printf("[   NOTE   ] allocation count not checked: no counter in effect (test_platform_alloc.hpp)\n");
  }
}
}  // namespace handcap::test

using namespace handcap;
using namespace handcap::platform;

namespace {

// Luma of synthetic frame `frame` at (x, y): every pixel of every frame differs
// from its neighbours, so a wrong stride, offset or buffer shows.
uint8_t luma(int x, int y, long long frame) { return static_cast<uint8_t>(x * 3 + y * 5 + frame * 7 + 1); }

// The chroma byte the fake stores beside pixel x's luma in packed 4:2:2: the
// first chroma of a pixel pair (x even) and the second far apart, so a
// conversion that swaps U and V shows.
uint8_t chroma_byte(int x, uint8_t y) { return static_cast<uint8_t>(x % 2 == 0 ? 255 - y : y / 3 + 40); }

// A BGR frame (MJPEG in colour): channels varying apart.
cv::Mat colour_frame(int w, int h, long long frame) {
  cv::Mat m(h, w, CV_8UC3);
  for (int y = 0; y < h; ++y)
    for (int x = 0; x < w; ++x)
      m.at<cv::Vec3b>(y, x) = cv::Vec3b(static_cast<uint8_t>(220 - 2 * x), static_cast<uint8_t>(40 + 3 * y + frame),
                                        static_cast<uint8_t>(30 + 2 * x + y));
  return m;
}

// FIFO of buffer indices with fixed capacity: the fake's bookkeeping must not
// allocate inside the tests' allocation-counting windows (std::deque would).
class IndexQueue {
 public:
  bool empty() const { return count_ == 0; }
  size_t size() const { return count_; }
  void clear() { head_ = count_ = 0; }
  void push_back(uint32_t v) { slots_[(head_ + count_++) % slots_.size()] = v; }
  uint32_t front() const { return slots_[head_]; }
  void pop_front() {
    head_ = (head_ + 1) % slots_.size();
    --count_;
  }
  bool contains(uint32_t v) const {
    for (size_t i = 0; i < count_; ++i)
      if (slots_[(head_ + i) % slots_.size()] == v) return true;
    return false;
  }
  template <typename F>
  void for_each(F f) const {
    for (size_t i = 0; i < count_; ++i) f(slots_[(head_ + i) % slots_.size()]);
  }

 private:
  std::array<uint32_t, 64> slots_{};
  size_t head_ = 0, count_ = 0;
};

// A V4L2 capture device in memory. Behaves like a driver for the calls the
// source makes; failure modes (stall, disconnect, corrupt buffers) are set by
// the test.
class FakeV4l2Device final : public V4l2Io {
 public:
  static constexpr int kFd = 1234;
  static constexpr size_t kPage = 4096;

  std::string path = "/dev/fake0";
  std::vector<uint32_t> formats = {V4L2_PIX_FMT_YUYV};
  int width = 64, height = 48;
  int stride_padding = 0;       // extra bytes per line
  uint32_t max_buffers = 8;
  long long disconnect_after = -1;  // frames delivered before the device vanishes
  bool stalled = false;
  std::set<long long> error_flag_frames;  // V4L2_BUF_FLAG_ERROR
  std::set<long long> short_frames;       // bytesused too small
  std::set<long long> corrupt_jpeg_frames;
  bool colour_jpeg = false;  // MJPEG frames of colour_frame() instead of grey ones

  // Observations.
  std::map<unsigned long, int> ioctl_calls;
  int mmaps = 0, munmaps = 0, opens = 0, closes = 0;
  int last_poll_timeout = -2;
  long long produced = 0;
  std::vector<uint32_t> dequeued_indices;
  uint32_t active_format = 0;
  bool streaming = false;
  bool disconnected = false;

  FakeV4l2Device() {
    dequeued_indices.reserve(4096);
    for (unsigned long r : {VIDIOC_QUERYCAP, VIDIOC_ENUM_FMT, VIDIOC_ENUM_FRAMESIZES, VIDIOC_G_FMT, VIDIOC_S_FMT,
                            VIDIOC_G_PARM, VIDIOC_S_PARM, VIDIOC_REQBUFS, VIDIOC_QUERYBUF, VIDIOC_QBUF, VIDIOC_DQBUF,
                            VIDIOC_STREAMON, VIDIOC_STREAMOFF})
      ioctl_calls[r] = 0;
  }

  int open(const char* p, int) override {
    if (path != p) {
      errno = ENOENT;
      return -1;
    }
    ++opens;
    return kFd;
  }
  int close(int fd) override {
    if (fd != kFd) {
      errno = EBADF;
      return -1;
    }
    ++closes;
    return 0;
  }

  int ioctl(int fd, unsigned long request, void* arg) override {
    ++ioctl_calls[request];
    if (fd != kFd) return fail(EBADF);
    if (disconnected) return fail(ENODEV);
    switch (request) {
      case VIDIOC_QUERYCAP: {
        auto* cap = static_cast<v4l2_capability*>(arg);
        *cap = v4l2_capability{};
        std::strcpy(reinterpret_cast<char*>(cap->driver), "fakecam");
        std::strcpy(reinterpret_cast<char*>(cap->card), "Fake Camera");
        std::strcpy(reinterpret_cast<char*>(cap->bus_info), "platform:fake");
        cap->device_caps = V4L2_CAP_VIDEO_CAPTURE | V4L2_CAP_STREAMING;
        cap->capabilities = cap->device_caps | V4L2_CAP_DEVICE_CAPS;
        return 0;
      }
      case VIDIOC_ENUM_FMT: {
        auto* d = static_cast<v4l2_fmtdesc*>(arg);
        if (d->type != V4L2_BUF_TYPE_VIDEO_CAPTURE || d->index >= formats.size()) return fail(EINVAL);
        d->pixelformat = formats[d->index];
        std::snprintf(reinterpret_cast<char*>(d->description), sizeof d->description, "format %u", d->index);
        return 0;
      }
      case VIDIOC_ENUM_FRAMESIZES: {
        auto* s = static_cast<v4l2_frmsizeenum*>(arg);
        if (s->index >= 2) return fail(EINVAL);
        s->type = V4L2_FRMSIZE_TYPE_DISCRETE;
        s->discrete.width = s->index == 0 ? 64 : 32;
        s->discrete.height = s->index == 0 ? 48 : 24;
        return 0;
      }
      case VIDIOC_G_FMT: {
        auto* f = static_cast<v4l2_format*>(arg);
        fill_format(*f, active_format ? active_format : formats.front());
        return 0;
      }
      case VIDIOC_S_FMT: {
        auto* f = static_cast<v4l2_format*>(arg);
        if (streaming || !buffers.empty()) return fail(EBUSY);
        uint32_t want = f->fmt.pix.pixelformat;
        if (std::find(formats.begin(), formats.end(), want) == formats.end()) want = formats.front();
        // The fake supports 64x48 and 32x24; anything else becomes 64x48.
        if (!(f->fmt.pix.width == 32 && f->fmt.pix.height == 24)) {
          width = 64;
          height = 48;
        } else {
          width = 32;
          height = 24;
        }
        active_format = want;
        fill_format(*f, want);
        return 0;
      }
      case VIDIOC_G_PARM:
      case VIDIOC_S_PARM: {
        auto* p = static_cast<v4l2_streamparm*>(arg);
        if (request == VIDIOC_S_PARM) fps_den = p->parm.capture.timeperframe.denominator, fps_num = p->parm.capture.timeperframe.numerator;
        p->parm.capture.capability = V4L2_CAP_TIMEPERFRAME;
        p->parm.capture.timeperframe.numerator = fps_num;
        p->parm.capture.timeperframe.denominator = fps_den;
        return 0;
      }
      case VIDIOC_REQBUFS: {
        auto* r = static_cast<v4l2_requestbuffers*>(arg);
        if (r->memory != V4L2_MEMORY_MMAP) return fail(EINVAL);
        if (streaming) return fail(EBUSY);
        buffers.clear();
        queue.clear();
        r->count = std::min(r->count, max_buffers);
        for (uint32_t i = 0; i < r->count; ++i) buffers.emplace_back(buffer_bytes(), 0);
        return 0;
      }
      case VIDIOC_QUERYBUF: {
        auto* b = static_cast<v4l2_buffer*>(arg);
        if (b->index >= buffers.size()) return fail(EINVAL);
        b->length = static_cast<uint32_t>(buffers[b->index].size());
        b->m.offset = static_cast<uint32_t>(b->index * kPage * 1024);
        return 0;
      }
      case VIDIOC_QBUF: {
        auto* b = static_cast<v4l2_buffer*>(arg);
        if (b->index >= buffers.size() || queue.contains(b->index))
          return fail(EINVAL);
        queue.push_back(b->index);
        return 0;
      }
      case VIDIOC_DQBUF: {
        auto* b = static_cast<v4l2_buffer*>(arg);
        if (!streaming || queue.empty() || stalled) return fail(EAGAIN);
        const uint32_t index = queue.front();
        queue.pop_front();
        const long long frame = produced++;
        *b = v4l2_buffer{};
        b->index = index;
        b->type = V4L2_BUF_TYPE_VIDEO_CAPTURE;
        b->memory = V4L2_MEMORY_MMAP;
        b->sequence = static_cast<uint32_t>(frame);
        b->flags = V4L2_BUF_FLAG_TIMESTAMP_MONOTONIC | V4L2_BUF_FLAG_DONE;
        const int64_t now = steady_now_ns();
        b->timestamp.tv_sec = now / 1'000'000'000;
        b->timestamp.tv_usec = (now % 1'000'000'000) / 1000;
        b->bytesused = render(buffers[index], frame);
        if (error_flag_frames.count(frame)) b->flags |= V4L2_BUF_FLAG_ERROR;
        if (short_frames.count(frame)) b->bytesused /= 2;
        dequeued_indices.push_back(index);
        return 0;
      }
      case VIDIOC_STREAMON:
        streaming = true;
        return 0;
      case VIDIOC_STREAMOFF:
        streaming = false;
        queue.clear();
        return 0;
      default:
        return fail(ENOTTY);
    }
  }

  void* mmap(size_t length, int, int, int fd, off_t offset) override {
    const size_t index = static_cast<size_t>(offset) / (kPage * 1024);
    if (fd != kFd || index >= buffers.size() || length != buffers[index].size()) {
      errno = EINVAL;
      return MAP_FAILED;
    }
    ++mmaps;
    return buffers[index].data();
  }
  int munmap(void*, size_t) override {
    ++munmaps;
    return 0;
  }

  int poll(pollfd* fds, nfds_t, int timeout_ms) override {
    last_poll_timeout = timeout_ms;
    fds->revents = 0;
    if (disconnect_after >= 0 && produced >= disconnect_after) disconnected = true;
    if (disconnected) {
      fds->revents = POLLERR | POLLHUP;
      return 1;
    }
    if (streaming && !queue.empty() && !stalled) {
      fds->revents = POLLIN;
      return 1;
    }
    return 0;  // the timeout elapsed (not waited for: the test need not sleep)
  }

  size_t row_bytes(uint32_t f) const { return f == V4L2_PIX_FMT_GREY ? width : 2 * static_cast<size_t>(width); }
  size_t stride(uint32_t f) const { return row_bytes(f) + static_cast<size_t>(stride_padding); }

 private:
  int fail(int err) {
    errno = err;
    return -1;
  }
  bool is_jpeg(uint32_t f) const { return f == V4L2_PIX_FMT_MJPEG || f == V4L2_PIX_FMT_JPEG; }
  size_t buffer_bytes() const {
    const uint32_t f = active_format;
    return is_jpeg(f) ? static_cast<size_t>(width) * height * 4 + 4096 : stride(f) * height;
  }
  void fill_format(v4l2_format& f, uint32_t pixelformat) const {
    f.type = V4L2_BUF_TYPE_VIDEO_CAPTURE;
    f.fmt.pix.width = static_cast<uint32_t>(width);
    f.fmt.pix.height = static_cast<uint32_t>(height);
    f.fmt.pix.pixelformat = pixelformat;
    f.fmt.pix.field = V4L2_FIELD_NONE;
    f.fmt.pix.bytesperline = is_jpeg(pixelformat) ? 0 : static_cast<uint32_t>(stride(pixelformat));
    f.fmt.pix.sizeimage = static_cast<uint32_t>(is_jpeg(pixelformat) ? width * height * 4 : stride(pixelformat) * height);
  }
  // Writes frame `frame` into a buffer, returns bytesused.
  uint32_t render(std::vector<uint8_t>& buf, long long frame) {
    const uint32_t f = active_format;
    if (is_jpeg(f)) {
      cv::Mat grey(height, width, CV_8UC1);
      for (int y = 0; y < height; ++y)
        for (int x = 0; x < width; ++x) grey.at<uint8_t>(y, x) = luma(x / 8 * 8, y / 8 * 8, frame);
      const cv::Mat image = colour_jpeg ? colour_frame(width, height, frame) : grey;
      std::vector<uint8_t> jpeg = platform::image::encode_jpeg(image, {95});
      if (corrupt_jpeg_frames.count(frame)) jpeg.resize(jpeg.size() / 2);
      std::memcpy(buf.data(), jpeg.data(), jpeg.size());
      std::fill(buf.begin() + static_cast<std::ptrdiff_t>(jpeg.size()), buf.begin() + static_cast<std::ptrdiff_t>(jpeg.size()) + 64, 0);
      return static_cast<uint32_t>(jpeg.size() + 64);  // zero padding after EOI, as some cameras send
    }
    std::fill(buf.begin(), buf.end(), 0xee);  // padding bytes must never reach the frame
    const size_t s = stride(f);
    for (int y = 0; y < height; ++y) {
      uint8_t* row = buf.data() + static_cast<size_t>(y) * s;
      for (int x = 0; x < width; ++x) {
        const uint8_t yv = luma(x, y, frame);
        const uint8_t chroma = chroma_byte(x, yv);
        if (f == V4L2_PIX_FMT_GREY) {
          row[x] = yv;
        } else if (f == V4L2_PIX_FMT_YUYV || f == V4L2_PIX_FMT_YVYU) {
          row[2 * x] = yv;
          row[2 * x + 1] = chroma;
        } else {  // UYVY
          row[2 * x] = chroma;
          row[2 * x + 1] = yv;
        }
      }
    }
    return static_cast<uint32_t>(s * height);
  }

  std::vector<std::vector<uint8_t>> buffers;
  IndexQueue queue;
  uint32_t fps_num = 1, fps_den = 30;
};

SourceOptions fast_options() {
  SourceOptions o;
  o.timeout_ms = 50;
  o.buffer_count = 4;
  return o;
}

// Expects every pixel of `frame` to be the synthetic luma of frame `index`.
void expect_luma(const std::vector<uint8_t>& frame, int width, int height, long long index) {
  int wrong = 0;
  for (int y = 0; y < height; ++y)
    for (int x = 0; x < width; ++x)
      if (frame[static_cast<size_t>(y) * width + x] != luma(x, y, index)) ++wrong;
  EXPECT_EQ(wrong, 0) << "frame " << index;
}

uint32_t negotiated(std::vector<uint32_t> offered, const std::string& forced = {}) {
  FakeV4l2Device dev;
  dev.formats = std::move(offered);
  SourceOptions o = fast_options();
  o.pixel_format = forced;
  V4l2Source src(dev.path, o, dev);
  src.configure();
  return src.pixel_format();
}

}  // namespace

TEST(PlatformV4l2, FormatNegotiationPrefersGreyThenYuyvThenMjpeg) {
  EXPECT_EQ(negotiated({V4L2_PIX_FMT_MJPEG, V4L2_PIX_FMT_YUYV, V4L2_PIX_FMT_GREY}), V4L2_PIX_FMT_GREY);
  EXPECT_EQ(negotiated({V4L2_PIX_FMT_MJPEG, V4L2_PIX_FMT_YUYV}), V4L2_PIX_FMT_YUYV);
  EXPECT_EQ(negotiated({V4L2_PIX_FMT_NV12, V4L2_PIX_FMT_MJPEG}), V4L2_PIX_FMT_MJPEG);
  EXPECT_EQ(negotiated({V4L2_PIX_FMT_GREY, V4L2_PIX_FMT_YUYV}, "YUYV"), V4L2_PIX_FMT_YUYV);
  try {
    negotiated({V4L2_PIX_FMT_NV12});
    ADD_FAILURE() << "NV12-only device accepted";
  } catch (const DeviceError& e) {
    const std::string what = e.what();
    EXPECT_NE(what.find("v4l2:/dev/fake0: no supported pixel format"), std::string::npos) << what;
    EXPECT_NE(what.find("NV12"), std::string::npos) << what;
  }
  EXPECT_THROW(negotiated({V4L2_PIX_FMT_YUYV}, "GREY"), DeviceError);  // forced but not offered
}

TEST(PlatformV4l2, ConfigureReportsTheDriversSizeRateAndBuffers) {
  FakeV4l2Device dev;
  dev.max_buffers = 3;
  SourceOptions o = fast_options();
  o.width = 32;
  o.height = 24;
  o.fps = 15;
  o.buffer_count = 6;
  V4l2Source src(dev.path, o, dev);
  const SourceInfo info = src.configure();
  EXPECT_EQ(info.width, 32);
  EXPECT_EQ(info.height, 24);
  EXPECT_DOUBLE_EQ(info.fps, 15.0);
  EXPECT_TRUE(info.live);
  EXPECT_EQ(info.frame_count, -1);
  EXPECT_EQ(src.buffer_count(), 3);  // the driver granted fewer than asked
  EXPECT_NE(info.description.find("Fake Camera"), std::string::npos) << info.description;
  EXPECT_EQ(dev.mmaps, 3);
}

TEST(PlatformV4l2, AFrameOverTheMemoryBudgetIsRefusedBeforeAnyBufferIsMapped) {
  FakeV4l2Device dev;
  SourceOptions o = fast_options();
  o.width = 32;
  o.height = 24;
  o.max_frame_pixels = 32 * 24 - 1;
  V4l2Source src(dev.path, o, dev);
  try {
    src.configure();
    ADD_FAILURE() << "a 32x24 camera configured under a budget of 767 px";
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find("32x24"), std::string::npos) << e.what();
    EXPECT_NE(std::string(e.what()).find("--max-frame-pixels"), std::string::npos) << e.what();
  }
  EXPECT_EQ(dev.mmaps, 0);
  EXPECT_EQ(dev.closes, dev.opens);
  // At the budget exactly, it configures.
  o.max_frame_pixels = 32 * 24;
  V4l2Source fits(dev.path, o, dev);
  EXPECT_EQ(fits.configure().width, 32);
}

TEST(PlatformV4l2, YuyvGreyAndUyvyGiveTheLumaPlaneWithStridePadding) {
  for (uint32_t format : {V4L2_PIX_FMT_YUYV, V4L2_PIX_FMT_GREY, V4L2_PIX_FMT_UYVY}) {
    FakeV4l2Device dev;
    dev.formats = {format};
    dev.stride_padding = 24;
    V4l2Source src(dev.path, fast_options(), dev);
    const SourceInfo info = src.configure();
    EXPECT_EQ(src.stride(), dev.stride(format));
    src.start();
    std::vector<uint8_t> frame(static_cast<size_t>(info.width) * info.height);
    for (long long i = 0; i < 6; ++i) {
      FrameMeta meta;
      ASSERT_EQ(src.read(frame.data(), meta), FrameStatus::kOk) << meta.reason;
      EXPECT_EQ(meta.index, i);
      expect_luma(frame, info.width, info.height, i);
    }
    src.stop();
  }
}

TEST(PlatformV4l2, BuffersAreMappedOnceAndRecycledWithoutAllocation) {
  FakeV4l2Device dev;
  V4l2Source src(dev.path, fast_options(), dev);
  const SourceInfo info = src.configure();
  src.start();
  std::vector<uint8_t> frame(static_cast<size_t>(info.width) * info.height);
  FrameMeta meta;
  ASSERT_EQ(src.read(frame.data(), meta), FrameStatus::kOk);  // warm-up

  const bool counting = test::allocation_counting_works();
  test::begin_counting_allocations();
  int ok = 0;
  for (int i = 0; i < 40; ++i) ok += src.read(frame.data(), meta) == FrameStatus::kOk;
  const long long allocations = test::end_counting_allocations();
  EXPECT_EQ(ok, 40);
  if (counting) {
    EXPECT_EQ(allocations, 0) << "the per-frame path allocated";
  } else {
    std::printf("[   NOTE   ] allocation count not checked: no counter in effect (test_platform_alloc.hpp)\n");
  }
  expect_luma(frame, info.width, info.height, 40);

  EXPECT_EQ(dev.mmaps, 4);
  EXPECT_EQ(dev.ioctl_calls[VIDIOC_REQBUFS], 1);
  EXPECT_EQ(dev.ioctl_calls[VIDIOC_QUERYBUF], 4);
  EXPECT_EQ(dev.ioctl_calls[VIDIOC_QBUF], 4 + 41);  // 4 at start, then one per frame
  // Round-robin over the same four buffers.
  std::map<uint32_t, int> uses;
  for (uint32_t i : dev.dequeued_indices) ++uses[i];
  ASSERT_EQ(uses.size(), 4u);
  for (const auto& [index, n] : uses) EXPECT_GE(n, 10) << "buffer " << index;
  src.stop();
  EXPECT_EQ(dev.munmaps, 4);
  EXPECT_EQ(dev.closes, 1);
  EXPECT_FALSE(dev.streaming);
}

TEST(PlatformV4l2, CaptureTimestampsComeFromTheDriversMonotonicClock) {
  FakeV4l2Device dev;
  V4l2Source src(dev.path, fast_options(), dev);
  const SourceInfo info = src.configure();
  src.start();
  std::vector<uint8_t> frame(static_cast<size_t>(info.width) * info.height);
  int64_t last = 0;
  for (int i = 0; i < 5; ++i) {
    const int64_t before = steady_now_ns();
    FrameMeta meta;
    ASSERT_EQ(src.read(frame.data(), meta), FrameStatus::kOk);
    // The driver's stamp has microsecond resolution (timeval).
    EXPECT_GE(meta.capture_ns, before - 1000);
    EXPECT_LE(meta.capture_ns, steady_now_ns());
    EXPECT_GE(meta.capture_ns, last);
    last = meta.capture_ns;
  }
}

TEST(PlatformV4l2, DisconnectGivesDeviceLostOnceThenEndOfStreamAndACleanStop) {
  FakeV4l2Device dev;
  dev.disconnect_after = 5;
  V4l2Source src(dev.path, fast_options(), dev);
  const SourceInfo info = src.configure();
  src.start();
  std::vector<uint8_t> frame(static_cast<size_t>(info.width) * info.height);
  std::vector<FrameStatus> statuses;
  FrameMeta meta;
  for (int i = 0; i < 9; ++i) statuses.push_back(src.read(frame.data(), meta));
  for (int i = 0; i < 5; ++i) EXPECT_EQ(statuses[i], FrameStatus::kOk) << i;
  EXPECT_EQ(statuses[5], FrameStatus::kDeviceLost);
  for (int i = 6; i < 9; ++i) EXPECT_EQ(statuses[i], FrameStatus::kEndOfStream) << i;
  src.stop();  // STREAMOFF and REQBUFS fail with ENODEV: still releases everything
  src.stop();
  EXPECT_EQ(dev.munmaps, 4);
  EXPECT_EQ(dev.closes, 1);
  EXPECT_EQ(src.stats().frames, 5);
}

TEST(PlatformV4l2, StallGivesTimeoutWithTheConfiguredWaitThenFramesAgain) {
  FakeV4l2Device dev;
  SourceOptions o = fast_options();
  o.timeout_ms = 123;
  V4l2Source src(dev.path, o, dev);
  const SourceInfo info = src.configure();
  src.start();
  std::vector<uint8_t> frame(static_cast<size_t>(info.width) * info.height);
  FrameMeta meta;
  ASSERT_EQ(src.read(frame.data(), meta), FrameStatus::kOk);
  dev.stalled = true;
  EXPECT_EQ(src.read(frame.data(), meta), FrameStatus::kTimeout);
  EXPECT_EQ(dev.last_poll_timeout, 123);
  EXPECT_EQ(src.read(frame.data(), meta), FrameStatus::kTimeout);
  dev.stalled = false;
  ASSERT_EQ(src.read(frame.data(), meta), FrameStatus::kOk);
  expect_luma(frame, info.width, info.height, 1);
  EXPECT_EQ(src.stats().timeouts, 2);
}

TEST(PlatformV4l2, CorruptAndShortBuffersAreBadFramesAndTheStreamGoesOn) {
  FakeV4l2Device dev;
  dev.error_flag_frames = {1};
  dev.short_frames = {3};
  V4l2Source src(dev.path, fast_options(), dev);
  const SourceInfo info = src.configure();
  src.start();
  std::vector<uint8_t> frame(static_cast<size_t>(info.width) * info.height);
  std::vector<std::pair<FrameStatus, std::string>> got;
  for (int i = 0; i < 5; ++i) {
    FrameMeta meta;
    const FrameStatus s = src.read(frame.data(), meta);
    got.emplace_back(s, meta.reason);
    EXPECT_EQ(meta.index, i);
  }
  EXPECT_EQ(got[0].first, FrameStatus::kOk);
  EXPECT_EQ(got[1].first, FrameStatus::kBadFrame);
  EXPECT_EQ(got[1].second, reason::kDriverError);
  EXPECT_EQ(got[2].first, FrameStatus::kOk);
  EXPECT_EQ(got[3].first, FrameStatus::kBadFrame);
  EXPECT_EQ(got[3].second, reason::kShortBuffer);
  EXPECT_EQ(got[4].first, FrameStatus::kOk);
  expect_luma(frame, info.width, info.height, 4);
  EXPECT_EQ(dev.ioctl_calls[VIDIOC_QBUF], 4 + 5);  // bad buffers go back to the driver too
}

TEST(PlatformV4l2, MjpegIsDecodedAndATruncatedJpegIsABadFrame) {
  FakeV4l2Device dev;
  dev.formats = {V4L2_PIX_FMT_MJPEG};
  dev.corrupt_jpeg_frames = {1};
  V4l2Source src(dev.path, fast_options(), dev);
  const SourceInfo info = src.configure();
  src.start();
  std::vector<uint8_t> frame(static_cast<size_t>(info.width) * info.height);
  for (long long i = 0; i < 3; ++i) {
    FrameMeta meta;
    const FrameStatus s = src.read(frame.data(), meta);
    if (i == 1) {
      EXPECT_EQ(s, FrameStatus::kBadFrame);
      EXPECT_EQ(std::string(meta.reason), reason::kTruncatedJpeg);
      continue;
    }
    ASSERT_EQ(s, FrameStatus::kOk) << meta.reason;
    double error = 0;
    for (int y = 0; y < info.height; ++y)
      for (int x = 0; x < info.width; ++x)
        error += std::abs(frame[static_cast<size_t>(y) * info.width + x] - luma(x / 8 * 8, y / 8 * 8, i));
    EXPECT_LT(error / (info.width * info.height), 3.0) << "JPEG quality 95 decodes close to the original";
  }
}

TEST(PlatformV4l2, ColourModeConvertsEveryFormatToRgb) {
  for (uint32_t format : {V4L2_PIX_FMT_GREY, V4L2_PIX_FMT_YUYV, V4L2_PIX_FMT_YVYU, V4L2_PIX_FMT_UYVY}) {
    SCOPED_TRACE(::testing::Message() << "fourcc 0x" << std::hex << format);
    FakeV4l2Device dev;
    dev.formats = {format};
    dev.stride_padding = 24;
    SourceOptions o = fast_options();
    o.layout = FrameLayout::kRgb8;
    V4l2Source src(dev.path, o, dev);
    const SourceInfo info = src.configure();
    EXPECT_EQ(info.layout, FrameLayout::kRgb8);
    ASSERT_EQ(info.frame_bytes(), 3u * info.width * info.height);
    src.start();
    std::vector<uint8_t> frame(info.frame_bytes());
    for (long long i = 0; i < 3; ++i) {
      FrameMeta meta;
      ASSERT_EQ(src.read(frame.data(), meta), FrameStatus::kOk) << meta.reason;
      int worst = 0;
      for (int y = 0; y < info.height; ++y)
        for (int x = 0; x < info.width; ++x) {
          const int yv = luma(x, y, i);
          // The pair's chroma bytes: first (even x) and second (odd x).
          const int first = chroma_byte(x & ~1, luma(x & ~1, y, i)), second = chroma_byte(x | 1, luma(x | 1, y, i));
          const int u = format == V4L2_PIX_FMT_YVYU ? second : first, v = format == V4L2_PIX_FMT_YVYU ? first : second;
          for (int c = 0; c < 3; ++c) {
            const int expected = format == V4L2_PIX_FMT_GREY ? yv : test::yuv_to_rgb(yv, u, v, c);
            worst = std::max(worst, std::abs(frame[3 * (static_cast<size_t>(y) * info.width + x) + c] - expected));
          }
        }
      EXPECT_LE(worst, format == V4L2_PIX_FMT_GREY ? 0 : 1) << "frame " << i;
    }
    // The conversion writes into the caller's frame: nothing allocated per frame.
    test::begin_counting_allocations();
    int ok = 0;
    for (int i = 0; i < 8; ++i) {
      FrameMeta meta;
      ok += src.read(frame.data(), meta) == FrameStatus::kOk;
    }
    const long long allocations = test::end_counting_allocations();
    EXPECT_EQ(ok, 8);
    test::expect_no_allocations(allocations, "the colour path allocated");
    src.stop();
  }
  // VYUY has no cvtColor conversion: not chosen in colour mode, refused when forced.
  FakeV4l2Device dev;
  dev.formats = {V4L2_PIX_FMT_VYUY, V4L2_PIX_FMT_MJPEG};
  SourceOptions o = fast_options();
  o.layout = FrameLayout::kRgb8;
  V4l2Source chosen(dev.path, o, dev);
  chosen.configure();
  EXPECT_EQ(chosen.pixel_format(), V4L2_PIX_FMT_MJPEG);
  chosen.stop();
  o.pixel_format = "VYUY";
  V4l2Source forced(dev.path, o, dev);
  EXPECT_THROW(forced.configure(), DeviceError);
}

TEST(PlatformV4l2, ColourModeDecodesMjpegAsRgbAndKeepsBadFramesBad) {
  FakeV4l2Device dev;
  dev.formats = {V4L2_PIX_FMT_MJPEG};
  dev.colour_jpeg = true;
  dev.corrupt_jpeg_frames = {1};
  dev.error_flag_frames = {2};
  SourceOptions o = fast_options();
  o.layout = FrameLayout::kRgb8;
  V4l2Source src(dev.path, o, dev);
  const SourceInfo info = src.configure();
  src.start();
  std::vector<uint8_t> frame(info.frame_bytes());
  for (long long i = 0; i < 4; ++i) {
    FrameMeta meta;
    const FrameStatus s = src.read(frame.data(), meta);
    if (i == 1 || i == 2) {
      EXPECT_EQ(s, FrameStatus::kBadFrame) << i;
      EXPECT_EQ(std::string(meta.reason), i == 1 ? reason::kTruncatedJpeg : reason::kDriverError);
      continue;
    }
    ASSERT_EQ(s, FrameStatus::kOk) << meta.reason;
    cv::Mat rgb;
    cv::cvtColor(colour_frame(info.width, info.height, i), rgb, cv::COLOR_BGR2RGB);
    double error = 0;
    for (size_t k = 0; k < frame.size(); ++k) error += std::abs(frame[k] - rgb.data[k]);
    EXPECT_LT(error / static_cast<double>(frame.size()), 3.0) << "JPEG quality 95 decodes close to the colours";
  }
}

TEST(PlatformV4l2, MissingDeviceNamesTheNode) {
  FakeV4l2Device dev;
  V4l2Source src("/dev/video99", fast_options(), dev);
  try {
    src.configure();
    ADD_FAILURE() << "configure() of a missing node succeeded";
  } catch (const DeviceError& e) {
    EXPECT_STREQ(e.what(), "v4l2:/dev/video99: no such device");
  }
  // The real open_source path: the node does not exist on this machine.
  ASSERT_FALSE(std::filesystem::exists("/dev/video99"));
  try {
    open_source("v4l2:/dev/video99");
    ADD_FAILURE() << "open_source accepted a missing node";
  } catch (const DeviceError& e) {
    EXPECT_STREQ(e.what(), "v4l2:/dev/video99: no such device");
  }
  EXPECT_THROW(open_source("v4l2:"), InputError);
  // A character device that is not a V4L2 node opens as a spec but fails in configure().
  auto not_v4l2 = open_source("v4l2:/dev/null");
  try {
    not_v4l2->configure();
    ADD_FAILURE() << "/dev/null configured as a camera";
  } catch (const DeviceError& e) {
    EXPECT_NE(std::string(e.what()).find("v4l2:/dev/null: not a V4L2 device"), std::string::npos) << e.what();
  }
}

TEST(PlatformV4l2, DescribeDeviceListsFormatsAndSizes) {
  FakeV4l2Device dev;
  dev.formats = {V4L2_PIX_FMT_YUYV, V4L2_PIX_FMT_NV12};
  V4l2DeviceInfo info;
  ASSERT_TRUE(describe_v4l2_device(dev, dev.path, info));
  EXPECT_EQ(info.driver, "fakecam");
  EXPECT_EQ(info.card, "Fake Camera");
  ASSERT_EQ(info.formats.size(), 2u);
  EXPECT_EQ(info.formats[0].fourcc, "YUYV");
  EXPECT_TRUE(info.formats[0].supported);
  EXPECT_EQ(info.formats[0].sizes, (std::vector<std::string>{"64x48", "32x24"}));
  EXPECT_EQ(info.formats[1].fourcc, "NV12");
  EXPECT_FALSE(info.formats[1].supported);
  EXPECT_EQ(dev.closes, 1);
  EXPECT_FALSE(describe_v4l2_device(dev, "/dev/missing", info));
}

// Real hardware: runs only where a camera node exists (skipped in CI).
TEST(PlatformV4l2Hardware, CapturesFromDevVideo0WhenPresent) {
  if (!std::filesystem::exists("/dev/video0")) GTEST_SKIP() << "no /dev/video0 on this machine";
  auto src = open_source("v4l2:/dev/video0");
  const SourceInfo info = src->configure();
  src->start();
  std::vector<uint8_t> frame(static_cast<size_t>(info.width) * info.height);
  int ok = 0;
  for (int i = 0; i < 30 && ok < 5; ++i) {
    FrameMeta meta;
    const FrameStatus s = src->read(frame.data(), meta);
    ASSERT_TRUE(s == FrameStatus::kOk || s == FrameStatus::kTimeout || s == FrameStatus::kBadFrame)
        << to_string(s);
    ok += s == FrameStatus::kOk;
  }
  EXPECT_GT(ok, 0);
  src->stop();
}

// `handcap devices`: a JSON list on stdout; no device is a normal answer.
TEST(PlatformDevices, CommandListsDevicesAsJsonAndAnEmptyListIsNormal) {
  std::string out, err;
  ASSERT_EQ(test::run_handcap("devices --json", &out, &err), 0) << err;
  const auto list = nlohmann::json::parse(out);
  ASSERT_TRUE(list.is_array()) << out;
  if (list.empty()) {
    EXPECT_NE(err.find("no capture devices found"), std::string::npos) << err;
  }
  for (const auto& d : list) {
    const std::string spec = d.at("spec");
    EXPECT_TRUE(spec.rfind("v4l2:/dev/video", 0) == 0 || spec.rfind("libcamera:", 0) == 0) << spec;
    EXPECT_TRUE(d.at("formats").is_array());
  }
  ASSERT_EQ(test::run_handcap("devices", &out, &err), 0) << err;
  if (list.empty()) {
    EXPECT_EQ(out, "");
  }
}
