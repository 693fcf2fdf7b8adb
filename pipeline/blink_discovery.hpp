#pragma once
// Finds LEDs too dim for the static test (local mode): a blinking LED is light that was not
// there in the previous frame, so it stands out in the difference of two frames, where
// everything steady cancels (fixed-pattern noise, hot pixels, texture, the sky's gradient).
//
// Each frame is summed into 2x2 bins (the only state kept: the previous frame's bins, not
// its pixels, so no camera buffer is held and no frame is copied). A 2x2 window of bins
// (4x4 pixels, which holds nearly all of a spot's light for PSF widths up to ~1.5 px) whose
// rise is `snr` noise sigmas above the frame's typical rise, and that many sigmas of its own
// neighbourhood's rise, becomes a point at the centroid of the current frame's light there.
// The noise is measured (robust sigma of the bin differences), so the threshold is a false
// alarm rate, not a grey level: at snr 6 (the default) about one window in a billion passes on
// Gaussian noise, about one false point in 10,000 frames at 752x480.
//
// Only a frame's newly lit LEDs are found, and only away from existing points and tracks:
// once a track exists, its ROI and probe follow the LED whether lit or not.
//
// Allocation-free per frame (buffers sized at construction). Thread-bound (the detector
// thread). Written for the hot path: the binning and the window scan are AVX2 where the CPU
// has it (checked at run time; blink_discovery_avx2.cpp), else SSE2 (x86-64's baseline),
// else (other CPUs) the scalar loops beside them; all give the same result.
#include <array>
#include <cstdint>
#include <vector>

#include "pipeline/detections.hpp"
#include "pipeline/frame.hpp"
#include "pipeline/tracker.hpp"

namespace uvdar::pipeline {

class BlinkDiscovery {
 public:
  // `snr` <= 0 disables. `mask`: width*height, 0 = ignore (empty = none).
  BlinkDiscovery(double snr, int width, int height, const std::vector<std::uint8_t>& mask);

  // Adds up to kMaxPerFrame points for newly lit spots of `frame` to `out`, none within
  // kClearPx of a point already in `out` or of a prediction (`predictions` may be null).
  void process(const FrameView& frame, const Predictions* predictions, DetectedFrame& out);

  // The last frame's noise: robust sigma of a bin's rise (grey levels, sum of 4 pixels).
  [[nodiscard]] float last_bin_sigma() const { return last_sigma_; }
  [[nodiscard]] bool enabled() const { return snr_ > 0; }

  static constexpr std::size_t kMaxPerFrame = 8;  // bounds the cost and the new tracks a frame can start
  static constexpr float kClearPx = 3.0f;

 private:
  struct Candidate {
    int r, c;     // window's top-left bin
    int rise;     // window sum of the bins' rise
  };
  bool locally_significant(const Candidate& k) const;
  bool to_point(const FrameView& f, const Candidate& k, DetectedPoint& p) const;

  double snr_;
  int width_, height_;
  int bw_, bh_;                            // bins per row, bin rows
  bool have_previous_ = false;
  std::vector<std::uint16_t> previous_;    // last frame's bin sums
  std::vector<std::int16_t> rise_;         // this frame's bin sums minus the last frame's
  std::vector<std::uint8_t> bin_masked_;   // a bin touching a masked pixel: never a candidate
  std::vector<int> hits_;                  // one row's windows over the threshold (AVX2 scan)
  // The scan's bound: per bin row, its offset, and per kBoundBlock bins the largest rise of two
  // neighbouring bins before the offset (a window over the threshold needs a large one in both
  // of its rows; most blocks of most rows have none, and are not scanned).
  std::vector<std::int16_t> row_offset_;
  std::vector<int> pair_max_;
  int bound_blocks_ = 0;                   // per row
  std::array<std::uint32_t, 2048> histogram_{};
  std::array<Candidate, 64> candidates_{};
  std::size_t candidate_count_ = 0;
  float last_sigma_ = 0;
  int median_rise_ = 0;
};

}  // namespace uvdar::pipeline
