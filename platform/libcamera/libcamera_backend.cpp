// libcamera 0.0.3 API as installed by Debian 12 (/usr/include/libcamera):
// CameraManager::start/cameras/get, Camera::acquire/generateConfiguration/
// configure/createRequest/queueRequest/start/stop/release, CameraConfiguration::
// validate, FrameBufferAllocator::allocate/buffers/free, Request::reuse(
// Request::ReuseBuffers), signals requestCompleted and disconnected.
#include "platform/libcamera/libcamera_backend.hpp"

#include <algorithm>
#include <atomic>
#include <cerrno>
#include <cstdlib>
#include <cstring>
#include <mutex>

#include <sys/mman.h>
#include <unistd.h>

#include <fmt/format.h>
#include <spdlog/spdlog.h>

#include <libcamera/libcamera.h>

#include "platform/errors.hpp"

namespace handcap::platform::camera {

namespace {

using libcamera::PixelFormat;
namespace formats = libcamera::formats;

struct FormatChoice {
  PixelFormat format;
  PlaneFormat plane;
  RgbSource rgb;  // colour mode's conversion (kNone: grey only, or MJPEG)
};

// YUV formats first: their Y plane is the grey image as it is (the brief:
// "prefer a YUV format and take the Y plane"); then packed YUV, grey, MJPEG.
// Colour mode skips the layouts cvtColor has no code for (planar 4:2:0 and
// 4:2:2, NV16/NV61, VYUY).
const FormatChoice kPreferred[] = {
    {formats::NV12, PlaneFormat::kGrey, RgbSource::kNv12},   {formats::YUV420, PlaneFormat::kGrey, RgbSource::kNone},
    {formats::NV21, PlaneFormat::kGrey, RgbSource::kNv21},   {formats::YVU420, PlaneFormat::kGrey, RgbSource::kNone},
    {formats::NV16, PlaneFormat::kGrey, RgbSource::kNone},   {formats::NV61, PlaneFormat::kGrey, RgbSource::kNone},
    {formats::YUV422, PlaneFormat::kGrey, RgbSource::kNone}, {formats::YUYV, PlaneFormat::kYuyv, RgbSource::kYuyv},
    {formats::YVYU, PlaneFormat::kYuyv, RgbSource::kYvyu},   {formats::UYVY, PlaneFormat::kUyvy, RgbSource::kUyvy},
    {formats::VYUY, PlaneFormat::kUyvy, RgbSource::kNone},   {formats::R8, PlaneFormat::kGrey, RgbSource::kGrey},
    {formats::MJPEG, PlaneFormat::kMjpeg, RgbSource::kNone},
};

bool readable_in(const FormatChoice& c, FrameLayout layout) {
  return layout == FrameLayout::kGrey8 || c.rgb != RgbSource::kNone || c.plane == PlaneFormat::kMjpeg;
}

// A format this layer reads in `layout`, or nullptr.
const FormatChoice* find_choice(const PixelFormat& f, FrameLayout layout) {
  for (const auto& c : kPreferred)
    if (c.format == f) return readable_in(c, layout) ? &c : nullptr;
  return nullptr;
}

// libcamera logs INFO lines to stderr by default; keep only errors unless the
// user set LIBCAMERA_LOG_LEVELS or asked handcap for debug messages. Must run
// before the first libcamera object exists (its logger reads the variable once).
void quiet_libcamera_logs() {
  static std::once_flag once;
  std::call_once(once, [] {
    ::setenv("LIBCAMERA_LOG_LEVELS", spdlog::get_level() <= spdlog::level::debug ? "*:INFO" : "*:ERROR", 0);
  });
}

// libcamera allows one CameraManager per process (a second one is a fatal
// error), so every backend and the device listing share this one.
std::shared_ptr<libcamera::CameraManager> shared_camera_manager() {
  static std::mutex mutex;
  static std::weak_ptr<libcamera::CameraManager> cached;
  std::lock_guard lock(mutex);
  if (auto manager = cached.lock()) return manager;
  quiet_libcamera_logs();
  std::shared_ptr<libcamera::CameraManager> manager(new libcamera::CameraManager, [](libcamera::CameraManager* m) {
    m->stop();
    delete m;
  });
  const int rc = manager->start();
  if (rc != 0) throw DeviceError(std::string("libcamera: the camera manager failed to start: ") + std::strerror(-rc));
  cached = manager;
  return manager;
}

std::string camera_model(const libcamera::Camera& camera) {
  const auto model = camera.properties().get(libcamera::properties::Model);
  return model ? *model : std::string();
}

std::string camera_ids(const std::vector<std::shared_ptr<libcamera::Camera>>& cameras) {
  std::string ids;
  for (const auto& c : cameras) ids += (ids.empty() ? "" : ", ") + c->id();
  return ids;
}

bool is_index(const std::string& s) {
  return !s.empty() && s.size() <= 3 && std::all_of(s.begin(), s.end(), [](char c) { return c >= '0' && c <= '9'; });
}

// The camera a spec names: "" the first, "N" by index, else by id. Throws
// DeviceError naming what is missing.
std::shared_ptr<libcamera::Camera> select_camera(libcamera::CameraManager& manager, const std::string& which) {
  const auto cameras = manager.cameras();
  if (cameras.empty()) throw DeviceError("libcamera: no cameras found");
  if (which.empty()) return cameras.front();
  if (is_index(which)) {
    const auto index = static_cast<size_t>(std::stoul(which));
    if (index >= cameras.size())
      throw DeviceError(
          fmt::format("libcamera:{}: no such camera ({} found: {})", which, cameras.size(), camera_ids(cameras)));
    return cameras[index];
  }
  auto camera = manager.get(which);
  if (!camera) throw DeviceError(fmt::format("libcamera:{}: no such camera (found: {})", which, camera_ids(cameras)));
  return camera;
}

class LibcameraBackend final : public CameraBackend {
 public:
  ~LibcameraBackend() override { stop(); }

