#include "fakes/fake_camera.hpp"

#include <sys/eventfd.h>
#include <sys/timerfd.h>
#include <unistd.h>

#include <array>
#include <cmath>
#include <random>

#include "drivers/time_util.hpp"
#include "fakes/fake_clock.hpp"
#include "fakes/frame_renderer.hpp"
#include "pipeline/frame_pool.hpp"

namespace uvdar::fakes {

namespace {

class FakeCamera final : public drivers::Camera {
 public:
  FakeCamera(const drivers::CameraSpec& spec, std::shared_ptr<const SceneModel> scene)
      : spec_(spec),
        scene_(std::move(scene)),
        renderer_(scene_),
        width_(scene_->model().width()),
        height_(scene_->model().height()) {
    event_fd_ = eventfd(0, EFD_NONBLOCK | EFD_CLOEXEC);
    timer_fd_ = timerfd_create(CLOCK_MONOTONIC, TFD_NONBLOCK | TFD_CLOEXEC);
  }
  ~FakeCamera() override {
    if (event_fd_ >= 0) ::close(event_fd_);
    if (timer_fd_ >= 0) ::close(timer_fd_);
  }

  std::string describe() const override {
    return "fake camera " + std::to_string(width_) + "x" + std::to_string(height_) + ", " +
           std::to_string(scene_->scene().transmitters.size()) + " transmitters, " + scene_->model().describe();
  }

  drivers::Validation validate(drivers::CameraSettings& s) const override {
    drivers::Validation v;
    if (s.pixel_format != "Mono8") {
      v.adjusted("fake camera renders Mono8 only (asked for " + s.pixel_format + ")");
      s.pixel_format = "Mono8";
    }
    if (s.roi.width != 0 && (s.roi.width != width_ || s.roi.height != height_ || s.roi.x || s.roi.y)) {
      v.adjusted("fake camera: ROI set to the calibration's full frame " + std::to_string(width_) + "x" +
                 std::to_string(height_));
      s.roi = {0, 0, width_, height_};
    }
    if (drivers::externally_triggered(s.trigger)) {
      v.adjusted("fake camera has no trigger input: software trigger on the same clock edges");
      s.trigger = drivers::TriggerMode::kSoftware;
    }
    if (s.exposure_us < 10 || s.exposure_us > 100'000) {
      v.invalid("exposure_us must be in 10..100000");
    }
    if (std::abs(s.exposure_us - scene_->scene().timing.exposure_us) > 0.5)
      v.adjusted("fake camera: exposure follows the scene (" + std::to_string(scene_->scene().timing.exposure_us) +
                 " us); set it in [camera.fake]");
    if (s.trigger == drivers::TriggerMode::kFreeRun && !(s.frame_rate_hz > 0 && s.frame_rate_hz <= 1000))
      v.invalid("frame_rate_hz must be in (0, 1000] for free-run");
    return v;
  }

  std::string configure(const drivers::CameraSettings& s) override {
    settings_ = s;
    return {};
  }

  std::string start() override {
    if (event_fd_ < 0 || timer_fd_ < 0) return "fake camera: cannot create its fds";
    pool_ = std::make_unique<pipeline::FramePool>(spec_.buffers, width_, height_);
    if (settings_.trigger == drivers::TriggerMode::kFreeRun) {
      const std::int64_t period = std::int64_t(std::llround(1e9 / settings_.frame_rate_hz));
      free_run_start_ = drivers::mono_ns() + period;
      free_run_period_ = period;
      itimerspec t{};
      t.it_value.tv_sec = free_run_start_ / 1'000'000'000;
      t.it_value.tv_nsec = free_run_start_ % 1'000'000'000;
      t.it_interval.tv_sec = period / 1'000'000'000;
      t.it_interval.tv_nsec = period % 1'000'000'000;
      timerfd_settime(timer_fd_, TFD_TIMER_ABSTIME, &t, nullptr);
    }
    truth_.reserve(scene_->scene().transmitters.size() * 4);
    return {};
  }

  void stop() override {
    itimerspec off{};
    timerfd_settime(timer_fd_, 0, &off, nullptr);
  }

  bool wants_clock() const override { return settings_.trigger != drivers::TriggerMode::kFreeRun; }
  int event_fd() const override { return settings_.trigger == drivers::TriggerMode::kFreeRun ? timer_fd_ : event_fd_; }
  int width() const override { return width_; }
  int height() const override { return height_; }

