#pragma once
// uvdar-tx's loop: on every selected edge of the trigger clock (the cameras' clock), the
// LED line shows the schedule's next level (pipeline/com_schedule.hpp). Behind the GPIO
// seams (drivers/gpio/edge_source.hpp), so it runs on the fake lines in tests.
#include <atomic>
#include <cstdint>
#include <string>

#include "drivers/gpio/edge_source.hpp"
#include "pipeline/com_schedule.hpp"

namespace uvdar::tools {

struct TxLoopResult {
  std::uint64_t edges = 0;
  std::string error;  // empty: stopped or reached max_edges
};

// Runs until `max_edges` edges (0: no limit), `stop`, or, with `stop_when_sent`, until the
// queue has been sent. Waits for edges with poll(): `stop` is seen within 100 ms.
TxLoopResult run_tx_loop(drivers::gpio::EdgeSource& clock, drivers::gpio::OutputLine& led,
                         pipeline::com::LedSchedule& schedule, std::uint64_t max_edges, const std::atomic<bool>& stop,
                         bool stop_when_sent = false);

}  // namespace uvdar::tools
