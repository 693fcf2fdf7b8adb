#pragma once
// Trigger-output mode: the daemon drives the camera's trigger input from a GPIO output,
// timed from the input clock. Each input edge arms an absolute CLOCK_MONOTONIC timerfd at
// edge + delay; when it fires the line goes high, and after pulse width low again. The
// capture loop polls fd() beside the clock, so no thread sleeps and nothing is allocated.
// An edge that arrives while a pulse is still pending is skipped and counted (the pulse is
// wider than the period); a pulse that starts more than late_tolerance after its target is
// counted as late (the capture thread was not scheduled in time).
//
// Thread-bound: the capture thread.
#include <atomic>
#include <cstdint>
#include <memory>
#include <string>

#include "drivers/gpio/edge_source.hpp"
#include "drivers/trigger_clock.hpp"

namespace uvdar::drivers::gpio {

struct TriggerOutputOptions {
  LineAddress line;
  double delay_us = 0;
  double pulse_width_us = 100;
  double late_tolerance_us = 200;
};

class TriggerOutput {
 public:
  TriggerOutput(std::unique_ptr<OutputLine> line, TriggerOutputOptions options);
  ~TriggerOutput();
  std::string start();
  void stop();
  [[nodiscard]] std::string describe() const;
  [[nodiscard]] int fd() const { return timer_fd_; }
  void on_edge(const ClockEdge& edge);
  // Call when fd() is readable: raises or lowers the line.
  void on_timer();

  [[nodiscard]] std::uint64_t pulses() const { return pulses_.load(std::memory_order_relaxed); }
  [[nodiscard]] std::uint64_t skipped() const { return skipped_.load(std::memory_order_relaxed); }
  [[nodiscard]] std::uint64_t late() const { return late_.load(std::memory_order_relaxed); }

 private:
  enum class State : std::uint8_t { kIdle, kArmed, kHigh };
  void arm_at(std::int64_t t_mono_ns);

  std::unique_ptr<OutputLine> line_;
  TriggerOutputOptions options_;
  int timer_fd_ = -1;
  State state_ = State::kIdle;
  std::int64_t target_ns_ = 0;
  std::atomic<std::uint64_t> pulses_{0}, skipped_{0}, late_{0};
};

}  // namespace uvdar::drivers::gpio
