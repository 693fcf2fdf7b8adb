#include "drivers/aravis/receive_buffer.hpp"

#include <algorithm>
#include <fstream>
#include <sstream>

namespace uvdar::drivers::aravis {

std::string receive_buffer_warning(const ReceiveBufferFacts& f) {
  if (f.packet_socket || f.frame_bytes == 0 || f.rmem_max == 0) return {};
  // The kernel doubles what it grants; each packet is charged up to twice its payload.
  const std::size_t granted = 2 * std::min(f.requested_bytes, f.rmem_max);
  const std::size_t needed = 2 * 2 * f.frame_bytes;  // two frames, at twice their payload
  if (granted >= needed) return {};
  std::ostringstream m;
  m << "the GigE stream's receive buffer is " << granted / 1024 << " KiB (net.core.rmem_max = " << f.rmem_max
    << "), a frame is " << f.frame_bytes / 1024 << " KiB: frames will arrive incomplete whenever the stream "
    << "thread is late. Raise it (sysctl -w net.core.rmem_max=" << std::max<std::size_t>(needed, 4u << 20)
    << "; the uvdar-rx package sets it in /usr/lib/sysctl.d), or grant CAP_NET_RAW so Aravis reads the stream "
    << "through its packet socket";
  return m.str();
}

ReceiveBufferFacts read_receive_buffer_facts(std::size_t frame_bytes, std::size_t requested_bytes) {
  ReceiveBufferFacts f;
  f.frame_bytes = frame_bytes;
  f.requested_bytes = requested_bytes;
  if (std::ifstream in("/proc/sys/net/core/rmem_max"); in) in >> f.rmem_max;
  // CapEff is a hex mask; CAP_NET_RAW is bit 13.
  std::ifstream status("/proc/self/status");
  for (std::string line; std::getline(status, line);) {
    if (line.rfind("CapEff:", 0) != 0) continue;
    unsigned long long mask = 0;
    std::istringstream(line.substr(7)) >> std::hex >> mask;
    f.packet_socket = (mask >> 13) & 1u;
  }
  return f;
}

}  // namespace uvdar::drivers::aravis
