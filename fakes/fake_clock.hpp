#pragma once
// The fake trigger clock. Free-running, it is a timerfd at the nominal rate and stamps
// each edge with its scheduled time, like a kernel GPIO event. In manual mode a test
// injects edges (and gaps) with exact timestamps; both are served through the same
// pollable fd, so the capture loop cannot tell them from a GPIO line.
#include <atomic>
#include <cstdint>
#include <string>

#include "drivers/trigger_clock.hpp"
#include "pipeline/spsc_ring.hpp"

namespace uvdar::fakes {

struct FakeClockOptions {
  bool manual = false;                  // edges only from inject()
  double missed_edge_probability = 0;   // timer mode: edges the "kernel" never delivers
  std::uint32_t seed = 1;               // which edges are missed (deterministic)
};

class FakeClock final : public drivers::TriggerClock {
 public:
  FakeClock(double rate_hz, FakeClockOptions options);
  ~FakeClock() override;
  std::string describe() const override;
  std::string start() override;
  void stop() override;
  int fd() const override { return fd_; }
  bool read(drivers::ClockEdge& edge) override;
  double nominal_rate_hz() const override { return rate_hz_; }
  std::uint64_t missed_edges() const override { return missed_.load(std::memory_order_relaxed); }

  // Manual mode, from one test thread: an edge at t_mono_ns. skip_edges > 0 first skips
  // that many sequence numbers (edges the "kernel" never delivered).
  bool inject(std::int64_t t_mono_ns, std::uint64_t skip_edges = 0);

 private:
  double rate_hz_;
  FakeClockOptions options_;
  int fd_ = -1;
  std::int64_t period_ns_ = 0;
  std::int64_t start_ns_ = 0;
  std::uint64_t pending_ = 0;
  std::uint64_t next_seq_ = 0;
  std::uint64_t inject_seq_ = 0;  // injector's running sequence
  std::atomic<std::uint64_t> missed_{0};
  pipeline::SpscRing<drivers::ClockEdge> injected_{256};
};

}  // namespace uvdar::fakes
