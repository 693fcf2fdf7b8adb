#include "tools/uvdar_tx_loop.hpp"

#include <poll.h>

#include <cerrno>
#include <cstring>

namespace uvdar::tools {

TxLoopResult run_tx_loop(drivers::gpio::EdgeSource& clock, drivers::gpio::OutputLine& led,
                         pipeline::com::LedSchedule& schedule, std::uint64_t max_edges, const std::atomic<bool>& stop,
                         bool stop_when_sent) {
  TxLoopResult r;
  const std::uint64_t to_send = schedule.frames_sent() + schedule.queued_frames();
  while (!stop.load(std::memory_order_relaxed)) {
    if (max_edges && r.edges >= max_edges) return r;
    if (stop_when_sent && schedule.frames_sent() >= to_send) return r;
    pollfd p{clock.fd(), POLLIN, 0};
    const int n = ::poll(&p, 1, 100);
    if (n < 0) {
      if (errno == EINTR) continue;
      r.error = std::string("poll on the trigger line failed: ") + std::strerror(errno);
      return r;
    }
    if (n == 0) continue;
    drivers::gpio::RawEdge e;
    while (clock.read(e)) {
      led.set(schedule.next());
      ++r.edges;
      if (max_edges && r.edges >= max_edges) return r;
    }
  }
  return r;
}

}  // namespace uvdar::tools
