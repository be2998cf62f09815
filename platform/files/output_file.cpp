#include "platform/files/output_file.hpp"

#include <cerrno>
#include <cstdio>
#include <cstring>
#include <filesystem>
#include <system_error>

#include <fcntl.h>
#include <sys/file.h>
#include <sys/stat.h>
#include <unistd.h>

#include <fmt/format.h>

#include "platform/errors.hpp"
#include "platform/terminal/signals.hpp"

namespace handcap::platform {

namespace fs = std::filesystem;

namespace {

// Opens and locks `path` (created when missing) without blocking. A lock file
// that a finishing run unlinked between our open and our lock is retried, so
// two runs never both hold a lock on the same name.
int lock_file(const std::string& path, bool& busy) {
  busy = false;
  for (int attempt = 0; attempt < 8; ++attempt) {
    const int fd = ::open(path.c_str(), O_RDWR | O_CREAT | O_CLOEXEC, 0644);
    if (fd < 0) return -1;
    if (::flock(fd, LOCK_EX | LOCK_NB) != 0) {
      const int e = errno;
      ::close(fd);
      errno = e;
      busy = e == EWOULDBLOCK;
      return -1;
    }
    struct stat held {}, named {};
    if (::fstat(fd, &held) == 0 && ::stat(path.c_str(), &named) == 0 && held.st_dev == named.st_dev &&
        held.st_ino == named.st_ino)
      return fd;
    ::close(fd);
  }
  errno = EAGAIN;
  busy = true;
  return -1;
}

}  // namespace

OutputFile::~OutputFile() { discard(); }

void OutputFile::prepare(const std::string& target, Mode mode) {
  discard();
  target_ = target;
  write_path_ = target;
  errno_ = 0;
  struct stat st {};
  had_target_ = ::stat(target.c_str(), &st) == 0;
  if (had_target_ && S_ISDIR(st.st_mode)) throw OutputError(target + ": is a directory");
  // FIFOs, devices, sockets: written as they are, unlocked.
  if (had_target_ && !S_ISREG(st.st_mode)) return;
  old_mode_ = had_target_ ? (st.st_mode & 07777) : 0;
  const fs::path p(target);
  const std::string dir = p.has_parent_path() ? p.parent_path().string() : std::string(".");
  const std::string name = p.filename().string();
  lock_path_ = (fs::path(dir) / ("." + name + ".lock")).string();
  bool busy = false;
  lock_fd_ = lock_file(lock_path_, busy);
  if (lock_fd_ < 0) {
    const int e = errno;
    lock_path_.clear();
    if (busy) throw OutputError(target + ": another run is writing it");
    throw OutputError(target + ": cannot create a file in its folder: " + std::strerror(e));
  }
  (void)register_cleanup_path(lock_path_.c_str());
  if (mode == Mode::kInPlace) return;
  // The same extension at the end (encoders choose the container by it).
  write_path_ = (fs::path(dir) / fmt::format(".{}.handcap-{}{}", p.stem().string(), ::getpid(),
                                             p.extension().string()))
                    .string();
  registered_ = register_cleanup_path(write_path_.c_str());
}

bool OutputFile::commit() noexcept {
  if (target_.empty()) return errno_ == 0;
  bool renamed = in_place();
  if (!renamed) {
    if (had_target_) (void)::chmod(write_path_.c_str(), old_mode_);
    renamed = ::rename(write_path_.c_str(), target_.c_str()) == 0;
    if (!renamed) errno_ = errno;
  }
  finish(!renamed);
  return renamed;
}

void OutputFile::discard() noexcept {
  if (!target_.empty()) finish(!in_place());
}

void OutputFile::finish(bool remove_temporary) noexcept {
  if (remove_temporary) ::unlink(write_path_.c_str());
  if (registered_) unregister_cleanup_path(write_path_.c_str());
  registered_ = false;
  release_lock();
  target_.clear();
  write_path_.clear();
}

void OutputFile::release_lock() noexcept {
  if (lock_fd_ < 0) return;
  // Unlinked while still held: a run waiting on the old file sees its inode
  // go and retries on a fresh one (lock_file()).
  ::unlink(lock_path_.c_str());
  unregister_cleanup_path(lock_path_.c_str());
  ::close(lock_fd_);
  lock_fd_ = -1;
  lock_path_.clear();
}

void write_output_file(const std::string& target, const std::function<bool(std::FILE*)>& fill) {
  if (target == "-") {
    const bool ok = fill(stdout) && std::fflush(stdout) == 0;
    if (!ok) throw OutputError(std::string("stdout: write failed: ") + std::strerror(errno));
    return;
  }
  OutputFile out;
  out.prepare(target, OutputFile::Mode::kReplace);
  std::FILE* f = std::fopen(out.write_path().c_str(), "wb");
  if (!f) throw OutputError(target + ": cannot open for writing: " + std::strerror(errno));
  errno = 0;
  bool ok = fill(f);
  ok = std::fflush(f) == 0 && ok;
  int e = errno;
  if (std::fclose(f) != 0 && ok) {
    ok = false;
    e = errno;
  }
  if (!ok) throw OutputError(target + ": write failed" + (e != 0 ? std::string(": ") + std::strerror(e) : std::string()));
  if (!out.commit()) throw OutputError(target + ": cannot rename the finished file onto it: " + std::strerror(out.error_number()));
}

bool same_file(const std::string& a, const std::string& b) {
  if (a.empty() || b.empty() || a == "-" || b == "-") return false;
  struct stat sa {}, sb {};
  if (::stat(a.c_str(), &sa) == 0 && ::stat(b.c_str(), &sb) == 0) return sa.st_dev == sb.st_dev && sa.st_ino == sb.st_ino;
  std::error_code ea, eb;
  const fs::path ca = fs::weakly_canonical(fs::absolute(a, ea), ea);
  const fs::path cb = fs::weakly_canonical(fs::absolute(b, eb), eb);
  return !ea && !eb && ca == cb;
}

}  // namespace handcap::platform
