#include "platform/sources/image_list_source.hpp"

#include <algorithm>
#include <cstring>
#include <filesystem>
#include <system_error>

#include <glob.h>
#include <sys/stat.h>

#include <fmt/format.h>

#include "platform/errors.hpp"
#include "platform/files/output_file.hpp"
#include "platform/sources/bad_frame_reasons.hpp"

namespace handcap::platform {

namespace {

bool is_regular_file(const std::string& path) {
  struct stat st {};
  return ::stat(path.c_str(), &st) == 0 && S_ISREG(st.st_mode);
}

// Anything at the path: a directory, FIFO or device where a frame should be
// is listed (and read as a bad frame), not the end of the numbering.
bool exists(const std::string& path) {
  struct stat st {};
  return ::stat(path.c_str(), &st) == 0;
}

bool has_image_extension(const std::filesystem::path& p) {
  std::string ext = p.extension().string();
  std::transform(ext.begin(), ext.end(), ext.begin(), [](unsigned char c) { return static_cast<char>(std::tolower(c)); });
  return ext == ".png" || ext == ".jpg" || ext == ".jpeg" || ext == ".pgm" || ext == ".ppm" || ext == ".pnm" ||
         ext == ".pbm" || ext == ".bmp";
}

}  // namespace

std::vector<std::string> expand_frame_spec(const std::string& pattern) {
  const std::string spec = "dir:" + pattern;
  if (pattern.empty()) throw InputError(spec + ": empty pattern (expected e.g. dir:frames/%06d.png)");
  std::vector<std::string> paths;
  if (pattern.find('%') != std::string::npos) {
    if (const char* why = frame_pattern_error(pattern)) throw InputError(spec + ": " + why);
    long long first = is_regular_file(format_frame_index(pattern, 0)) ? 0 : 1;
    for (long long i = first; i < kMaxListedFrames + first; ++i) {
      std::string path = format_frame_index(pattern, i);
      if (!exists(path)) break;
      paths.push_back(std::move(path));
    }
    if (paths.empty())
      throw InputError(spec + ": no file matches (looked for " + format_frame_index(pattern, 0) + ")");
    return paths;
  }
  std::error_code ec;
  if (pattern.find_first_of("*?[") == std::string::npos && std::filesystem::is_directory(pattern, ec)) {
    for (const auto& entry : std::filesystem::directory_iterator(pattern, ec)) {
      std::error_code ec2;
      if (entry.is_regular_file(ec2) && has_image_extension(entry.path())) paths.push_back(entry.path().string());
    }
    if (ec) throw InputError(spec + ": cannot list the folder: " + ec.message());
    if (paths.empty()) throw InputError(spec + ": the folder holds no PNG/JPEG/PGM/PPM/BMP file");
  } else {
    glob_t g{};
    const int rc = ::glob(pattern.c_str(), GLOB_NOSORT, nullptr, &g);
    if (rc == 0) {
      for (size_t i = 0; i < g.gl_pathc && paths.size() < static_cast<size_t>(kMaxListedFrames); ++i)
        paths.emplace_back(g.gl_pathv[i]);
    }
    ::globfree(&g);
    if (rc == GLOB_NOSPACE || rc == GLOB_ABORTED) throw InputError(spec + ": cannot expand the pattern");
    if (paths.empty()) throw InputError(spec + ": no file matches");
  }
  std::sort(paths.begin(), paths.end());
  return paths;
}

ImageListSource::ImageListSource(std::vector<std::string> paths, double fps, SourceOptions options,
                                 std::string description)
    : paths_(std::move(paths)), fps_(fps), options_(std::move(options)), description_(std::move(description)) {
  if (description_.empty()) description_ = paths_.empty() ? std::string("image list") : paths_.front();
}

ImageListSource::ImageListSource(double fps, SourceOptions options, std::string description)
    : fps_(fps), options_(std::move(options)), description_(std::move(description)) {}

std::unique_ptr<ImageListSource> ImageListSource::numbered(FramePattern frames, double fps, SourceOptions options,
                                                           std::string description) {
  if (description.empty()) description = frames.prefix + frames.pattern;
  std::unique_ptr<ImageListSource> source(new ImageListSource(fps, std::move(options), std::move(description)));
  source->pattern_ = std::move(frames);
  return source;
}

long long ImageListSource::frame_count() const noexcept {
  return pattern_ ? pattern_->count : static_cast<long long>(paths_.size());
}

const char* ImageListSource::path_at(long long i) noexcept {
  if (!pattern_) return paths_[static_cast<size_t>(i)].c_str();
  path_.assign(pattern_->prefix);
  append_frame_index(path_, pattern_->pattern, i);
  return path_.c_str();
}

SourceInfo ImageListSource::configure() {
  if (pattern_) {
    if (const char* why = frame_pattern_error(pattern_->pattern)) throw InputError(description_ + ": " + why);
    if (pattern_->count > kMaxListedFrames)
      throw InputError(fmt::format("{}: {} frames is more than {}", description_, pattern_->count, kMaxListedFrames));
    // The widest path: prefix, pattern and a 19-digit index (+ sign).
    path_.reserve(pattern_->prefix.size() + pattern_->pattern.size() + 24);
  }
  const long long count = frame_count();
  if (count <= 0) throw InputError(description_ + ": no frames");
  if (!(fps_ > 0.0 && fps_ < 1e6)) throw InputError(fmt::format("{}: frame rate {} is not > 0", description_, fps_));
  int width = options_.width, height = options_.height;
  if (width <= 0 || height <= 0) {
    const char* first_reason = nullptr;
    const long long probes = std::min<long long>(count, kProbeLimit);
    std::string first_path;
    for (long long i = 0; i < probes && width <= 0; ++i) {
      ImageHeader header;
      const char* path = path_at(i);
      if (i == 0) first_path = path;
      if (const char* why = probe_image_file(path, header)) {
        if (!first_reason) first_reason = why;
        continue;
      }
      width = header.width;
      height = header.height;
    }
    if (width <= 0)
      throw InputError(fmt::format("{}: none of the first {} frames is a readable image ({}: {})", description_,
                                   probes, first_path, first_reason));
  } else if (width > kMaxImageSide || height > kMaxImageSide ||
             static_cast<long long>(width) * height > kMaxImagePixels) {
    throw InputError(fmt::format("{}: requested size {}x{} is too large", description_, width, height));
  }
  check_frame_budget(description_, width, height, options_);
  decoder_.configure(width, height, /*reserve_file_buffer=*/true, options_.layout);
  pacer_.set_rate(options_.paced ? fps_ : 0.0);
  next_ = 0;
  configured_ = true;
  SourceInfo info;
  info.width = width;
  info.height = height;
  info.fps = fps_;
  info.frame_count = count;
  info.live = false;
  info.layout = options_.layout;
  info.description = fmt::format("{} ({} frames, {}x{})", description_, count, width, height);
  return info;
}

void ImageListSource::start() {
  if (!configured_) throw InputError(description_ + ": start() before configure()");
  next_ = 0;
  missing_run_ = 0;
  ended_early_at_ = -1;
  pacer_.restart(steady_now_ns());
}

FrameStatus ImageListSource::read(uint8_t* dst, FrameMeta& meta) noexcept {
  if (!configured_ || static_cast<long long>(next_) >= frame_count()) {
    meta.status = FrameStatus::kEndOfStream;
    meta.reason = "";
    return meta.status;
  }
  const auto index = static_cast<long long>(next_);
  // Paced replays stamp the frame with its due time, as a camera would.
  meta.capture_ns = pacer_.paced() ? pacer_.wait(index) : steady_now_ns();
  meta.index = index;
  const char* why = "";
  meta.status = decoder_.decode_file(path_at(index), dst, why);
  meta.reason = why;
  ++next_;
  // By content: the literal's address may differ between translation units.
  missing_run_ = std::strcmp(why, reason::kMissingFile) == 0 ? missing_run_ + 1 : 0;
  if (pattern_ && options_.max_missing_frames > 0 && missing_run_ >= options_.max_missing_frames) {
    ended_early_at_ = index + 1 - missing_run_;
    next_ = static_cast<size_t>(frame_count());  // every later read() is the end of the stream
  }
  return meta.status;
}

bool ImageListSource::reads_file(const std::string& path) const {
  const std::filesystem::path p(path);
  const std::string name = p.filename().string();
  const std::string dir = p.has_parent_path() ? p.parent_path().string() : std::string(".");
  if (!pattern_) {
    for (const std::string& frame : paths_)
      if (std::filesystem::path(frame).filename() == name && same_file(frame, path)) return true;
    return false;
  }
  const std::filesystem::path frames(pattern_->prefix + pattern_->pattern);
  const std::string frame_dir = frames.has_parent_path() ? frames.parent_path().string() : std::string(".");
  const std::string frame_name = frames.filename().string();
  if (frame_dir.find('%') != std::string::npos || !same_file(dir, frame_dir)) return false;
  // The index the name would carry: its digits where the conversion stands.
  const size_t conv = frame_name.find('%');
  if (conv == std::string::npos || name.size() < conv || name.compare(0, conv, frame_name, 0, conv) != 0) return false;
  size_t end = conv;
  while (end < name.size() && name[end] == ' ') ++end;
  long long index = 0;
  int digits = 0;
  while (end < name.size() && name[end] >= '0' && name[end] <= '9' && digits < 18) {
    index = index * 10 + (name[end++] - '0');
    ++digits;
  }
  return digits > 0 && index < pattern_->count && format_frame_index(frame_name, index) == name;
}

std::string ImageListSource::early_end() const {
  if (ended_early_at_ < 0) return {};
  return fmt::format("{}: frames {} to {} are missing ({} in a row); the stream ends there, {} frames before its "
                     "declared end",
                     description_, ended_early_at_, ended_early_at_ + missing_run_ - 1, missing_run_,
                     frame_count() - ended_early_at_ - missing_run_);
}

}  // namespace handcap::platform
