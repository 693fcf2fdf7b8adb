#pragma once
// The seam under the V4L2 camera: the few kernel calls it makes. The real one is the
// syscalls; tests put a simulated sensor behind it (fakes/fake_v4l2.hpp), since no
// /dev/video device, vivid or v4l2loopback can exist on the build machines. Every call
// returns 0 (or an fd / a mapping) on success and -errno on failure, so the camera's error
// paths are exercised by the fake exactly as the kernel would drive them.
//
// ioctl() must be callable from two threads at once (QBUF from a releasing pipeline stage,
// DQBUF from the capture thread): the kernel serialises them per device.
#include <sys/types.h>

#include <memory>
#include <string>

namespace uvdar::drivers::v4l2 {

class V4l2Io {
 public:
  virtual ~V4l2Io() = default;
  virtual int open(const std::string& path) = 0;  // O_RDWR | O_NONBLOCK; fd or -errno
  virtual void close(int fd) = 0;
  virtual int ioctl(int fd, unsigned long request, void* arg) = 0;
  virtual void* mmap(std::size_t length, int fd, off_t offset) = 0;  // nullptr on failure
  virtual void munmap(void* addr, std::size_t length) = 0;
};

std::unique_ptr<V4l2Io> make_kernel_v4l2_io();

}  // namespace uvdar::drivers::v4l2
