#pragma once
// A source of trigger-clock edges: the GPIO line wired to the LED transmitter's clock, or a
// fake. It exposes a pollable fd so one poll loop serves every backend.
//
// Thread-bound: start/stop from the owner; fd()/read() from the capture thread.
#include <any>
#include <cstdint>
#include <string>

namespace uvdar::drivers {

enum class EdgeKind : std::uint8_t { kRising, kFalling };

struct ClockEdge {
  EdgeKind kind = EdgeKind::kRising;
  std::int64_t t_mono_ns = 0;  // kernel-style event timestamp (CLOCK_MONOTONIC)
  std::uint64_t seq = 0;       // running edge count; a jump means edges were missed
};

class TriggerClock {
 public:
  virtual ~TriggerClock() = default;
  virtual std::string describe() const = 0;
  virtual std::string start() = 0;  // error text, empty on success
  virtual void stop() = 0;
  virtual int fd() const = 0;       // readable when read() has an edge
  virtual bool read(ClockEdge& edge) = 0;
  virtual double nominal_rate_hz() const = 0;
  virtual std::uint64_t missed_edges() const { return 0; }
};

struct ClockSpec {
  std::string backend = "fake";
  double rate_hz = 60.0;
  std::any options;  // backend-specific, filled by the config loader
};

}  // namespace uvdar::drivers
