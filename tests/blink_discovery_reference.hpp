#pragma once
// Test-only: pipeline/blink_discovery's implementation as it was before its speed-up
// (commit 35f4bba), kept verbatim under another name so that blink_discovery_equivalence_test
// can require the shipped one to give identical output on every input. Not for production.
#include <array>
#include <cstdint>
#include <vector>

#include "pipeline/detections.hpp"
#include "pipeline/frame.hpp"
#include "pipeline/tracker.hpp"

namespace uvdar::test {
using pipeline::DetectedFrame;
using pipeline::DetectedPoint;
using pipeline::FrameView;
using pipeline::Predictions;


class ReferenceBlinkDiscovery {
 public:
  // `snr` <= 0 disables. `mask`: width*height, 0 = ignore (empty = none).
  ReferenceBlinkDiscovery(double snr, int width, int height, const std::vector<std::uint8_t>& mask);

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
  std::array<std::uint32_t, 2048> histogram_{};
  std::array<Candidate, 64> candidates_{};
  std::size_t candidate_count_ = 0;
  float last_sigma_ = 0;
  int median_rise_ = 0;
};

}  // namespace uvdar::test
