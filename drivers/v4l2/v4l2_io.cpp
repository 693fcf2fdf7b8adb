#include "drivers/v4l2/v4l2_io.hpp"

#include <fcntl.h>
#include <sys/ioctl.h>
#include <sys/mman.h>
#include <unistd.h>

#include <cerrno>

namespace uvdar::drivers::v4l2 {

namespace {

class KernelV4l2Io final : public V4l2Io {
 public:
  int open(const std::string& path) override {
    const int fd = ::open(path.c_str(), O_RDWR | O_NONBLOCK | O_CLOEXEC);
    return fd >= 0 ? fd : -errno;
  }
  void close(int fd) override { ::close(fd); }
  int ioctl(int fd, unsigned long request, void* arg) override {
    int rc;
    do rc = ::ioctl(fd, request, arg);
    while (rc < 0 && errno == EINTR);
    return rc < 0 ? -errno : rc;
  }
  void* mmap(std::size_t length, int fd, off_t offset) override {
    void* p = ::mmap(nullptr, length, PROT_READ | PROT_WRITE, MAP_SHARED, fd, offset);
    return p == MAP_FAILED ? nullptr : p;
  }
  void munmap(void* addr, std::size_t length) override { ::munmap(addr, length); }
};

}  // namespace

std::unique_ptr<V4l2Io> make_kernel_v4l2_io() { return std::make_unique<KernelV4l2Io>(); }

}  // namespace uvdar::drivers::v4l2
