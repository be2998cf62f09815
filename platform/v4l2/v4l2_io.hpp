// The system calls the V4L2 source makes, behind an interface so tests run the
// real capture code against a fake device (tests/unit/test_platform_v4l2.cpp).
// Same contracts as the syscalls: -1 (or MAP_FAILED) and errno on failure.
#pragma once

#include <cstddef>

#include <poll.h>
#include <sys/types.h>

namespace handcap::platform {

class V4l2Io {
 public:
  virtual ~V4l2Io() = default;
  virtual int open(const char* path, int flags) = 0;
  virtual int close(int fd) = 0;
  virtual int ioctl(int fd, unsigned long request, void* arg) = 0;
  virtual void* mmap(size_t length, int prot, int flags, int fd, off_t offset) = 0;
  virtual int munmap(void* addr, size_t length) = 0;
  virtual int poll(pollfd* fds, nfds_t count, int timeout_ms) = 0;
};

// The real syscalls (ioctl retried on EINTR). A process-wide stateless object.
V4l2Io& system_v4l2_io();

// "YUYV" from a V4L2 fourcc (non-printable bytes as '.').
void fourcc_to_chars(unsigned int fourcc, char out[5]) noexcept;

}  // namespace handcap::platform
