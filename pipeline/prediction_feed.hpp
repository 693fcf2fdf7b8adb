#pragma once
// The tracker's predictions on their way back to the detector. Each published set is tagged
// with the frame it was made for (`for_seq`: the frame after the last one tracked). The
// detector asks for the frame it is about to detect and gets the newest set moved to that
// frame: a set made for an older frame (the tracker is behind, or frames were skipped) is
// extrapolated by the sequence difference, at each track's velocity in pixels per frame,
// the tracker's own constant-velocity model. So what a frame is detected with depends on
// which frames the tracker has seen, never on what that frame's sequence number is.
//
// The pipeline makes it a function of the frames alone: before each frame the detector
// waits until the tracker has tracked the previous one (wait_tracked), so every frame meets
// the predictions made from all frames before it, however the threads are scheduled.
// Lossless replay always waits; live, the detector stops waiting once the camera has filled
// its frame ring: a tracker preempted for that long costs a frame the extrapolated, older
// predictions, never the frame.
//
// Single producer (the tracker thread) / single consumer (the detector thread). No lock, no
// allocation: the wait sleeps on a futex doorbell the tracker rings after each publish.
#include <cstdint>

#include "pipeline/doorbell.hpp"
#include "pipeline/latest_mailbox.hpp"
#include "pipeline/tracker.hpp"

namespace uvdar::pipeline {

class PredictionFeed {
 public:
  // Tracker: fill write_slot() (Tracker::predict), then publish().
  Predictions& write_slot() { return mailbox_.write_slot(); }
  void publish() {
    mailbox_.publish();
    bell_.ring();
  }
  // Wakes a detector in wait_tracked() so that it re-checks its `keep_waiting`.
  void wake() { bell_.ring(); }

  // Detector: the newest predictions, moved to frame `seq`; nullptr before the first set.
  // The pointer is valid until the next call.
  const Predictions* for_frame(std::uint64_t seq) {
    const Predictions* p = mailbox_.latest();
    if (!p || p->for_seq == seq) return p;
    // Signed: a set made for a later frame (sequence numbers restarted) moves back.
    const float frames = float(std::int64_t(seq - p->for_seq));
    moved_.for_seq = seq;
    moved_.count = p->count;
    for (std::uint32_t i = 0; i < p->count; ++i) {
      PredictedPoint q = p->points[i];
      q.x += q.vx * frames;
      q.y += q.vy * frames;
      moved_.points[i] = q;
    }
    return &moved_;
  }

  // Detector: waits until the tracker has published the predictions made after tracking
  // frame `seq` (for_seq > seq), or `keep_waiting()` turns false (checked again on wake()). `on_sleep`
  // runs each time the wait sleeps (the watchdog's liveness counter). Returns whether the
  // predictions arrived.
  template <typename KeepWaiting, typename OnSleep>
  bool wait_tracked(std::uint64_t seq, KeepWaiting&& keep_waiting, OnSleep&& on_sleep, int spins, long timeout_ns) {
    const auto tracked = [&] {
      const Predictions* p = mailbox_.latest();
      return p && p->for_seq > seq;
    };
    while (!wait_for(bell_, [&] { return tracked() || !keep_waiting(); }, spins, timeout_ns)) on_sleep();
    return tracked();
  }

 private:
  LatestMailbox<Predictions> mailbox_;
  Doorbell bell_;
  Predictions moved_;  // detector-owned: the newest set, extrapolated
};

}  // namespace uvdar::pipeline