  void trigger(const drivers::ClockEdge& edge) override {
    if (settings_.trigger == drivers::TriggerMode::kFreeRun) return;
    expose(edge.seq, edge.t_mono_ns);
    const std::uint64_t one = 1;
    (void)!::write(event_fd_, &one, sizeof one);
  }

  drivers::AcquireResult acquire(pipeline::FrameHandle& frame, drivers::CameraEvent&) override {
    std::uint64_t n = 0;
    if (settings_.trigger == drivers::TriggerMode::kFreeRun && ready_count_ == 0) {
      if (::read(timer_fd_, &n, sizeof n) == sizeof n)
        for (std::uint64_t i = 0; i < n; ++i) {
          const std::uint64_t seq = free_run_seq_++;
          expose(seq, free_run_start_ + std::int64_t(seq) * free_run_period_);
        }
    }
    if (ready_count_ == 0) {
      (void)!::read(event_fd_, &n, sizeof n);
      return drivers::AcquireResult::kNothing;
    }
    frame = ready_[ready_head_];
    ready_head_ = (ready_head_ + 1) % ready_.size();
    --ready_count_;
    return frame.meta.status == pipeline::BufferStatus::kComplete ? drivers::AcquireResult::kFrame
                                                                    : drivers::AcquireResult::kBadFrame;
  }

 private:
  void expose(std::uint64_t seq, std::int64_t t_mono) {
    pipeline::FrameHandle h;
    h.meta.camera_id = spec_.id;
    h.meta.trigger_seq = seq;
    h.meta.t_trigger_mono_ns = t_mono;
    h.meta.t_trigger_real_ns = drivers::mono_to_real_ns(t_mono);
    h.meta.exposure_us = std::uint32_t(settings_.exposure_us);
    // The scene's camera may drop frames; with no free buffer the frame is lost too.
    const int slot = scene_->frame_dropped(seq) ? -1 : pool_->acquire();
    if (slot < 0) {
      h.meta.status = pipeline::BufferStatus::kLost;
    } else {
      renderer_.render(seq, pool_->data(std::size_t(slot)), truth_);
      h.view = pool_->view(std::size_t(slot));
      h.releaser = pool_.get();
      h.buffer_index = std::uint32_t(slot);
    }
    if (ready_count_ == ready_.size()) {  // nobody collected: oldest is lost
      const auto& old = ready_[ready_head_];
      old.release();
      ready_head_ = (ready_head_ + 1) % ready_.size();
      --ready_count_;
    }
    ready_[(ready_head_ + ready_count_) % ready_.size()] = h;
    ++ready_count_;
  }

  drivers::CameraSpec spec_;
  std::shared_ptr<const SceneModel> scene_;
  FrameRenderer renderer_;
  drivers::CameraSettings settings_;
  int width_, height_;
  int event_fd_ = -1, timer_fd_ = -1;
  std::unique_ptr<pipeline::FramePool> pool_;
  std::vector<LedTruth> truth_;
  std::array<pipeline::FrameHandle, 16> ready_{};
  std::size_t ready_head_ = 0, ready_count_ = 0;
  std::int64_t free_run_start_ = 0, free_run_period_ = 0;
  std::uint64_t free_run_seq_ = 0;
};

}  // namespace

std::unique_ptr<drivers::Camera> make_fake_camera(const drivers::CameraSpec& spec, std::string& error) {
  const auto* opt = std::any_cast<FakeCameraOptions>(&spec.options);
  if (!opt || !opt->scene) {
    error = "fake camera " + std::to_string(spec.id) + ": no scene given";
    return nullptr;
  }
  return std::make_unique<FakeCamera>(spec, opt->scene);
}

void register_fake_backends(drivers::BackendRegistry& r) {
  r.add_camera("fake", "renders blinking UVDAR drones from a scene description (no hardware)", make_fake_camera);
  r.add_clock("fake", "timerfd at the nominal rate, kernel-style edge timestamps (no hardware)",
              [](const drivers::ClockSpec& spec, std::string& error) -> std::unique_ptr<drivers::TriggerClock> {
                FakeClockOptions opt;
                if (const auto* o = std::any_cast<FakeClockOptions>(&spec.options)) opt = *o;
                if (!opt.manual && !(spec.rate_hz > 0 && spec.rate_hz <= 10'000)) {
                  error = "fake clock: rate_hz must be in (0, 10000]";
                  return nullptr;
                }
                return std::make_unique<FakeClock>(spec.rate_hz, opt);
              });
}

}  // namespace uvdar::fakes
