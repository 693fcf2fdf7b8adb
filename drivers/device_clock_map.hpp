#pragma once
// Maps a camera's own frame timestamps onto the host's CLOCK_MONOTONIC.
//
// Pairing a triggered frame with its clock edge by arrival time inherits every delivery
// delay (the network, the USB stack, the scheduler on a loaded drone computer), and a frame
// more than 0.75 period late gets the next edge's number. The camera stamps each frame when
// it exposes it, without that jitter, but on its own clock. The offset host - device is
// estimated as the smallest (arrival - device timestamp) of the recent frames: the
// least-delayed delivery, which every other frame's delay only adds to. The estimate
// follows clock drift (100 ppm is 0.1 ms per second) because it is the minimum of a sliding
// window, and restarts when the device clock jumps (a camera reset, a reopened stream).
//
// Thread-bound (the capture thread); no allocation.
#include <array>
#include <cstddef>
#include <cstdint>

namespace uvdar::drivers {

class DeviceClockMap {
 public:
  static constexpr std::size_t kWindow = 64;  // frames (about 2 s at 30 Hz)
  // A device time this far from the prediction is a jump of the device clock, not delay.
  static constexpr std::int64_t kJumpNs = 1'000'000'000;

  // The host time of a frame stamped `device_ns` by the camera that arrived at
  // `arrival_ns` (CLOCK_MONOTONIC): never later than arrival.
  std::int64_t to_host(std::int64_t device_ns, std::int64_t arrival_ns);
  void reset() { count_ = next_ = 0; }
  // Frames in the current estimate (0 after a reset or a jump).
  [[nodiscard]] std::size_t samples() const { return count_; }
  [[nodiscard]] std::uint64_t jumps() const { return jumps_; }
  // The current host - device offset (the smallest of the window); 0 before any frame.
  [[nodiscard]] std::int64_t offset_ns() const { return offset_; }

 private:
  std::array<std::int64_t, kWindow> offsets_{};  // arrival - device, ring
  std::size_t count_ = 0, next_ = 0;
  std::int64_t offset_ = 0;
  std::uint64_t jumps_ = 0;
};

}  // namespace uvdar::drivers
