#include "drivers/gpio/trigger_output.hpp"

#include <sys/timerfd.h>
#include <unistd.h>

#include <cmath>
#include <cstdio>

#include "drivers/time_util.hpp"

namespace uvdar::drivers::gpio {

TriggerOutput::TriggerOutput(std::unique_ptr<OutputLine> line, TriggerOutputOptions options)
    : line_(std::move(line)), options_(std::move(options)) {
  timer_fd_ = timerfd_create(CLOCK_MONOTONIC, TFD_NONBLOCK | TFD_CLOEXEC);
}

TriggerOutput::~TriggerOutput() {
  stop();
  if (timer_fd_ >= 0) ::close(timer_fd_);
}

std::string TriggerOutput::describe() const {
  char buf[96];
  std::snprintf(buf, sizeof buf, ", pulse %.0f us after each edge, %.0f us wide", options_.delay_us,
                options_.pulse_width_us);
  return line_->describe() + buf;
}

std::string TriggerOutput::start() {
  if (timer_fd_ < 0) return "trigger output: cannot create a timerfd";
  state_ = State::kIdle;
  return line_->open();
}

void TriggerOutput::stop() {
  itimerspec off{};
  if (timer_fd_ >= 0) timerfd_settime(timer_fd_, 0, &off, nullptr);
  if (state_ == State::kHigh) line_->set(false);
  state_ = State::kIdle;
  line_->close();
}

void TriggerOutput::arm_at(std::int64_t t) {
  itimerspec when{};
  if (t <= 0) t = 1;  // 0 would disarm the timer
  when.it_value.tv_sec = t / 1'000'000'000;
  when.it_value.tv_nsec = t % 1'000'000'000;
  timerfd_settime(timer_fd_, TFD_TIMER_ABSTIME, &when, nullptr);
}

void TriggerOutput::on_edge(const ClockEdge& edge) {
  if (state_ != State::kIdle) {
    skipped_.fetch_add(1, std::memory_order_relaxed);
    return;
  }
  target_ns_ = edge.t_mono_ns + std::int64_t(std::llround(options_.delay_us * 1e3));
  state_ = State::kArmed;
  arm_at(target_ns_);  // in the past: fires at once
}

void TriggerOutput::on_timer() {
  std::uint64_t expirations = 0;
  if (::read(timer_fd_, &expirations, sizeof expirations) != sizeof expirations) return;
  if (state_ == State::kArmed) {
    line_->set(true);
    const std::int64_t now = mono_ns();
    if (now - target_ns_ > std::int64_t(options_.late_tolerance_us * 1e3)) late_.fetch_add(1, std::memory_order_relaxed);
    state_ = State::kHigh;
    arm_at(std::max(now, target_ns_) + std::int64_t(std::llround(options_.pulse_width_us * 1e3)));
  } else if (state_ == State::kHigh) {
    line_->set(false);
    state_ = State::kIdle;
    pulses_.fetch_add(1, std::memory_order_relaxed);
  }
}

}  // namespace uvdar::drivers::gpio
