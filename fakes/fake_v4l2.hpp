#pragma once
// A simulated V4L2 mono sensor behind the V4l2Io seam (drivers/v4l2/v4l2_io.hpp): it
// answers the ioctls the V4L2 camera makes (caps, formats, controls, buffer requests,
// queue/dequeue, stream on/off) as a kernel driver would, with buffers in its own memory.
// A test produces frames (fills the oldest queued buffer with a driver timestamp and
// sequence number), flags errors, drops frames, unplugs and replugs the device.
#include <cstdint>
#include <deque>
#include <functional>
#include <map>
#include <mutex>
#include <string>
#include <vector>

#include "drivers/v4l2/v4l2_io.hpp"

namespace uvdar::fakes {

struct FakeV4l2Config {
  std::string path = "/dev/video0";
  int width = 752, height = 480;
  std::vector<std::uint32_t> formats;          // fourccs offered; empty = GREY and Y10
  bool has_trigger_control = true;             // a "Trigger Mode" control, as sensor drivers add
  bool monotonic_timestamps = true;
};

class FakeV4l2Device final : public drivers::v4l2::V4l2Io {
 public:
  explicit FakeV4l2Device(FakeV4l2Config config);
  ~FakeV4l2Device() override;

  int open(const std::string& path) override;
  void close(int fd) override;
  int ioctl(int fd, unsigned long request, void* arg) override;
  void* mmap(std::size_t length, int fd, off_t offset) override;
  void munmap(void*, std::size_t) override {}

  // Fills the oldest queued buffer (bytes = bytesperline * height) and marks it done.
  // False when no buffer is queued: the driver drops the frame (its sequence number is
  // used up, as a real driver's is).
  using Fill = std::function<void(std::uint8_t* data, std::size_t bytes, std::uint32_t bytes_per_line)>;
  bool produce(const Fill& fill, std::int64_t t_mono_ns, bool error_flag = false, std::uint32_t bytes_used = 0);
  void unplug();  // the device vanishes: DQBUF fails with ENODEV, open with ENOENT
  void replug();

  [[nodiscard]] std::int32_t control(const std::string& name) const;
  [[nodiscard]] std::uint32_t pixel_format() const;
  [[nodiscard]] bool streaming() const;
  [[nodiscard]] std::size_t queued() const;
  [[nodiscard]] int opens() const;

 private:
  struct Control {
    std::uint32_t id;
    std::string name;
    std::int32_t min, max, value;
  };
  struct Buffer {
    std::vector<std::uint8_t> data;
    std::uint32_t bytes_used = 0, flags = 0, sequence = 0;
    std::int64_t t_ns = 0;
  };
  int do_ioctl(unsigned long request, void* arg);

  FakeV4l2Config config_;
  mutable std::mutex mutex_;  // the camera calls from two threads, the test from a third
  int fd_ = -1;               // the open handle: an eventfd, readable while a buffer is done
  bool plugged_ = true, streaming_ = false;
  int opens_ = 0;
  std::uint32_t pixel_format_ = 0, bytes_per_line_ = 0;
  std::vector<Control> controls_;
  std::vector<Buffer> buffers_;
  std::vector<std::vector<std::uint8_t>> graveyard_;  // memory of closed sessions, still mapped
  std::deque<std::uint32_t> queued_, done_;
  std::uint32_t sequence_ = 0;
};

}  // namespace uvdar::fakes
