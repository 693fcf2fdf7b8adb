#pragma once
// The detector's output for one frame: a fixed-capacity list of bright points, built in
// place inside a ring slot (no allocation per frame).
#include <array>
#include <cstdint>

#include "pipeline/frame.hpp"

namespace uvdar::pipeline {

struct DetectedPoint {
  float x = 0, y = 0;          // intensity-weighted sub-pixel centroid
  std::uint16_t peak = 0;      // brightest pixel of the spot
  std::uint16_t pixels = 0;    // pixels that passed the marker test
};

inline constexpr std::size_t kMaxPointsPerFrame = 256;
inline constexpr std::size_t kMaxProbes = 128;  // one per track (kMaxTracks)

// The light at one tracked LED's predicted position in this frame, measured whether or not
// a point was detected there (local mode): a PSF-matched filter over the 5x5 around the
// prediction, minus the background of the 9x9 border. Two LEDs two pixels apart barely
// see each other through it, so each track decides its own bit from its own probe.
struct Probe {
  std::uint32_t track_id = 0;
  float amplitude = 0;  // estimated LED amplitude above background (grey levels)
  float noise = 0;      // standard deviation of `amplitude` from the background's noise
  float x = 0, y = 0;   // the spot's position refined by the fit (the prediction if dim)
};

struct DetectedFrame {
  FrameMeta meta;
  std::array<DetectedPoint, kMaxPointsPerFrame> points;
  std::uint32_t count = 0;
  std::uint32_t truncated = 0;   // spots found beyond the cap (the weakest are dropped)
  std::uint32_t sun_clusters = 0;
  std::uint32_t vetoed = 0;      // markers dropped for being near a sun point
  std::array<Probe, kMaxProbes> probes;
  std::uint32_t probe_count = 0; // probes for this frame's predictions (local mode only)
};

}  // namespace uvdar::pipeline
