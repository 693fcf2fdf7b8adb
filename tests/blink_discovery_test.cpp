#include <gtest/gtest.h>

#include <random>

#include "pipeline/adaptive_detector.hpp"
#include "pipeline/blink_discovery.hpp"
#include "test_util.hpp"

using namespace uvdar::pipeline;
using uvdar::test::Image;

namespace {

constexpr int kW = 752, kH = 480;

// A dark frame with what a real sensor adds: read noise, fixed-pattern noise (the same every
// frame), hot pixels and a bright steady texture, plus this frame's row banding.
struct Sensor {
  std::mt19937 rng{7};
  std::vector<float> fixed = std::vector<float>(std::size_t(kW) * kH);
  std::vector<std::pair<int, int>> hot;
  Sensor() {
    std::normal_distribution<float> n(0, 3);
    for (auto& f : fixed) f = n(rng);
    std::uniform_int_distribution<int> px(0, kW * kH - 1);
    for (int i = 0; i < 60; ++i) {  // hot pixels
      const int at = px(rng);
      fixed[std::size_t(at)] += 120;
      hot.emplace_back(at % kW, at / kW);
    }
    for (int y = 100; y < 140; ++y)  // a sunlit patch of texture
      for (int x = 500; x < 560; ++x) fixed[std::size_t(y) * kW + std::size_t(x)] += 40.0f * float((x / 3 + y / 5) % 2);
  }
  bool near_steady_structure(const DetectedPoint& p) const {
    if (p.x >= 495 && p.x < 565 && p.y >= 95 && p.y < 145) return true;
    for (auto [x, y] : hot)
      if (std::abs(p.x - float(x)) < 3 && std::abs(p.y - float(y)) < 3) return true;
    return false;
  }
  Image frame(double read_sigma, double row_sigma) {
    Image img(kW, kH);
    std::normal_distribution<double> read(0, read_sigma), row(0, row_sigma);
    for (int y = 0; y < kH; ++y) {
      const double ro = row(rng);
      for (int x = 0; x < kW; ++x) {
        const double v = 20 + fixed[std::size_t(y) * kW + std::size_t(x)] + ro + read(rng);
        img.at(x, y) = std::uint8_t(std::clamp(std::lround(v), 0L, 255L));
      }
    }
    return img;
  }
};

bool near(const DetectedPoint& p, double x, double y, double r) {
  return (p.x - x) * (p.x - x) + (p.y - y) * (p.y - y) <= r * r;
}

}  // namespace

// A LED too dim for any per-pixel threshold (peak 26 over read noise 3, fixed pattern 3 and
// row banding 1.5) is found in the frames where it lights up; nothing steady ever is, and
// noise alone passes about as rarely as a 6-sigma threshold says.
TEST(BlinkDiscovery, FindsADimBlinkingLedAndNothingSteady) {
  Sensor sensor;
  BlinkDiscovery disc(AdaptiveParams{}.discovery_snr, kW, kH, {});
  const double lx = 300.3, ly = 200.6;
  const int frames = 400;
  int lit_edges = 0, found = 0, on_structure = 0, elsewhere = 0;
  bool was_on = false;
  for (int f = 0; f < frames; ++f) {
    const bool on = (f / 2) % 3 != 0;  // ON ON ON ON OFF OFF: an edge every 6 frames
    Image img = sensor.frame(3.0, 1.5);
    if (on) img.spot(lx, ly, 26, 0.9);
    DetectedFrame out;
    disc.process(img.view(), nullptr, out);
    if (on && !was_on && f > 0) ++lit_edges;
    for (std::uint32_t i = 0; i < out.count; ++i) {
      if (near(out.points[i], lx, ly, 1.5)) ++found;
      else if (sensor.near_steady_structure(out.points[i])) ++on_structure;
      else ++elsewhere;
    }
    was_on = on;
  }
  EXPECT_GE(lit_edges, 60);
  // Its matched-filter SNR is 13.8 in one frame; its rise over two frames' noise, in the
  // best 4x4 window on the 2-pixel grid, 6-8 sigma: found on about half of its edges (31
  // of 67 here), so a track starts within a few edges. Only where it lit up.
  EXPECT_GE(found, lit_edges / 3) << "of " << lit_edges << " edges";
  EXPECT_LE(found, lit_edges);
  EXPECT_EQ(on_structure, 0);  // hot pixels, fixed pattern and texture cancel
  // ~90,000 windows a frame at 6 sigma: 1e-4 false points a frame on Gaussian noise.
  EXPECT_LE(elsewhere, 2);
}

// Where a point or a track already is, the discovery adds nothing: that LED is followed.
TEST(BlinkDiscovery, AddsNothingWhereAPointOrATrackAlreadyIs) {
  Sensor sensor;
  BlinkDiscovery disc(AdaptiveParams{}.discovery_snr, kW, kH, {});
  Predictions predictions;
  predictions.points[predictions.count++] = {400.5f, 300.2f, -1, 1};
  int near_prediction = 0, near_point = 0, free_led = 0;
  for (int f = 0; f < 60; ++f) {
    const bool on = f % 2 == 1;
    Image img = sensor.frame(2.0, 0.0);
    if (on) {
      img.spot(400.5, 300.2, 60, 0.9);  // tracked
      img.spot(100.2, 100.7, 60, 0.9);  // already a point this frame
      img.spot(200.4, 350.1, 60, 0.9);  // neither
    }
    DetectedFrame out;
    out.points[out.count++] = {100.2f, 100.7f, 80, 5};
    disc.process(img.view(), &predictions, out);
    for (std::uint32_t i = 1; i < out.count; ++i) {
      near_prediction += near(out.points[i], 400.5, 300.2, 3);
      near_point += near(out.points[i], 100.2, 100.7, 3);
      free_led += near(out.points[i], 200.4, 350.1, 1.0);
    }
  }
  EXPECT_EQ(near_prediction, 0);
  EXPECT_EQ(near_point, 0);
  EXPECT_GE(free_led, 25);  // 29 frames where it lit up (the first frame has no previous)
}

// Masked pixels never give points, and snr 0 turns the stage off.
TEST(BlinkDiscovery, HonoursTheMaskAndCanBeTurnedOff) {
  std::vector<std::uint8_t> mask(std::size_t(kW) * kH, 1);
  for (int y = 180; y < 220; ++y)
    for (int x = 280; x < 320; ++x) mask[std::size_t(y) * kW + std::size_t(x)] = 0;
  const double snr = AdaptiveParams{}.discovery_snr;
  BlinkDiscovery masked(snr, kW, kH, mask), off(0.0, kW, kH, {}), plain(snr, kW, kH, {});
  EXPECT_FALSE(off.enabled());
  int in_mask = 0, with_off = 0, unmasked = 0;
  std::mt19937 rng(3);
  for (int f = 0; f < 40; ++f) {
    Image img(kW, kH);
    img.noise(rng, 20, 2);
    if (f % 2) img.spot(300, 200, 80, 0.9);
    DetectedFrame a, b, c;
    masked.process(img.view(), nullptr, a);
    off.process(img.view(), nullptr, b);
    plain.process(img.view(), nullptr, c);
    in_mask += int(a.count);
    with_off += int(b.count);
    unmasked += int(c.count);
  }
  EXPECT_EQ(in_mask, 0);
  EXPECT_EQ(with_off, 0);
  EXPECT_GE(unmasked, 18);
}
