#include "daemon/live_view_tap.hpp"

#include <algorithm>

namespace uvdar::daemon {

bool LiveViewTap::try_take_detected(const pipeline::FrameHandle& frame, const pipeline::TapDetections& detections) {
  const std::int64_t t = frame.meta.t_delivered_mono_ns;
  const bool want = t < wanted_until_ns_.load(std::memory_order_relaxed) && t - last_taken_ns_ >= min_interval_ns_ &&
                    state_.load(std::memory_order_acquire) == kEmpty && shared_.free();
  if (!want) return next_ && next_->try_take_detected(frame, detections);

  last_taken_ns_ = t;
  slot_.frame = frame;
  slot_.frame.releaser = &shared_;
  slot_.point_count = 0;
  if (detections.detected) {
    slot_.point_count = std::min<std::uint32_t>(detections.detected->count, std::uint32_t(slot_.points.size()));
    std::copy_n(detections.detected->points.begin(), slot_.point_count, slot_.points.begin());
  }
  slot_.roi_count = std::uint32_t(std::min(detections.rois.size(), slot_.rois.size()));
  std::copy_n(detections.rois.begin(), slot_.roi_count, slot_.rois.begin());
  // Two holders until the next tap says whether it keeps its own.
  shared_.hold(frame, 2);
  if (next_) {
    pipeline::FrameHandle lent = frame;
    lent.releaser = &shared_;
    if (!next_->try_take_detected(lent, detections)) {
      next_refused_.fetch_add(1, std::memory_order_relaxed);
      shared_.release(0);
    }
  } else {
    shared_.release(0);
  }
  taken_.fetch_add(1, std::memory_order_relaxed);
  state_.store(kFull, std::memory_order_release);
  bell_.ring();
  return true;
}

void LiveViewTap::release_taken() {
  slot_.frame.release();  // through shared_: returns the buffer if the recorder is done too
  state_.store(kEmpty, std::memory_order_release);
}

}  // namespace uvdar::daemon
