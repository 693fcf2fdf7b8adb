#pragma once
// Hardware-triggered frames carry no edge number: the clock drives the camera's trigger
// input and, on the same wire, a GPIO line the daemon listens to. This pairs each frame
// with its edge by time: a frame comes `latency` after its edge (exposure, readout,
// transfer), so it belongs to the pending edge near t - latency, at most 0.75 period late
// or 0.25 early (delivery is delayed far more often than hurried). The latency starts from
// the configured estimate and is then the least (t - edge) of the last kLatencySamples
// placed frames: every delay only adds to the least one, so a spell of late frames cannot
// drag it (a mean would, and then a prompt frame lands on the edge before its own). A
// late frame can still teach it alone (the first one placed after a start): then the next
// prompt frame finds no edge in its window, though its own edge came shortly before it,
// with a delay less than the least one. That delay is learned (the frame stays a gap), so
// the run is never numbered one edge late; a delay more than a quarter period below the
// configured estimate is a stray frame of an older edge, not proof.
//
// A frame that cannot be placed with confidence is a gap, never a guess (a wrong edge
// number becomes a wrong bit, so a wrong ID; a gap only costs a bit):
//  - two or more edges in its window (software triggers sent back to back by a capture
//    thread that fell behind: which one the camera answered is unknown);
//  - for a frame's own exposure time (FrameTime::kTaken: a camera timestamp mapped by
//    DeviceClockMap), more than kTakenLateFraction period later than usual: it was exposed
//    near or past half-way to the next edge, where the transmitters show the next bit (3/8
//    leaves 1/8 for the exposure itself; a quarter refused a third of the frames of Aravis'
//    external fake, which polls triggers at 25 Hz: 0-40 ms late at 10 Hz).
//    Its edge is used up (nothing else will answer it). An arrival time late by as much is
//    only delivery jitter: the exposure was on time, so the frame keeps its edge;
//  - for an exposure time, more than kTakenEarlyFraction period earlier than usual: the
//    usual is the fastest, so this is rather the previous edge's frame taken late and mapped
//    past this edge by the clock map's excess (the least delay seen is still too large
//    just after it settles). Its edge stays pending for its own frame;
//  - for a software trigger (on_trigger_sent), a command that went out so late after its
//    clock edge that, with the frame's own lateness added, the exposure came more than
//    kTakenLateFraction period later than usual after the edge: the transmitters may show
//    the next bit, whatever the camera did. Pairing by when the command went out says
//    nothing about that delay (beside stress-ng the capture thread sent triggers 17-20 ms,
//    and once 400 ms, after their edges; the frames were placed, and their wrong bits
//    decoded as a false ID). Its edge is used up.
// An edge that no frame claimed once later frames have arrived is an "edge without frame"
// (a lost frame: a gap); a frame not placed is a "frame without edge" (counted, not decoded).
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
  // A software trigger for `edge` whose command went out at sent_ns (CLOCK_MONOTONIC): its
  // frame is paired by sent_ns (a capture thread that fell behind sends several at once, and
  // the camera exposes on the command), and judged by how late that was after the edge.
  void on_trigger_sent(const ClockEdge& edge, std::int64_t sent_ns);
  // What a frame's time says: when it arrived (delivery jitter included), or when the camera
  // took it (its own timestamp mapped by DeviceClockMap).
  enum class FrameTime { kArrival, kTaken };
  // The frame that arrived or was taken at t_ns (CLOCK_MONOTONIC): its edge, or false.
  bool pair(std::int64_t t_ns, ClockEdge& edge, FrameTime kind = FrameTime::kArrival);
  static constexpr double kTakenLateFraction = 0.375, kTakenEarlyFraction = 0.125;
  static constexpr std::size_t kLatencySamples = 16;

  // A camera's frame timestamp on the host clock (DeviceClockMap), to pair by instead of
  // arrival. When the map's offset moves (a less-delayed delivery lowers it, an old one
  // leaves the window), the latency learned in mapped time moves with it: otherwise a spell
  // of late deliveries teaches a latency near a period, and every later frame, mapped right
  // once the deliveries speed up, is given the edge before its own. The configured estimate
  // does not move: it describes a settled map, not the start-up frames' late one.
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
  std::array<std::int64_t, kCapacity> sent_late_ns_{};  // the command's delay after its edge (0: hardware)
  std::size_t head_ = 0, count_ = 0;
  void set_latency(double latency);
  void add_latency_sample(double delay);
  void learn_from_prompt_stray(std::int64_t t_ns, double early);
  double configured_latency_ = 0;  // the estimate the latency starts from (whole periods)
  std::int64_t period_ns_ = 16'666'667;
  double latency_ = 0;  // the least of samples_, or the configured estimate before any
  std::array<double, kLatencySamples> samples_{};  // t - edge of the last placed frames
  std::size_t n_samples_ = 0, next_sample_ = 0;
  std::atomic<std::int64_t> latency_ns_{0};
  std::atomic<std::uint64_t> frames_without_edge_{0}, edges_without_frame_{0};
  DeviceClockMap device_clock_;
  bool last_mapping_estimated_ = false;
  int settled_frames_ = 0;  // stamped frames since the estimate last (re)started
};

}  // namespace uvdar::drivers
