#pragma once
// The live view's frame tap: hands at most one frame at a time, at most every
// min_interval, from the detector thread to the live view's encoder thread, and passes
// every frame on to the next tap (the recorder) as before.
//
// The detector side (try_take_detected) never blocks, allocates, locks or copies pixels:
// it looks at two atomics and, when it takes a frame, stores the FrameHandle and the
// frame's detected points and ROIs (at most a few KB, a few times a second) in a single
// latest-value slot. While nobody watches the page (no request within the last few
// seconds) it takes nothing at all.
//
// A frame both the live view and the recorder hold is released to its owner once, by the
// second of them to let go: the tap lends the recorder a handle whose releaser counts.
#include <array>
#include <atomic>
#include <cstdint>

#include "pipeline/camera_pipeline.hpp"
#include "pipeline/doorbell.hpp"

namespace uvdar::daemon {

class LiveViewTap final : public pipeline::FrameTap {
 public:
  // What the encoder gets: the frame (release it with release_taken()) and its detections.
  struct Taken {
    pipeline::FrameHandle frame;
    std::array<pipeline::DetectedPoint, pipeline::kMaxPointsPerFrame> points{};
    std::uint32_t point_count = 0;
    std::array<pipeline::AdaptiveDetector::Roi, pipeline::kMaxTracks> rois{};
    std::uint32_t roi_count = 0;
  };

  // `bell` is rung whenever a frame is taken (the encoder sleeps on it; one for all cameras).
  LiveViewTap(std::int64_t min_interval_ns, pipeline::FrameTap* next, pipeline::Doorbell& bell)
      : min_interval_ns_(min_interval_ns), next_(next), bell_(bell) {}

  // Detector thread.
  bool try_take(const pipeline::FrameHandle& frame) override { return try_take_detected(frame, {}); }
  bool try_take_detected(const pipeline::FrameHandle& frame, const pipeline::TapDetections& detections) override;

  // Any thread: frames delivered (CLOCK_MONOTONIC) before `until_mono_ns` may be taken.
  void want_frames_until(std::int64_t until_mono_ns) { wanted_until_ns_.store(until_mono_ns, std::memory_order_relaxed); }

  // Encoder thread: the taken frame, or nullptr.
  const Taken* taken_frame() const {
    return state_.load(std::memory_order_acquire) == kFull ? &slot_ : nullptr;
  }
  // Encoder thread: done with the frame taken_frame() returned; releases it (or leaves the
  // release to the recorder, if it still holds it) and lets the tap take the next one.
  void release_taken();

  [[nodiscard]] std::uint64_t taken() const { return taken_.load(std::memory_order_relaxed); }
  // Frames the next tap refused while the live view held them (the pipeline counts the
  // next tap's refusals only when the live view did not take the frame).
  [[nodiscard]] std::uint64_t next_refused() const { return next_refused_.load(std::memory_order_relaxed); }

 private:
  // Counts the holders of the one shared frame; the last release returns it to its owner.
  class SharedRelease final : public pipeline::BufferReleaser {
   public:
    void hold(const pipeline::FrameHandle& original, int holders) {
      original_ = original;
      holders_.store(holders, std::memory_order_release);
    }
    void release(std::uint32_t) override {
      // Read before the count drops: once it is 0 the detector may hold() the next frame.
      const pipeline::FrameHandle original = original_;
      if (holders_.fetch_sub(1, std::memory_order_acq_rel) == 1) original.release();
    }
    [[nodiscard]] bool free() const { return holders_.load(std::memory_order_acquire) == 0; }

   private:
    pipeline::FrameHandle original_;
    std::atomic<int> holders_{0};
  };

  enum State : int { kEmpty, kFull };
  const std::int64_t min_interval_ns_;
  pipeline::FrameTap* const next_;
  std::atomic<std::int64_t> wanted_until_ns_{0};
  std::int64_t last_taken_ns_ = 0;  // detector-owned
  std::atomic<int> state_{kEmpty};
  SharedRelease shared_;
  Taken slot_;
  pipeline::Doorbell& bell_;
  std::atomic<std::uint64_t> taken_{0}, next_refused_{0};
};

}  // namespace uvdar::daemon
