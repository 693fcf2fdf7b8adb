#pragma once
// Small helpers shared by the test suites.
#include <cmath>
#include <cstdint>
#include <random>
#include <vector>

#include "pipeline/frame.hpp"

namespace uvdar::test {

// A Mono8 image owned by the test.
struct Image {
  int width, height;
  std::vector<std::uint8_t> px;
  Image(int w, int h, std::uint8_t fill = 0) : width(w), height(h), px(std::size_t(w) * h, fill) {}
  pipeline::FrameView view() const { return {px.data(), width, height, width}; }
  std::uint8_t& at(int x, int y) { return px[std::size_t(y) * width + x]; }
  // Adds a Gaussian spot (clipped at 255).
  void spot(double cx, double cy, double peak, double sigma) {
    const int r = int(std::ceil(4 * sigma));
    for (int y = std::max(0, int(cy) - r); y <= std::min(height - 1, int(cy) + r); ++y)
      for (int x = std::max(0, int(cx) - r); x <= std::min(width - 1, int(cx) + r); ++x) {
        const double d2 = (x - cx) * (x - cx) + (y - cy) * (y - cy);
        const double v = at(x, y) + peak * std::exp(-d2 / (2 * sigma * sigma));
        at(x, y) = std::uint8_t(std::min(255.0, v));
      }
  }
  void noise(std::mt19937& rng, double mean, double sigma) {
    std::normal_distribution<double> n(mean, sigma);
    for (auto& p : px) p = std::uint8_t(std::clamp(std::lround(n(rng)), 0L, 255L));
  }
};

}  // namespace uvdar::test
