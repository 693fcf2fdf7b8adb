#pragma once
// Will a GigE Vision stream fit the kernel's receive buffer?
//
// Without CAP_NET_RAW, Aravis reads the stream through an ordinary UDP socket. A camera
// sends each frame as one burst of packets; whatever the receive buffer cannot hold while
// Aravis' stream thread is descheduled is dropped, and the frame comes back incomplete (a
// gap). The kernel grants SO_RCVBUF only up to net.core.rmem_max (doubled for its own
// bookkeeping), and charges each packet its allocation, not its payload: on loopback an
// 8000-byte packet costs a 16 KiB block, so a buffer "twice the frame" holds about one.
// Measured here with Aravis' fake camera, 752x480 Mono8 at 20 Hz: Debian's default
// rmem_max (212992) lost 22 of 28 frames; 4 MiB lost none. With CAP_NET_RAW Aravis uses a
// packet-socket ring instead, which this limit does not apply to.
//
// Pure function of its inputs (the /proc and capability reads are separate), so it is tested.
#include <cstddef>
#include <string>

namespace uvdar::drivers::aravis {

struct ReceiveBufferFacts {
  std::size_t frame_bytes = 0;      // one frame's payload
  std::size_t requested_bytes = 0;  // what the stream asks for (socket_buffer_bytes)
  std::size_t rmem_max = 0;         // /proc/sys/net/core/rmem_max, 0 if unknown
  bool packet_socket = false;       // CAP_NET_RAW: Aravis bypasses the socket buffer
};

// The warning an operator needs, or empty when the buffer holds two frames' allocations.
std::string receive_buffer_warning(const ReceiveBufferFacts& f);

// This machine's facts: net.core.rmem_max and CAP_NET_RAW in the effective set.
ReceiveBufferFacts read_receive_buffer_facts(std::size_t frame_bytes, std::size_t requested_bytes);

}  // namespace uvdar::drivers::aravis
