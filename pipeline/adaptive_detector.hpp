#pragma once
// Tracking-driven ROI detection, run after the static test on the detector thread with the
// tracker's predictions for this frame (from the latest-value mailbox).
//
// Modes:
// - kOtsu, kKl: the seed thesis' method as written (chapter 4, Algorithms 1-3): ROIs of
//   +-20 px around every predicted point (signal 0 included), overlapping ROIs merged
//   (Algorithm 2), each enhanced by unsharp masking (eq. 4.1), thresholded by Otsu (eq.
//   4.2-4.7) or by KL-divergence minimisation (eq. 4.8-4.13), filtered by contour count and
//   area, and the adaptive points merged with the static ones, adaptive first. With no
//   prediction, or MAX_ROIS or more, it does nothing (static alone).
// - kLocal (ours): the same ROIs, but each thresholded above its own background and noise
//   (median + k * robust sigma, never below a contrast floor), so a dim ROI is not split into
//   noise; points are its local maxima, so two LEDs a few pixels apart give two points
//   instead of one centroid.
//
// Allocation-free per frame: every buffer is sized at construction for the largest ROI.
// Thread-bound (the detector thread).
#include <array>
#include <cstdint>
#include <span>
#include <string>
#include <vector>

#include "pipeline/detections.hpp"
#include "pipeline/frame.hpp"
#include "pipeline/tracker.hpp"

namespace uvdar::pipeline {

enum class DetectorMode : std::uint8_t { kStatic, kOtsu, kKl, kLocal };
const char* to_string(DetectorMode m);
bool parse_detector_mode(const std::string& s, DetectorMode& out);

struct AdaptiveParams {
  int roi_half = 20;             // ROI = predicted point +-20 px (40 x 40)
  int max_rois = 50;             // MAX_ROIS (thesis copy: 50)
  int max_roi_side = 160;        // merged ROIs larger than this are clipped around their centre
  // Thesis method.
  double unsharp_sigma = 6;      // eq. 4.1
  double unsharp_alpha = 0.25;
  double unsharp_beta = 1.75;
  int max_contours = 4;          // an ROI with at least this many contours is noisy: empty
  int max_area = 50;             // contours with a smaller area are kept
  int max_points = 5;            // an ROI with more points is noisy: empty
  float static_merge_px = 5;     // a static point survives only farther than this from adaptive ones
  // Ours.
  double noise_k = 6;            // threshold = median + k * robust sigma ...
  int min_contrast = 6;          // ... and at least this far above the median
  int min_peak_pixels = 2;       // pixels above threshold in the 3x3 around a maximum
  float probe_sigma_px = 0.9f;   // PSF width of the probes' spot model (local mode)
  float probe_link_px = 4.5f;    // predictions closer than this are fitted together
  double candidate_k = 4;        // a dimmer maximum (candidate_k sigma) is a point when ...
  float point_snr = 8;           // ... its matched-filter amplitude is this many sigmas
  // Whole frame: a spot that lit up since the last frame this many noise sigmas above the
  // frame's (and its neighbourhood's) rises is a point (pipeline/blink_discovery.hpp); 0 = off.
  double discovery_snr = 6;
};

class AdaptiveDetector {
 public:
  AdaptiveDetector(DetectorMode mode, AdaptiveParams params, int width, int height);

  // Adds the ROI detections of `frame` to `out` (which holds the static points) and merges.
  void process(const FrameView& frame, const Predictions& predictions, DetectedFrame& out);
  // Local mode: fills out.probes with the light at every prediction for this frame.
  void probe(const FrameView& frame, const Predictions& predictions, DetectedFrame& out) const;
  [[nodiscard]] DetectorMode mode() const { return mode_; }
  [[nodiscard]] std::uint32_t last_roi_count() const { return last_rois_; }

  struct Roi {
    int x0, y0, x1, y1;  // inclusive-exclusive
  };
  // Exposed for tests.
  static std::uint8_t otsu_threshold(const std::array<std::uint32_t, 256>& hist);
  static std::uint8_t kl_threshold(const std::array<std::uint32_t, 256>& hist);
  std::size_t build_rois(const Predictions& p, std::array<Roi, kMaxTracks>& rois) const;
  // The ROIs of the last process() call (the live view draws them).
  [[nodiscard]] std::span<const Roi> last_rois() const { return {rois_.data(), last_rois_}; }

 private:
  void process_thesis(const FrameView& f, const Roi& r);
  void process_local(const FrameView& f, const Roi& r);
  void add_point(float x, float y, std::uint16_t peak, std::uint16_t pixels);

  DetectorMode mode_;
  AdaptiveParams p_;
  int width_, height_;
  std::vector<float> kernel_;                 // Gaussian, radius 3 sigma
  std::vector<float> tmp_, blurred_;          // max_roi_side^2
  std::vector<std::uint8_t> enhanced_;
  std::vector<std::int32_t> labels_;
  std::vector<std::int32_t> stack_;
  struct Component {
    std::int32_t area;
    double sw, sx, sy;
    std::uint16_t peak;
  };
  std::vector<Component> components_;
  std::array<Roi, kMaxTracks> rois_{};
  std::array<DetectedPoint, kMaxPointsPerFrame> adaptive_{};
  std::size_t adaptive_count_ = 0;
  std::uint32_t last_rois_ = 0;
};

}  // namespace uvdar::pipeline