  StreamSetup configure(const std::string& which, int width, int height, double fps, int buffers,
                        const std::string& format, FrameLayout layout) override {
    const char* readable = layout == FrameLayout::kRgb8 ? "readable as RGB" : "readable as grey";
    stop();
    manager_ = shared_camera_manager();
    camera_ = select_camera(*manager_, which);
    name_ = "libcamera:" + camera_->id();
    if (camera_->acquire() != 0) fail(name_ + ": camera busy (acquired by another program)");
    acquired_ = true;

    config_ = camera_->generateConfiguration({libcamera::StreamRole::Viewfinder});
    if (!config_ || config_->empty()) config_ = camera_->generateConfiguration({libcamera::StreamRole::VideoRecording});
    if (!config_ || config_->empty()) fail(name_ + ": no viewfinder or video stream configuration");
    libcamera::StreamConfiguration& sc = config_->at(0);

    const auto offered = sc.formats().pixelformats();
    std::string offered_names;
    for (const auto& f : offered) offered_names += (offered_names.empty() ? "" : ", ") + f.toString();
    const FormatChoice* choice = nullptr;
    if (!format.empty()) {
      const PixelFormat wanted = PixelFormat::fromString(format);
      choice = find_choice(wanted, layout);
      if (!choice) fail(name_ + ": pixel format " + format + " is not " + readable);
      if (std::find(offered.begin(), offered.end(), wanted) == offered.end())
        fail(name_ + ": pixel format " + format + " is not offered (offers " + offered_names + ")");
    } else {
      for (const auto& c : kPreferred) {
        if (readable_in(c, layout) && std::find(offered.begin(), offered.end(), c.format) != offered.end()) {
          choice = &c;
          break;
        }
      }
      if (!choice) fail(name_ + ": no supported pixel format (offers " + offered_names + ")");
    }
    sc.pixelFormat = choice->format;
    if (width > 0 && height > 0) sc.size = libcamera::Size(static_cast<unsigned>(width), static_cast<unsigned>(height));
    sc.bufferCount = static_cast<unsigned>(buffers);
    const auto status = config_->validate();
    if (status == libcamera::CameraConfiguration::Invalid) fail(name_ + ": the stream configuration is invalid");
    choice = find_choice(sc.pixelFormat, layout);
    if (!choice) fail(name_ + ": the camera adjusted the format to " + sc.pixelFormat.toString() + ", not " + readable);
    const RgbSource rgb = layout == FrameLayout::kRgb8 ? choice->rgb : RgbSource::kNone;
    const bool two_planes = rgb == RgbSource::kNv12 || rgb == RgbSource::kNv21;
    if (two_planes && (sc.size.width % 2 != 0 || sc.size.height % 2 != 0))
      fail(fmt::format("{}: {} at an odd size {} cannot be converted to RGB", name_, sc.pixelFormat.toString(),
                       sc.size.toString()));
    if (status == libcamera::CameraConfiguration::Adjusted)
      spdlog::info("{}: configuration adjusted to {}", name_, sc.toString());
    if (camera_->configure(config_.get()) < 0) fail(name_ + ": configure failed");
    stream_ = sc.stream();

    allocator_ = std::make_unique<libcamera::FrameBufferAllocator>(camera_);
    if (allocator_->allocate(stream_) < 0) fail(name_ + ": frame buffer allocation failed");
    const auto& frame_buffers = allocator_->buffers(stream_);
    if (frame_buffers.empty()) fail(name_ + ": no frame buffers");
    planes_.clear();
    chroma_planes_.clear();
    for (size_t i = 0; i < frame_buffers.size(); ++i) {
      libcamera::FrameBuffer* fb = frame_buffers[i].get();
      planes_.push_back(map_plane(*fb, 0));
      if (two_planes) chroma_planes_.push_back(map_plane(*fb, 1));
      std::unique_ptr<libcamera::Request> request = camera_->createRequest(i);
      if (!request || request->addBuffer(stream_, fb) != 0) fail(name_ + ": cannot create a capture request");
      requests_.push_back(std::move(request));
    }

    StreamSetup setup;
    setup.width = static_cast<int>(sc.size.width);
    setup.height = static_cast<int>(sc.size.height);
    setup.stride = sc.stride;
    setup.format = choice->plane;
    setup.rgb = rgb;
    setup.format_name = sc.pixelFormat.toString();
    setup.fps = fps;
    setup.buffer_count = static_cast<int>(frame_buffers.size());
    setup.description = camera_model(*camera_).empty() ? camera_->id() : camera_->id() + ", " + camera_model(*camera_);
    if (setup.stride == 0) setup.stride = setup.format == PlaneFormat::kGrey ? sc.size.width : 2 * sc.size.width;
    // NV12/NV21: the interleaved chroma lines are as long as the luma lines.
    if (two_planes) setup.chroma_stride = setup.stride;
    fps_ = fps;
    return setup;
  }

