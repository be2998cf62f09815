// SIGPIPE held back in the calling thread while a library runs helper
// processes on pipes.
//
// Why: GStreamer (OpenCV's fallback demuxer) scans its plug-ins on first use
// by spawning gst-plugin-scanner and writing requests to its stdin. When the
// helper dies first (it cannot run: user-mode QEMU without binfmt_misc, a
// broken install), the write raises SIGPIPE, whose default action kills the
// whole engine (exit status 141) instead of letting the library report an
// error. With the signal blocked, the write fails with EPIPE, GStreamer logs
// "External plugin loader failed" and the open is refused like any file.
//
// SIGPIPE from a write is sent to the writing thread, so blocking it in the
// one thread that calls into the library is enough; threads the library
// starts meanwhile inherit the blocked mask (their writes then fail with EPIPE
// too). The handcap program itself ignores SIGPIPE (apps/handcap/main.cpp:
// a closed stdout is an output error, exit 5); this guard is for processes
// that keep the default disposition, such as the tests.
//
// Header-only: the video plug-in (libhandcap_video.so) links nothing of
// handcap. Neither member allocates; each makes two or three system calls.
#pragma once

#include <csignal>
#include <ctime>

#include <pthread.h>

namespace handcap::platform {

class ScopedSigpipeBlock {
 public:
  ScopedSigpipeBlock() noexcept {
    const sigset_t pipe = sigpipe_set();
    sigset_t before;
    if (::pthread_sigmask(SIG_BLOCK, &pipe, &before) != 0) return;
    // Already blocked by the caller: theirs to handle, a pending one included.
    owned_ = ::sigismember(&before, SIGPIPE) == 0;
  }

  // Discards a SIGPIPE raised while blocked, then unblocks it. A pending
  // SIGPIPE sent to the whole process (kill -PIPE) in that window is
  // discarded too: standard signals do not queue, and no write of the
  // caller's was in flight.
  ~ScopedSigpipeBlock() {
    if (!owned_) return;
    const sigset_t pipe = sigpipe_set();
    sigset_t pending;
    if (::sigpending(&pending) == 0 && ::sigismember(&pending, SIGPIPE) == 1) {
      const timespec zero{};
      while (::sigtimedwait(&pipe, nullptr, &zero) == SIGPIPE) {
      }
    }
    ::pthread_sigmask(SIG_UNBLOCK, &pipe, nullptr);
  }

  ScopedSigpipeBlock(const ScopedSigpipeBlock&) = delete;
  ScopedSigpipeBlock& operator=(const ScopedSigpipeBlock&) = delete;

 private:
  static sigset_t sigpipe_set() noexcept {
    sigset_t set;
    ::sigemptyset(&set);
    ::sigaddset(&set, SIGPIPE);
    return set;
  }

  bool owned_ = false;  // this guard blocked SIGPIPE and must unblock it
};

}  // namespace handcap::platform
