#pragma once
// Small helpers shared by the test suites.
#include <cmath>
#include <cstdint>
#include <random>
#include <string>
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

// Whether any message starts with `prefix` (config errors start with "file:line:").
inline bool any_starts_with(const std::vector<std::string>& v, const std::string& prefix) {
  for (const auto& s : v)
    if (s.rfind(prefix, 0) == 0) return true;
  return false;
}
// Messages one per line, for a failure's output.
inline std::string joined(const std::vector<std::string>& v) {
  std::string s;
  for (const auto& x : v) s += x + "\n";
  return s;
}

}  // namespace uvdar::test
