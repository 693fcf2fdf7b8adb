#include "drivers/replay_camera.hpp"

#include <sys/eventfd.h>
#include <sys/timerfd.h>
#include <unistd.h>

#include <cmath>
#include <new>

#include "drivers/recording.hpp"
#include "drivers/time_util.hpp"
#include "pipeline/frame_pool.hpp"

namespace uvdar::drivers {

namespace {

class ReplayCamera final : public Camera {
 public:
  ReplayCamera(const CameraSpec& spec, ReplayOptions opt) : spec_(spec), opt_(std::move(opt)) {}
  ~ReplayCamera() override {
    if (timer_fd_ >= 0) ::close(timer_fd_);
    if (release_fd_ >= 0) ::close(release_fd_);
  }

  std::string open() {
    if (std::string err = reader_.open(opt_.path); !err.empty()) return err;
    if (std::string err = reader_.probe_size(width_, height_); !err.empty()) return err;
    timer_fd_ = timerfd_create(CLOCK_MONOTONIC, TFD_NONBLOCK | TFD_CLOEXEC);
    release_fd_ = eventfd(0, EFD_NONBLOCK | EFD_CLOEXEC);
    if (timer_fd_ < 0 || release_fd_ < 0) return "replay: cannot create timer/event fds";
    return {};
  }

  std::string describe() const override {
    return "replay of " + opt_.path + " (" + std::to_string(reader_.entries().size()) + " frames, " +
           (opt_.speed > 0 ? "speed x" + std::to_string(opt_.speed) : std::string("as fast as possible")) + ")";
  }
  Validation validate(CameraSettings& s) const override {
    Validation v;
    if (s.roi.width != 0 && (s.roi.width != width_ || s.roi.height != height_)) {
      v.adjusted("replay: ROI follows the recording (" + std::to_string(width_) + "x" + std::to_string(height_) + ")");
      s.roi = {0, 0, width_, height_};
    }
    if (s.trigger != TriggerMode::kFreeRun) {
      v.adjusted("replay: paced by the recording's timestamps, trigger mode set to free-run");
      s.trigger = TriggerMode::kFreeRun;
    }
    return v;
  }
  std::string configure(const CameraSettings&) override { return {}; }

  std::string start() override {
    try {  // the size is within pipeline::kMaxFramePixels (probe_size), the machine may still say no
      pool_ = std::make_unique<pipeline::FramePool>(spec_.buffers, width_, height_);
    } catch (const std::bad_alloc&) {
      return "replay: cannot allocate " + std::to_string(spec_.buffers) + " frame buffers of " +
             std::to_string(width_) + "x" + std::to_string(height_) + " (lower camera.buffers)";
    }
    pool_->set_release_fd(release_fd_);
    next_ = 0;
    ended_ = false;
    start_mono_ = mono_ns();
    arm_next();
    return {};
  }
  void stop() override {
    itimerspec off{};
    timerfd_settime(timer_fd_, 0, &off, nullptr);
  }

  int event_fd() const override { return opt_.speed > 0 ? timer_fd_ : release_fd_; }
  bool wants_clock() const override { return false; }
  int width() const override { return width_; }
  int height() const override { return height_; }

  AcquireResult acquire(pipeline::FrameHandle& frame, CameraEvent& event) override {
    const auto& entries = reader_.entries();
    if (ended_) return AcquireResult::kNothing;
    if (next_ >= entries.size()) {
      ended_ = true;
      event = {CameraEventKind::kEndOfStream, "replay finished after " + std::to_string(entries.size()) + " frames"};
      return AcquireResult::kEvent;
    }
    std::uint64_t tmp;
    if (opt_.speed > 0) {
      if (mono_ns() < due_ns(next_)) {
        (void)!::read(timer_fd_, &tmp, sizeof tmp);
        return AcquireResult::kNothing;
      }
    } else {
      (void)!::read(release_fd_, &tmp, sizeof tmp);
    }
    const int slot = pool_->acquire();
    const RecordingEntry& e = entries[next_];
    frame.meta = {};
    frame.meta.camera_id = spec_.id;
    frame.meta.trigger_seq = e.seq;
    frame.meta.t_trigger_real_ns = e.t_trigger_ns;  // the recorded time of the trigger
    frame.meta.t_trigger_mono_ns = opt_.speed > 0 ? due_ns(next_) : mono_ns();
    frame.meta.exposure_us = e.exposure_us;
    ++next_;
    if (slot < 0) {
      // Paced replay with every buffer still in the pipeline: the frame is lost, as a real
      // camera loses it; it becomes a gap downstream.
      frame.meta.status = pipeline::BufferStatus::kLost;
      arm_next();
      return AcquireResult::kBadFrame;
    }
    const std::string err = reader_.read_frame(next_ - 1, pool_->data(std::size_t(slot)), width_, height_);
    arm_next();
    if (!err.empty()) {
      pool_->release(std::uint32_t(slot));
      frame.meta.status = pipeline::BufferStatus::kIncomplete;
      last_error_ = err;
      return AcquireResult::kBadFrame;
    }
    frame.view = pool_->view(std::size_t(slot));
    frame.releaser = pool_.get();
    frame.buffer_index = std::uint32_t(slot);
    return AcquireResult::kFrame;
  }

  [[nodiscard]] const std::string& last_error() const { return last_error_; }

 private:
  std::int64_t due_ns(std::size_t i) const {
    const auto& entries = reader_.entries();
    const double dt = double(entries[i].t_trigger_ns - entries[0].t_trigger_ns) / opt_.speed;
    return start_mono_ + std::int64_t(dt);
  }
  void arm_next() {
    if (opt_.speed <= 0) {
      const std::uint64_t one = 1;  // kick the fd so the capture loop asks again
      (void)!::write(release_fd_, &one, sizeof one);
      return;
    }
    if (next_ >= reader_.entries().size()) {
      itimerspec soon{};
      soon.it_value.tv_nsec = 1000;  // deliver end-of-stream promptly
      timerfd_settime(timer_fd_, 0, &soon, nullptr);
      return;
    }
    const std::int64_t due = std::max<std::int64_t>(due_ns(next_), 1);
    itimerspec at{};
    at.it_value.tv_sec = due / 1'000'000'000;
    at.it_value.tv_nsec = due % 1'000'000'000;
    timerfd_settime(timer_fd_, TFD_TIMER_ABSTIME, &at, nullptr);
  }

  CameraSpec spec_;
  ReplayOptions opt_;
  RecordingReader reader_;
  int width_ = 0, height_ = 0;
  int timer_fd_ = -1, release_fd_ = -1;
  std::unique_ptr<pipeline::FramePool> pool_;
  std::size_t next_ = 0;
  bool ended_ = false;
  std::int64_t start_mono_ = 0;
  std::string last_error_;
};

}  // namespace

std::unique_ptr<Camera> make_replay_camera(const CameraSpec& spec, std::string& error) {
  const auto* opt = std::any_cast<ReplayOptions>(&spec.options);
  if (!opt || opt->path.empty()) {
    error = "replay camera " + std::to_string(spec.id) + ": set replay.path to a recording directory";
    return nullptr;
  }
  if (opt->speed < 0) {
    error = "replay camera " + std::to_string(spec.id) + ": replay.speed must be >= 0 (0 = as fast as possible)";
    return nullptr;
  }
  auto cam = std::make_unique<ReplayCamera>(spec, *opt);
  if (std::string err = cam->open(); !err.empty()) {
    error = err;
    return nullptr;
  }
  return cam;
}

}  // namespace uvdar::drivers
