#pragma once
// The trigger clock on a GPIO line: edges from an EdgeSource (libgpiod, or the fake), with
// what libgpiod v1 does not do: software debounce (an edge closer than debounce_ns to the
// last accepted one is noise, counted and dropped), a running sequence number, and missed
// edges detected from the period (an interval of ~n periods means n-1 edges the kernel
// never delivered, so the sequence jumps by n and the gap reaches the decoder as erasures).
// The period starts at the nominal rate and follows the transmitter's real clock.
//
// Thread-bound like every TriggerClock.
#include <atomic>
#include <memory>
#include <string>

#include "drivers/gpio/edge_source.hpp"
#include "drivers/trigger_clock.hpp"

namespace uvdar::drivers::gpio {

struct GpioClockOptions {
  LineAddress line;
  EdgeSelect edges = EdgeSelect::kFalling;
  double debounce_us = 50;
};

class GpioClock final : public TriggerClock {
 public:
  // rate_hz: clock cycles per second (with EdgeSelect::kBoth, edges come at twice that).
  GpioClock(std::unique_ptr<EdgeSource> source, double rate_hz, GpioClockOptions options);
  ~GpioClock() override;
  std::string describe() const override;
  std::string start() override;
  void stop() override;
  int fd() const override { return source_->fd(); }
  bool read(ClockEdge& edge) override;
  double nominal_rate_hz() const override { return rate_hz_; }
  std::uint64_t missed_edges() const override { return missed_.load(std::memory_order_relaxed); }

  [[nodiscard]] std::uint64_t bounces() const { return bounces_.load(std::memory_order_relaxed); }
  [[nodiscard]] double measured_period_ns() const { return period_ns_; }

 private:
  std::unique_ptr<EdgeSource> source_;
  double rate_hz_;
  GpioClockOptions options_;
  double nominal_period_ns_;
  double period_ns_;
  std::int64_t debounce_ns_;
  bool have_last_ = false;
  std::int64_t last_t_ = 0;
  std::uint64_t seq_ = 0;
  std::atomic<std::uint64_t> missed_{0};
  std::atomic<std::uint64_t> bounces_{0};
};

}  // namespace uvdar::drivers::gpio
