// platform/thread/signal_mask.hpp: a write to a pipe whose reader is gone,
// with and without ScopedSigpipeBlock (what GStreamer does when its plug-in
// scanner dies, see opencv_video_plugin.cpp).
#include <cerrno>
#include <csignal>

#include <fcntl.h>
#include <pthread.h>
#include <unistd.h>

#include <gtest/gtest.h>

#include "platform/thread/signal_mask.hpp"

namespace handcap::platform {
namespace {

// The write end of a pipe whose read end is already closed.
int broken_pipe() {
  int fds[2];
  if (::pipe2(fds, O_CLOEXEC) != 0) return -1;
  ::close(fds[0]);
  return fds[1];
}

bool sigpipe_blocked() {
  sigset_t mask;
  ::pthread_sigmask(SIG_BLOCK, nullptr, &mask);
  return ::sigismember(&mask, SIGPIPE) == 1;
}

bool sigpipe_pending() {
  sigset_t pending;
  ::sigpending(&pending);
  return ::sigismember(&pending, SIGPIPE) == 1;
}

TEST(PlatformSignalMask, WithoutTheGuardAWriteToABrokenPipeKillsTheProcess) {
  // What the engine did before the guard (exit status 141 from the shell).
  // The default ("fast") death-test style forks without exec, which also
  // works under user-mode QEMU.
  EXPECT_EXIT(
      {
        const int fd = broken_pipe();
        const char byte = 'x';
        [[maybe_unused]] const ssize_t n = ::write(fd, &byte, 1);
        std::_Exit(0);
      },
      ::testing::KilledBySignal(SIGPIPE), "");
}

TEST(PlatformSignalMask, InsideTheGuardTheWriteFailsWithEpipeAndTheSignalIsDiscarded) {
  ASSERT_FALSE(sigpipe_blocked());
  const int fd = broken_pipe();
  ASSERT_GE(fd, 0);
  {
    const ScopedSigpipeBlock guard;
    EXPECT_TRUE(sigpipe_blocked());
    const char byte = 'x';
    errno = 0;
    EXPECT_EQ(::write(fd, &byte, 1), -1);
    EXPECT_EQ(errno, EPIPE);
    EXPECT_TRUE(sigpipe_pending());  // raised, held back by the mask
  }
  // Had the signal survived the guard, unblocking it would have ended the test.
  EXPECT_FALSE(sigpipe_pending());
  EXPECT_FALSE(sigpipe_blocked());
  ::close(fd);
}

TEST(PlatformSignalMask, ACallersOwnBlockAndPendingSignalAreLeftToTheCaller) {
  sigset_t pipe;
  ::sigemptyset(&pipe);
  ::sigaddset(&pipe, SIGPIPE);
  ASSERT_EQ(::pthread_sigmask(SIG_BLOCK, &pipe, nullptr), 0);
  const int fd = broken_pipe();
  ASSERT_GE(fd, 0);
  {
    const ScopedSigpipeBlock guard;
    const char byte = 'x';
    EXPECT_EQ(::write(fd, &byte, 1), -1);
  }
  EXPECT_TRUE(sigpipe_blocked());
  EXPECT_TRUE(sigpipe_pending());
  // Clean up as the caller would: take the signal, then unblock.
  const timespec zero{};
  EXPECT_EQ(::sigtimedwait(&pipe, nullptr, &zero), SIGPIPE);
  ASSERT_EQ(::pthread_sigmask(SIG_UNBLOCK, &pipe, nullptr), 0);
  ::close(fd);
}

}  // namespace
}  // namespace handcap::platform
