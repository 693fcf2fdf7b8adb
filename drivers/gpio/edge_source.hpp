#pragma once
// The thin seam under a GPIO trigger clock: something that delivers timestamped edges
// through a pollable fd. The libgpiod v1 adapter (gpiod_v1.hpp) is one; the fake in
// fakes/fake_gpio.hpp is another (an eventfd with inject()), so the clock logic above it
// (debounce, sequence numbers, missed edges) is tested with exact timestamps. A libgpiod
// v2 adapter (Debian 13) sits beside the v1 one behind the same two interfaces.
//
// Thread-bound: open/close from the owner; fd()/read() from the capture thread.
#include <cstdint>
#include <string>

#include "drivers/trigger_clock.hpp"

namespace uvdar::drivers::gpio {

enum class EdgeSelect : std::uint8_t { kRising, kFalling, kBoth };

struct RawEdge {
  EdgeKind kind = EdgeKind::kRising;
  std::int64_t t_mono_ns = 0;  // kernel event timestamp (CLOCK_MONOTONIC)
};

class EdgeSource {
 public:
  virtual ~EdgeSource() = default;
  virtual std::string describe() const = 0;
  virtual std::string open(EdgeSelect edges) = 0;  // error text, empty on success
  virtual void close() = 0;
  virtual int fd() const = 0;  // readable when read() has an edge
  // One edge; false when none is pending (the fd is non-blocking).
  virtual bool read(RawEdge& edge) = 0;
};

// An output line (the trigger-output mode drives a camera's trigger input from it).
class OutputLine {
 public:
  virtual ~OutputLine() = default;
  virtual std::string describe() const = 0;
  virtual std::string open() = 0;  // error text, empty on success; the line starts low
  virtual void close() = 0;
  virtual void set(bool high) = 0;
};

// Where a line lives: a chip by name ("gpiochip0"), path ("/dev/gpiochip0"), number ("0")
// or label, and a line by offset or by name (gpio-line-names in the device tree).
struct LineAddress {
  std::string chip = "gpiochip0";
  int offset = -1;       // used when name is empty
  std::string name;      // a line name, searched on every chip when chip is empty
  bool active_low = false;
  [[nodiscard]] std::string describe() const;
};

bool parse_edge_select(const std::string& s, EdgeSelect& out);
const char* to_string(EdgeSelect e);

}  // namespace uvdar::drivers::gpio