  const uint8_t* plane(int buffer, size_t* length) const noexcept override { return plane_of(planes_, buffer, length); }

  const uint8_t* chroma(int buffer, size_t* length) const noexcept override {
    return plane_of(chroma_planes_, buffer, length);
  }

  void start(CameraListener* listener) override {
    if (!camera_ || requests_.empty()) throw DeviceError("libcamera: start() before configure()");
    listener_ = listener;
    disconnected_ = false;
    camera_->requestCompleted.connect(this, &LibcameraBackend::request_completed);
    camera_->disconnected.connect(this, &LibcameraBackend::camera_disconnected);
    libcamera::ControlList controls(camera_->controls());
    if (fps_ > 0 && camera_->controls().count(&libcamera::controls::FrameDurationLimits)) {
      const auto frame_us = static_cast<int64_t>(1e6 / fps_);
      controls.set(libcamera::controls::FrameDurationLimits, {frame_us, frame_us});
    }
    if (camera_->start(&controls) < 0) fail(name_ + ": start failed");
    started_ = true;
    for (auto& request : requests_)
      if (camera_->queueRequest(request.get()) < 0) fail(name_ + ": cannot queue a capture request");
  }

  bool requeue(int buffer) noexcept override {
    if (!started_ || disconnected_ || buffer < 0 || static_cast<size_t>(buffer) >= requests_.size()) return false;
    libcamera::Request* request = requests_[static_cast<size_t>(buffer)].get();
    request->reuse(libcamera::Request::ReuseBuffers);
    return camera_->queueRequest(request) == 0;
  }

  void stop() noexcept override {
    if (camera_) {
      if (started_) camera_->stop();  // pending requests complete as cancelled
      started_ = false;
      camera_->requestCompleted.disconnect(this);
      camera_->disconnected.disconnect(this);
    }
    listener_ = nullptr;
    requests_.clear();
    for (const auto& m : mappings_) ::munmap(m.base, m.length);
    mappings_.clear();
    planes_.clear();
    chroma_planes_.clear();
    if (allocator_ && stream_) allocator_->free(stream_);
    allocator_.reset();
    stream_ = nullptr;
    config_.reset();
    if (camera_ && acquired_) camera_->release();
    acquired_ = false;
    camera_.reset();
    manager_.reset();
  }

 private:
  struct Mapping {
    int fd;
    uint8_t* base;
    size_t length;
  };
  struct Plane {
    const uint8_t* data = nullptr;
    size_t length = 0;
  };

  [[noreturn]] void fail(const std::string& message) {
    stop();
    throw DeviceError(message);
  }

  static const uint8_t* plane_of(const std::vector<Plane>& planes, int buffer, size_t* length) noexcept {
    if (buffer < 0 || static_cast<size_t>(buffer) >= planes.size()) return nullptr;
    if (length) *length = planes[static_cast<size_t>(buffer)].length;
    return planes[static_cast<size_t>(buffer)].data;
  }

