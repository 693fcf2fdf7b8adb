#pragma once
// The "none" backends: a camera slot that never delivers, and the absence of a trigger
// clock (for free-running or self-paced cameras). Their fds are eventfds that never fire.
#include <sys/eventfd.h>
#include <unistd.h>

#include "drivers/camera.hpp"
#include "drivers/trigger_clock.hpp"

namespace uvdar::drivers {

class NoneCamera final : public Camera {
 public:
  explicit NoneCamera(const CameraSpec& spec)
      : w_(spec.settings.roi.width > 0 ? spec.settings.roi.width : 752),
        h_(spec.settings.roi.height > 0 ? spec.settings.roi.height : 480),
        fd_(eventfd(0, EFD_NONBLOCK | EFD_CLOEXEC)) {}
  ~NoneCamera() override { if (fd_ >= 0) ::close(fd_); }
  std::string describe() const override { return "none (no camera)"; }
  Validation validate(CameraSettings&) const override { return {}; }
  std::string configure(const CameraSettings&) override { return {}; }
  std::string start() override { return {}; }
  void stop() override {}
  int event_fd() const override { return fd_; }
  AcquireResult acquire(pipeline::FrameHandle&, CameraEvent&) override { return AcquireResult::kNothing; }
  int width() const override { return w_; }
  int height() const override { return h_; }
  bool wants_clock() const override { return false; }

 private:
  int w_, h_, fd_;
};

class NoneClock final : public TriggerClock {
 public:
  NoneClock() : fd_(eventfd(0, EFD_NONBLOCK | EFD_CLOEXEC)) {}
  ~NoneClock() override { if (fd_ >= 0) ::close(fd_); }
  std::string describe() const override { return "none (no trigger clock)"; }
  std::string start() override { return {}; }
  void stop() override {}
  int fd() const override { return fd_; }
  bool read(ClockEdge&) override { return false; }
  double nominal_rate_hz() const override { return 0; }

 private:
  int fd_;
};

}  // namespace uvdar::drivers
