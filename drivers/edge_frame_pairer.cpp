#include "drivers/edge_frame_pairer.hpp"

#include <algorithm>
#include <cmath>

namespace uvdar::drivers {

void EdgeFramePairer::reset(std::int64_t period_ns, std::int64_t expected_latency_ns) {
  period_ns_ = std::max<std::int64_t>(period_ns, 1);
  configured_latency_ = double(std::max<std::int64_t>(expected_latency_ns, 0));
  set_latency(configured_latency_);
  n_samples_ = next_sample_ = 0;
  head_ = count_ = 0;
  device_clock_.reset();
  last_mapping_estimated_ = false;
  settled_frames_ = 0;
}

void EdgeFramePairer::set_latency(double latency) {
  latency_ = latency;
  latency_ns_.store(std::int64_t(std::llround(latency)), std::memory_order_relaxed);
}

std::int64_t EdgeFramePairer::map_device_time(std::int64_t device_ns, std::int64_t arrival_ns) {
  const bool had = device_clock_.samples() > 0;
  const std::int64_t offset_before = device_clock_.offset_ns();
  const std::uint64_t jumps_before = device_clock_.jumps();
  const std::int64_t taken = device_clock_.to_host(device_ns, arrival_ns);
  const bool continued = had && device_clock_.jumps() == jumps_before;
  if (continued) {
    const std::int64_t fall = offset_before - device_clock_.offset_ns();
    if (fall != 0 && n_samples_ > 0) {
      for (std::size_t i = 0; i < n_samples_; ++i) samples_[i] -= double(fall);
      set_latency(*std::min_element(samples_.begin(), samples_.begin() + std::ptrdiff_t(n_samples_)));
    }
    settled_frames_ = fall > period_ns_ / 4 ? 0 : settled_frames_ + 1;
  } else {
    settled_frames_ = 0;
  }
  last_mapping_estimated_ = settled_frames_ >= kSettleFrames;
  return taken;
}

void EdgeFramePairer::add_latency_sample(double delay) {
  // The latency is the least (t - edge) of the recent frames: delays only add to it.
  samples_[next_sample_] = delay;
  next_sample_ = (next_sample_ + 1) % kLatencySamples;
  n_samples_ = std::min(n_samples_ + 1, kLatencySamples);
  set_latency(*std::min_element(samples_.begin(), samples_.begin() + std::ptrdiff_t(n_samples_)));
}

void EdgeFramePairer::learn_from_prompt_stray(std::int64_t t_ns, double early) {
  // No edge in this frame's window, yet an edge came shortly before it: its delay after
  // the newest such edge is shorter than the least delay by more than the window's early
  // side. Delays only add to the true latency, so either the latency learned is too long
  // (a late frame taught it alone, and every prompt frame now misses its own edge and
  // takes the previous one's number), or this is a stray frame of an older edge. The
  // configured estimate tells them apart (it fixes the whole periods of the latency, see
  // the header): a delay within its window is learned; the frame stays a gap either way.
  std::size_t newest = count_;
  for (std::size_t i = 0; i < count_; ++i) {
    if (pending_[(head_ + i) % kCapacity].t_mono_ns > t_ns) break;
    newest = i;
  }
  if (newest == count_) return;
  const double delay = double(t_ns - pending_[(head_ + newest) % kCapacity].t_mono_ns);
  if (delay < latency_ - early && delay >= configured_latency_ - early) add_latency_sample(delay);
}

void EdgeFramePairer::on_edge(const ClockEdge& edge) { on_trigger_sent(edge, edge.t_mono_ns); }

void EdgeFramePairer::on_trigger_sent(const ClockEdge& edge, std::int64_t sent_ns) {
  if (count_ == kCapacity) {  // the camera has stopped delivering: the oldest edge is lost
    head_ = (head_ + 1) % kCapacity;
    --count_;
    edges_without_frame_.fetch_add(1, std::memory_order_relaxed);
  }
  const std::size_t slot = (head_ + count_) % kCapacity;
  pending_[slot] = {edge.kind, sent_ns, edge.seq};
  sent_late_ns_[slot] = std::max<std::int64_t>(sent_ns - edge.t_mono_ns, 0);
  ++count_;
}

bool EdgeFramePairer::pair(std::int64_t t_ns, ClockEdge& edge, FrameTime kind) {
  const double expected = double(t_ns) - latency_;
  // The window is lopsided: delivery is late far more often than early (the scheduler
  // and the bus only ever delay), so a frame may be up to 0.75 period late and 0.25 early.
  const double late = double(period_ns_) * 0.75, early = double(period_ns_) * 0.25;
  // Frames arrive in order: an edge older than this frame's window gets no frame.
  while (count_ > 0 && double(pending_[head_].t_mono_ns) < expected - late) {
    head_ = (head_ + 1) % kCapacity;
    --count_;
    edges_without_frame_.fetch_add(1, std::memory_order_relaxed);
  }
  // The edges in the window: none came after the frame (it cannot answer a later trigger).
  std::size_t in_window = 0;
  while (in_window < count_) {
    const ClockEdge& e = pending_[(head_ + in_window) % kCapacity];
    if (e.t_mono_ns > t_ns || double(e.t_mono_ns) > expected + early) break;
    ++in_window;
  }
  if (in_window != 1) {
    // None: a stray frame. Two or more: software triggers sent back to back (a capture
    // thread that fell behind) answered by one frame; which one is a guess, so neither.
    // They stay pending: a later frame's window passes them and counts them as lost.
    if (in_window == 0) learn_from_prompt_stray(t_ns, early);
    frames_without_edge_.fetch_add(1, std::memory_order_relaxed);
    return false;
  }
  const ClockEdge here = pending_[head_];
  const double lateness = expected - double(here.t_mono_ns);
  const double sent_late = double(sent_late_ns_[head_]);
  add_latency_sample(double(t_ns - here.t_mono_ns));
  if (kind == FrameTime::kTaken && lateness < -double(period_ns_) * kTakenEarlyFraction) {
    // Taken well before its edge's usual time: more likely the frame before, taken late
    // (a starved camera) and mapped after this edge by the offset's excess. Its edge stays
    // pending for its own frame.
    frames_without_edge_.fetch_add(1, std::memory_order_relaxed);
    return false;
  }
  head_ = (head_ + 1) % kCapacity;
  --count_;
  // How late the exposure came after the clock edge, beyond the usual: the frame's own
  // lateness after its command (an arrival time's is only delivery jitter, not counted),
  // plus the command's delay after the edge.
  const double exposed_late = (kind == FrameTime::kTaken ? lateness : 0.0) + sent_late;
  if (exposed_late > double(period_ns_) * kTakenLateFraction) {
    // Exposed too late to show its edge's bit; its edge is used up all the same.
    frames_without_edge_.fetch_add(1, std::memory_order_relaxed);
    return false;
  }
  edge = here;
  return true;
}

}  // namespace uvdar::drivers