  // Plane `index` of a frame buffer, mapping each dmabuf once (the planes of
  // one buffer often share a dmabuf at different offsets).
  Plane map_plane(const libcamera::FrameBuffer& fb, size_t index) {
    if (index >= fb.planes().size()) fail(name_ + ": frame buffer without the expected planes");
    const libcamera::FrameBuffer::Plane& p = fb.planes()[index];
    const int fd = p.fd.get();
    auto it = std::find_if(mappings_.begin(), mappings_.end(), [fd](const Mapping& m) { return m.fd == fd; });
    if (it == mappings_.end()) {
      const off_t size = ::lseek(fd, 0, SEEK_END);
      if (size <= 0) fail(name_ + ": cannot size a frame buffer");
      void* base = ::mmap(nullptr, static_cast<size_t>(size), PROT_READ, MAP_SHARED, fd, 0);
      if (base == MAP_FAILED) fail(name_ + ": cannot map a frame buffer: " + std::strerror(errno));
      mappings_.push_back({fd, static_cast<uint8_t*>(base), static_cast<size_t>(size)});
      it = mappings_.end() - 1;
    }
    const size_t offset = p.offset == libcamera::FrameBuffer::Plane::kInvalidOffset ? 0 : p.offset;
    if (offset + p.length > it->length) fail(name_ + ": frame buffer plane outside its dmabuf");
    return {it->base + offset, p.length};
  }

  // Camera manager thread.
  void request_completed(libcamera::Request* request) {
    CameraListener* listener = listener_;
    if (!listener) return;
    CompletedBuffer done;
    done.buffer = static_cast<int>(request->cookie());
    if (request->status() == libcamera::Request::RequestCancelled) {
      done.status = BufferStatus::kCancelled;
    } else if (const libcamera::FrameBuffer* fb = request->findBuffer(stream_)) {
      const libcamera::FrameMetadata& md = fb->metadata();
      done.status = md.status == libcamera::FrameMetadata::FrameSuccess ? BufferStatus::kOk
                    : md.status == libcamera::FrameMetadata::FrameError ? BufferStatus::kError
                                                                          : BufferStatus::kCancelled;
      done.timestamp_ns = static_cast<int64_t>(md.timestamp);
      done.sequence = md.sequence;
      done.bytes_used = md.planes().empty() ? 0 : md.planes()[0].bytesused;
    } else {
      done.status = BufferStatus::kError;
    }
    listener->on_buffer_complete(done);
  }

  void camera_disconnected() {
    disconnected_ = true;
    if (CameraListener* listener = listener_) listener->on_camera_disconnected();
  }

  // Destruction order: everything that refers to the camera before it, the
  // camera before the manager.
  std::shared_ptr<libcamera::CameraManager> manager_;
  std::shared_ptr<libcamera::Camera> camera_;
  std::unique_ptr<libcamera::CameraConfiguration> config_;
  std::unique_ptr<libcamera::FrameBufferAllocator> allocator_;
  libcamera::Stream* stream_ = nullptr;
  std::vector<std::unique_ptr<libcamera::Request>> requests_;
  std::vector<Mapping> mappings_;
  std::vector<Plane> planes_;
  std::vector<Plane> chroma_planes_;  // plane 1 of each buffer (RGB from NV12/NV21), else empty
  std::string name_ = "libcamera";
  double fps_ = 0;
  bool acquired_ = false;
  bool started_ = false;
  std::atomic<bool> disconnected_{false};
  std::atomic<CameraListener*> listener_{nullptr};
};

}  // namespace

std::unique_ptr<CameraBackend> make_libcamera_backend() { return std::make_unique<LibcameraBackend>(); }

void check_libcamera_camera(const std::string& which) {
  const auto manager = shared_camera_manager();
  select_camera(*manager, which);
}

std::vector<CameraDescription> list_libcamera_cameras() {
  const auto manager = shared_camera_manager();
  std::vector<CameraDescription> out;
  for (const auto& camera : manager->cameras()) {
    CameraDescription d;
    d.id = camera->id();
    d.model = camera_model(*camera);
    if (const auto location = camera->properties().get(libcamera::properties::Location)) {
      d.location = *location == libcamera::properties::CameraLocationFront  ? "front"
                   : *location == libcamera::properties::CameraLocationBack ? "back"
                                                                            : "external";
    }
    // Generating a configuration needs no acquire(); it lists the formats.
    if (auto config = camera->generateConfiguration({libcamera::StreamRole::Viewfinder}); config && !config->empty()) {
      const libcamera::StreamFormats& formats = config->at(0).formats();
      for (const auto& f : formats.pixelformats()) {
        CameraDescription::Format entry;
        entry.name = f.toString();
        entry.supported = find_choice(f, FrameLayout::kGrey8) != nullptr;
        for (const auto& s : formats.sizes(f)) entry.sizes.push_back(s.toString());
        d.formats.push_back(std::move(entry));
      }
    }
    out.push_back(std::move(d));
  }
  return out;
}

}  // namespace handcap::platform::camera
