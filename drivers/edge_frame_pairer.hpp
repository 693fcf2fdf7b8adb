#pragma once
// Hardware-triggered frames carry no edge number: the clock drives the camera's trigger
// input and, on the same wire, a GPIO line the daemon listens to. This pairs each frame
// with its edge by time: a frame arrives `latency` after its edge (exposure, readout,
// transfer), so it belongs to the pending edge nearest arrival - latency, at most 0.75
// period late or 0.25 early (delivery is delayed far more often than hurried). The latency starts from the configured estimate and follows the measured one.
// An edge that no frame claimed once later frames have arrived is an "edge without frame"
// (a lost frame: a gap); a frame with no edge in its window is a "frame without edge"
// (counted and not decoded: its bit position is unknown).
//
// Periodic edges make the pairing ambiguous by whole periods, so the starting estimate
// must be within that window of the truth; the measured latency is reported so an
// operator can check it.
//
// Thread-bound: the capture thread (counters are atomics for the status reader).
#include <array>
#include <atomic>
#include <cstdint>

#include "drivers/device_clock_map.hpp"
#include "drivers/trigger_clock.hpp"

namespace uvdar::drivers {

class EdgeFramePairer {
 public:
  EdgeFramePairer() = default;
  EdgeFramePairer(std::int64_t period_ns, std::int64_t expected_latency_ns) { reset(period_ns, expected_latency_ns); }
  void reset(std::int64_t period_ns, std::int64_t expected_latency_ns);

  void on_edge(const ClockEdge& edge);
  // The frame taken or arrived at t_arrival_ns (CLOCK_MONOTONIC; the camera's timestamp
  // mapped by DeviceClockMap where the camera stamps frames): its edge, or false.
  bool pair(std::int64_t t_arrival_ns, ClockEdge& edge);

  // A camera's frame timestamp on the host clock (DeviceClockMap), to pair by instead of
  // arrival. When the map's offset moves (a less-delayed delivery lowers it, an old one
  // leaves the window), the latency learned in mapped time moves with it: otherwise a spell
  // of late deliveries teaches a latency near a period, and every later frame, mapped right
  // once the deliveries speed up, is given the edge before its own.
  std::int64_t map_device_time(std::int64_t device_ns, std::int64_t arrival_ns);
  // Whether the last map_device_time() came from a settled offset estimate. The estimate
  // is the least delay seen so far, so it is only as good as the fastest delivery in the
  // window, and start-up deliveries are the slowest (threads and buffers cold, the camera's
  // own start: Aravis' fake sent its first frame 100 ms late, and under TSan on a loaded
  // machine two start-up frames came more than 1.5 periods late in a row). A frame mapped
  // with such an estimate takes a later edge's number, so the map settles first: it is
  // trusted after kSettleFrames stamped frames, counted again from a (re)start, a device
  // clock jump, or a frame that lowers the estimate by more than a quarter period (proof
  // that the frames before it were mapped that much too late). Unsettled frames are gaps.
  [[nodiscard]] bool last_mapping_estimated() const { return last_mapping_estimated_; }
  static constexpr int kSettleFrames = 8;
  // A frame the caller will not pair (see above): counted as a frame without edge.
  void skip_frame() { frames_without_edge_.fetch_add(1, std::memory_order_relaxed); }

  [[nodiscard]] std::uint64_t frames_without_edge() const { return frames_without_edge_.load(std::memory_order_relaxed); }
  [[nodiscard]] std::uint64_t edges_without_frame() const { return edges_without_frame_.load(std::memory_order_relaxed); }
  [[nodiscard]] std::int64_t latency_ns() const { return latency_ns_.load(std::memory_order_relaxed); }

 private:
  static constexpr std::size_t kCapacity = 64;  // edges waiting for their frame
  std::array<ClockEdge, kCapacity> pending_{};
  std::size_t head_ = 0, count_ = 0;
  std::int64_t period_ns_ = 16'666'667;
  double latency_ = 0;
  std::atomic<std::int64_t> latency_ns_{0};
  std::atomic<std::uint64_t> frames_without_edge_{0}, edges_without_frame_{0};
  DeviceClockMap device_clock_;
  bool last_mapping_estimated_ = false;
  int settled_frames_ = 0;  // stamped frames since the estimate last (re)started
};

}  // namespace uvdar::drivers
