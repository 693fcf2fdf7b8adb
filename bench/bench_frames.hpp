#pragma once
// Synthetic frames for the benchmarks: a UV-filtered sky (dark) or a sunlit scene (bright,
// with low-frequency clutter) with 30 LED spots.
#include <algorithm>
#include <cmath>
#include <cstdint>
#include <random>
#include <vector>

namespace uvdar::bench {

struct BenchFrame {
  int width, height;
  std::vector<std::uint8_t> px;
};

inline BenchFrame make_frame(int w, int h, bool bright, int spots = 30, std::uint32_t seed = 3) {
  BenchFrame f{w, h, std::vector<std::uint8_t>(std::size_t(w) * h)};
  std::mt19937 rng(seed);
  std::normal_distribution<double> noise(0, bright ? 6 : 2);
  for (int y = 0; y < h; ++y)
    for (int x = 0; x < w; ++x) {
      double v = bright ? 40 + 25 * std::sin(x * 0.013) * std::cos(y * 0.021) : 5;
      v += noise(rng);
      f.px[std::size_t(y) * w + x] = std::uint8_t(std::clamp(v, 0.0, 255.0));
    }
  std::uniform_real_distribution<double> ux(8, w - 8), uy(8, h - 8), up(80, 400);
  for (int s = 0; s < spots; ++s) {
    const double cx = ux(rng), cy = uy(rng), peak = up(rng);
    for (int y = int(cy) - 4; y <= int(cy) + 4; ++y)
      for (int x = int(cx) - 4; x <= int(cx) + 4; ++x) {
        auto& p = f.px[std::size_t(y) * w + x];
        p = std::uint8_t(std::min(255.0, p + peak * std::exp(-((x - cx) * (x - cx) + (y - cy) * (y - cy)) / 1.62)));
      }
  }
  return f;
}

}  // namespace uvdar::bench
