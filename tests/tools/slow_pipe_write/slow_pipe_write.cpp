// LD_PRELOAD shim for a test: every write() to a pipe other than stdout and
// stderr first sleeps HANDCAP_SLOW_PIPE_WRITE_MS milliseconds. A helper
// process that closes its stdin at once has then always gone away before
// the program writes to it, so the program's write raises SIGPIPE (or, with
// the signal blocked, fails with EPIPE) on every run, not only when the
// scheduler happens to order things that way.
//
// At exit the shim writes "writes N\nepipe M\n" (pipe writes seen, and how
// many failed with EPIPE) to HANDCAP_SLOW_PIPE_WRITE_OUT when set: the test
// checks that the situation it is about really happened.
#include <atomic>
#include <cerrno>
#include <cstdio>
#include <cstdlib>
#include <ctime>

#include <dlfcn.h>
#include <fcntl.h>
#include <sys/stat.h>
#include <unistd.h>

namespace {

using WriteFn = ssize_t (*)(int, const void*, size_t);

std::atomic<long> g_pipe_writes{0};
std::atomic<long> g_epipe{0};

WriteFn real_write() {
  static const auto fn = reinterpret_cast<WriteFn>(::dlsym(RTLD_NEXT, "write"));
  return fn;
}

long delay_ms() {
  static const long ms = [] {
    const char* v = std::getenv("HANDCAP_SLOW_PIPE_WRITE_MS");
    return v != nullptr ? std::strtol(v, nullptr, 10) : 0L;
  }();
  return ms;
}

bool is_pipe(int fd) {
  struct stat st {};
  return ::fstat(fd, &st) == 0 && S_ISFIFO(st.st_mode);
}

struct Report {
  ~Report() {
    const char* path = std::getenv("HANDCAP_SLOW_PIPE_WRITE_OUT");
    if (path == nullptr || *path == '\0') return;
    char text[64];
    const int n = std::snprintf(text, sizeof text, "writes %ld\nepipe %ld\n", g_pipe_writes.load(), g_epipe.load());
    const int fd = ::open(path, O_WRONLY | O_CREAT | O_TRUNC | O_CLOEXEC, 0644);
    if (fd < 0) return;
    if (n > 0) real_write()(fd, text, static_cast<size_t>(n));
    ::close(fd);
  }
} g_report;

}  // namespace

extern "C" ssize_t write(int fd, const void* buf, size_t count) {
  const WriteFn next = real_write();
  if (next == nullptr) {
    errno = ENOSYS;
    return -1;
  }
  if (fd <= 2 || !is_pipe(fd)) return next(fd, buf, count);
  g_pipe_writes.fetch_add(1, std::memory_order_relaxed);
  if (const long ms = delay_ms(); ms > 0) {
    const timespec t{ms / 1000, (ms % 1000) * 1000000L};
    ::nanosleep(&t, nullptr);
  }
  const ssize_t n = next(fd, buf, count);
  if (n < 0 && errno == EPIPE) g_epipe.fetch_add(1, std::memory_order_relaxed);
  return n;
}
