#include "drivers/edge_frame_pairer.hpp"

#include <algorithm>
#include <cmath>

namespace uvdar::drivers {

void EdgeFramePairer::reset(std::int64_t period_ns, std::int64_t expected_latency_ns) {
  period_ns_ = std::max<std::int64_t>(period_ns, 1);
  latency_ = double(std::max<std::int64_t>(expected_latency_ns, 0));
  latency_ns_.store(std::int64_t(latency_), std::memory_order_relaxed);
  head_ = count_ = 0;
  device_clock_.reset();
  last_mapping_estimated_ = false;
  settled_frames_ = 0;
}

std::int64_t EdgeFramePairer::map_device_time(std::int64_t device_ns, std::int64_t arrival_ns) {
  const bool had = device_clock_.samples() > 0;
  const std::int64_t offset_before = device_clock_.offset_ns();
  const std::uint64_t jumps_before = device_clock_.jumps();
  const std::int64_t taken = device_clock_.to_host(device_ns, arrival_ns);
  const bool continued = had && device_clock_.jumps() == jumps_before;
  if (continued) {
    const std::int64_t fall = offset_before - device_clock_.offset_ns();
    latency_ = std::max(latency_ - double(fall), 0.0);
    latency_ns_.store(std::int64_t(latency_), std::memory_order_relaxed);
    settled_frames_ = fall > period_ns_ / 4 ? 0 : settled_frames_ + 1;
  } else {
    settled_frames_ = 0;
  }
  last_mapping_estimated_ = settled_frames_ >= kSettleFrames;
  return taken;
}

void EdgeFramePairer::on_edge(const ClockEdge& edge) {
  if (count_ == kCapacity) {  // the camera has stopped delivering: the oldest edge is lost
    head_ = (head_ + 1) % kCapacity;
    --count_;
    edges_without_frame_.fetch_add(1, std::memory_order_relaxed);
  }
  pending_[(head_ + count_) % kCapacity] = edge;
  ++count_;
}

bool EdgeFramePairer::pair(std::int64_t t_arrival_ns, ClockEdge& edge) {
  const double expected = double(t_arrival_ns) - latency_;
  // The window is lopsided: delivery is late far more often than early (the scheduler
  // and the bus only ever delay), so a frame may be up to 0.75 period late and 0.25 early.
  const double late = double(period_ns_) * 0.75, early = double(period_ns_) * 0.25;
  // Frames arrive in order: an edge older than this frame's window gets no frame.
  while (count_ > 0 && double(pending_[head_].t_mono_ns) < expected - late) {
    head_ = (head_ + 1) % kCapacity;
    --count_;
    edges_without_frame_.fetch_add(1, std::memory_order_relaxed);
  }
  if (count_ == 0 || double(pending_[head_].t_mono_ns) > expected + early || pending_[head_].t_mono_ns > t_arrival_ns) {
    frames_without_edge_.fetch_add(1, std::memory_order_relaxed);
    return false;
  }
  // The nearest of the edges in the window: two can be (software triggers sent back to back
  // by a capture thread that fell behind); the camera took one frame for the later one, and
  // the earlier one has no frame.
  while (count_ > 1) {
    const ClockEdge& next = pending_[(head_ + 1) % kCapacity];
    const double here = std::abs(double(pending_[head_].t_mono_ns) - expected);
    if (next.t_mono_ns > t_arrival_ns || double(next.t_mono_ns) > expected + early ||
        std::abs(double(next.t_mono_ns) - expected) >= here)
      break;
    head_ = (head_ + 1) % kCapacity;
    --count_;
    edges_without_frame_.fetch_add(1, std::memory_order_relaxed);
  }
  edge = pending_[head_];
  head_ = (head_ + 1) % kCapacity;
  --count_;
  // Follow the real latency slowly (one late delivery must not shift the window).
  latency_ += (double(t_arrival_ns - edge.t_mono_ns) - latency_) / 16.0;
  latency_ = std::max(latency_, 0.0);
  latency_ns_.store(std::int64_t(latency_), std::memory_order_relaxed);
  return true;
}

}  // namespace uvdar::drivers
