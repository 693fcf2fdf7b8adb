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

struct DetectedFrame {
  FrameMeta meta;
  std::array<DetectedPoint, kMaxPointsPerFrame> points;
  std::uint32_t count = 0;
  std::uint32_t truncated = 0;   // spots found beyond the cap (the weakest are dropped)
  std::uint32_t sun_clusters = 0;
  std::uint32_t vetoed = 0;      // markers dropped for being near a sun point
};

}  // namespace uvdar::pipeline
