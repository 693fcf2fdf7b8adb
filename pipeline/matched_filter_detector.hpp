#pragma once
// Local mode's point detector: a PSF-matched filter over the whole frame, thresholded on its
// signal-to-noise ratio against the locally measured noise, so that an LED is found by its
// integrated light and not by its brightest pixel.
//
// Noise model. A pixel is background + noise: the background varies slowly (over more than
// the 9x9 around a point), the noise is white with a standard deviation sigma that is
// constant over a tile of kTileW x kTileH pixels (read noise, shot noise at the tile's level,
// fine texture all land in it). sigma is measured per tile from neighbour differences
// (E|p(x) - p(x+1)| = 2 sigma / sqrt(pi) for white noise; horizontal and vertical, each
// clipped at 4 of their own sigmas so that an LED or an edge in the tile barely moves it) on
// an eighth of the rows, and averaged over frames (exponentially, a quarter per frame).
//
// Statistic at a pixel: T = sum over its 3x3 of k * p - 16 * bg, with k the binomial kernel
// [1 2 1] x [1 2 1] (a Gaussian of sigma 0.71 px: matched to 0.6-1 px PSFs, 85 % of the
// ideal SNR for a 1.4 px one), and bg the interquartile mean of the 56 pixels at Chebyshev
// distance 3 and 4 (linear gradients cancel, a neighbouring LED in the ring is trimmed
// away). Under the model T has zero mean and standard deviation sigma * K, with
// K^2 = |k|^2 + 16^2 * var(bg) / sigma^2 = 36 + 256 * 1.2 / 56 (the interquartile mean's
// variance is 1.2 sigma^2 / n): SNR = T / (sigma * K). "Integrated SNR" in this project is
// the ideal matched filter's, |signal|_2 / sigma over the LED's pixels; this statistic
// reaches 93-100 % of it for a 0.8 px PSF wherever the LED sits on the pixel grid.
//
// Points are local maxima of the 3x3 sum whose SNR is at least birth_snr anywhere, or at
// least track_snr within track_radius_px of a prediction for this frame (a tracked LED is
// expected there, so few tests are made and a lower threshold costs few false points).
// birth_snr is chosen for the false-alarm rate: see AdaptiveParams. A fainter LED beside a
// brighter one (its 3x3 sums are a slope of the brighter one's, 2-4 px away) is found in the residual
// of the brighter one's PSF model (psf_sigma_px).
//
// Cost: the 3x3 sums are formed at full resolution only by a SIMD pre-filter (8-bit,
// prefilter_kernel.hpp) that passes the pixels at most kPreMargin below their tile's
// threshold; the exact statistic is computed only there. Allocation-free per frame.
// Thread-bound (the detector thread). Deterministic: its state (the noise averages) depends
// only on the frames it was given, in order.
#include <cstdint>
#include <vector>

#include "pipeline/detections.hpp"
#include "pipeline/frame.hpp"
#include "pipeline/prefilter.hpp"
#include "pipeline/tracker.hpp"

namespace uvdar::pipeline {

struct MatchedFilterParams {
  float birth_snr = 6.0f;
  float track_snr = 3.3f;
  float track_radius_px = 3.0f;
  float psf_sigma_px = 0.9f;
};

class MatchedFilterDetector {
 public:
  MatchedFilterDetector(MatchedFilterParams params, int width, int height);

  // Writes the points of `frame` to out[0 .. capacity) and returns how many.
  std::size_t detect(const FrameView& frame, const Predictions& predictions, DetectedPoint* out,
                     std::size_t capacity);

  // For tests and the bench: the noise estimate of the tile holding (x, y) after the last
  // detect(), the statistic's SNR at a pixel with that noise, and the pre-filter's overflow.
  [[nodiscard]] float sigma_at(int x, int y) const;
  [[nodiscard]] float snr_at(const FrameView& frame, int x, int y) const;
  [[nodiscard]] std::size_t candidates() const { return candidates_.count; }
  [[nodiscard]] std::size_t candidate_overflow() const { return candidates_.overflow; }

  // K above: the statistic's standard deviation in units of the pixel noise.
  static float noise_gain();

 private:
  void update_noise(const FrameView& f);
  void set_thresholds(const Predictions& p);
  [[nodiscard]] int sum3x3(const FrameView& f, int x, int y) const;
  [[nodiscard]] float best_phase_snr(const FrameView& f, int x, int y, float bg, float sigma) const;
  [[nodiscard]] float ring_background(const FrameView& f, int x, int y) const;
  [[nodiscard]] bool near_prediction(const Predictions& p, float x, float y) const;
  [[nodiscard]] float threshold_at(const Predictions& p, float x, float y) const;
  [[nodiscard]] bool visited(int x, int y) const { return stamp_[std::size_t(y) * std::size_t(width_) + std::size_t(x)] == generation_; }
  void visit(int x, int y, int r);
  void find_fainter_neighbours(const FrameView& f, const Predictions& p, int mx, int my, float bg, float sigma,
                               float t_main, float cx, float cy, DetectedPoint* out, std::size_t& n,
                               std::size_t capacity);

  MatchedFilterParams p_;
  int width_, height_, tiles_x_, tiles_y_;
  std::vector<TileClip> clip_;
  std::vector<TileSums> sums_;
  std::vector<PrefilterTile> tiles_;
  std::vector<float> sigma_, level_;
  std::vector<std::uint8_t> near_;
  bool primed_ = false;
  CandidateList candidates_;
  std::vector<std::uint16_t> stamp_;  // == generation_: visited this frame
  std::uint16_t generation_ = 0;
};

}  // namespace uvdar::pipeline
