// Local mode's matched-filter detector on synthetic frames: Gaussian-PSF LEDs of a given
// integrated SNR (|signal|_2 / sigma over the LED's pixels, the ideal matched filter's) on
// white Gaussian noise, rounded to 8 bits as a camera does.
#include <gtest/gtest.h>

#include <cmath>
#include <cstdint>
#include <string>
#include <vector>

#include "pipeline/adaptive_detector.hpp"
#include "pipeline/matched_filter_detector.hpp"
#include "pipeline/prefilter.hpp"
#include "pipeline/static_detector.hpp"
#include "test_util.hpp"

using namespace uvdar::pipeline;

namespace {

// splitmix64 + Box-Muller: a million normal samples in a few ms (a 752x480 frame each).
struct FastNormal {
  std::uint64_t s;
  explicit FastNormal(std::uint64_t seed) : s(seed * 0x9e3779b97f4a7c15ull + 1) {}
  std::uint64_t next() {
    std::uint64_t z = (s += 0x9e3779b97f4a7c15ull);
    z = (z ^ (z >> 30)) * 0xbf58476d1ce4e5b9ull;
    z = (z ^ (z >> 27)) * 0x94d049bb133111ebull;
    return z ^ (z >> 31);
  }
  double uniform() { return (double(next() >> 11) + 0.5) * (1.0 / 9007199254740992.0); }
  bool have = false;
  double spare = 0;
  double operator()() {  // Marsaglia's polar method
    if (have) {
      have = false;
      return spare;
    }
    double u, v, q;
    do {
      u = 2 * uniform() - 1;
      v = 2 * uniform() - 1;
      q = u * u + v * v;
    } while (q >= 1 || q == 0);
    const double m = std::sqrt(-2 * std::log(q) / q);
    spare = v * m;
    have = true;
    return u * m;
  }
};

// Whole noise frames fast: 2^20 pre-drawn, rounded normal samples picked by independent
// random indices (3 per 64-bit draw), so 1000 frames of 752x480 take about a second.
struct NoiseTable {
  std::vector<std::uint8_t> v;
  NoiseTable(double level, double sigma, FastNormal& rng) : v(1u << 20) {
    for (auto& x : v) x = std::uint8_t(std::clamp(std::lround(level + sigma * rng()), 0L, 255L));
  }
  void fill(FastNormal& rng, std::vector<std::uint8_t>& px) const {
    std::size_t i = 0;
    while (i < px.size()) {
      const std::uint64_t r = rng.next();
      for (int k = 0; k < 3 && i < px.size(); ++k) px[i++] = v[(r >> (20 * k)) & 0xfffff];
    }
  }
};

struct Led {
  double x, y, snr;
};

// Background `level`, noise `sigma`, and LEDs of PSF sigma `psf`, each scaled to its
// integrated SNR over the pixels it lights.
struct Scene {
  int w, h;
  double level, sigma, psf = 0.8;
  std::vector<double> f;
  Scene(int w_, int h_, double level_, double sigma_) : w(w_), h(h_), level(level_), sigma(sigma_), f(std::size_t(w_) * h_) {}
  double peak_for(const Led& l) const {
    double s2 = 0;
    for (int dy = -5; dy <= 5; ++dy)
      for (int dx = -5; dx <= 5; ++dx) {
        const double ex = std::floor(l.x) + dx - l.x, ey = std::floor(l.y) + dy - l.y;
        const double g = std::exp(-(ex * ex + ey * ey) / (2 * psf * psf));
        s2 += g * g;
      }
    return l.snr * sigma / std::sqrt(s2);
  }
  void render(const std::vector<Led>& leds, FastNormal& rng, std::vector<std::uint8_t>& px) {
    px.resize(f.size());
    if (leds.empty()) {
      for (auto& p : px) p = std::uint8_t(std::clamp(std::lround(level + sigma * rng()), 0L, 255L));
      return;
    }
    std::fill(f.begin(), f.end(), level);
    for (const Led& l : leds) {
      const double a = peak_for(l);
      for (int y = std::max(0, int(l.y) - 5); y <= std::min(h - 1, int(l.y) + 5); ++y)
        for (int x = std::max(0, int(l.x) - 5); x <= std::min(w - 1, int(l.x) + 5); ++x)
          f[std::size_t(y) * w + x] += a * std::exp(-((x - l.x) * (x - l.x) + (y - l.y) * (y - l.y)) / (2 * psf * psf));
    }
    for (std::size_t i = 0; i < f.size(); ++i)
      px[i] = std::uint8_t(std::clamp(std::lround(f[i] + sigma * rng()), 0L, 255L));
  }
};

Predictions predictions_at(const std::vector<Led>& leds) {
  Predictions p;
  for (const Led& l : leds) p.points[p.count++] = {float(l.x), float(l.y), -1, p.count};
  return p;
}

int found_near(const DetectedPoint* pts, std::size_t n, const Led& l, float r = 1.5f) {
  int k = 0;
  for (std::size_t i = 0; i < n; ++i)
    k += std::hypot(pts[i].x - l.x, pts[i].y - l.y) <= r;
  return k;
}

}  // namespace

TEST(MatchedFilter, NoiseEstimateIsThePixelNoise) {
  for (double sigma : {1.4, 4.0, 6.0}) {
    FastNormal rng(11);
    Scene s(320, 240, 20, sigma);
    std::vector<std::uint8_t> px;
    MatchedFilterDetector mf({}, 320, 240);
    std::vector<DetectedPoint> out(kMaxPointsPerFrame);
    for (int i = 0; i < 8; ++i) {
      s.render({{100.3, 80.6, 40}}, rng, px);  // a bright LED in a tile must not inflate it
      mf.detect({px.data(), 320, 240, 320}, {}, out.data(), out.size());
    }
    // 8-bit rounding adds its own 1/12 DN^2 of real noise.
    const double expect = std::sqrt(sigma * sigma + 1.0 / 12);
    EXPECT_NEAR(mf.sigma_at(100, 80), expect, 0.08 * expect) << "sigma " << sigma << ", the LED's tile";
    EXPECT_NEAR(mf.sigma_at(250, 200), expect, 0.08 * expect) << "sigma " << sigma;
  }
}

// The statistic's normalisation (K): on pure noise the SNR at any pixel is unit normal.
TEST(MatchedFilter, SnrIsUnitNormalOnNoise) {
  FastNormal rng(12);
  Scene s(320, 240, 20, 4);
  std::vector<std::uint8_t> px;
  MatchedFilterDetector mf({}, 320, 240);
  std::vector<DetectedPoint> out(kMaxPointsPerFrame);
  double sum = 0, sum2 = 0;
  int n = 0;
  for (int frame = 0; frame < 40; ++frame) {
    s.render({}, rng, px);
    const FrameView v{px.data(), 320, 240, 320};
    mf.detect(v, {}, out.data(), out.size());
    for (int y = 10; y < 230; y += 7)
      for (int x = 10; x < 310; x += 7) {
        const double z = mf.snr_at(v, x, y);
        sum += z;
        sum2 += z * z;
        ++n;
      }
  }
  const double mean = sum / n, sd = std::sqrt(sum2 / n - mean * mean);
  EXPECT_NEAR(mean, 0, 0.05);
  EXPECT_NEAR(sd, 1, 0.06);
}

// A tracked LED of integrated SNR 6 (peak ~4 sigma, ~17 DN on sigma 4) anywhere on the pixel
// grid, its prediction 0.7 px off, is a point in at least 99 % of frames (track_snr).
TEST(MatchedFilter, TrackedLedOfSnr6IsFound) {
  FastNormal rng(13);
  Scene s(160, 120, 20, 4);
  std::vector<std::uint8_t> px;
  MatchedFilterDetector mf({}, 160, 120);
  std::vector<DetectedPoint> out(kMaxPointsPerFrame);
  int found = 0, extra = 0;
  constexpr int kTrials = 1000;
  for (int t = 0; t < kTrials; ++t) {
    const Led led{60 + rng.uniform() * 40, 40 + rng.uniform() * 40, 6};
    s.render({led}, rng, px);
    const std::size_t n = mf.detect({px.data(), 160, 120, 160}, predictions_at({{led.x + 0.5, led.y - 0.5, 0}}), out.data(), out.size());
    const int k = found_near(out.data(), n, led);
    found += k > 0;
    extra += int(n) - k;
  }
  EXPECT_GE(found, kTrials * 99 / 100);
  EXPECT_LE(extra, 2) << "points away from the LED";
}

// A new LED (no prediction) must meet the whole frame's threshold (birth_snr), chosen for the
// false alarms of 360,000 pixels: at SNR 6 it is found in about a third of single frames,
// so it is born within its first few lit frames (>= 95 % within 10); from SNR 10 it is
// found in >= 99 % of single frames.
TEST(MatchedFilter, NewLedIsBornAnywhere) {
  FastNormal rng(14);
  Scene s(160, 120, 20, 4);
  std::vector<std::uint8_t> px;
  MatchedFilterDetector mf({}, 160, 120);
  std::vector<DetectedPoint> out(kMaxPointsPerFrame);
  for (double snr : {6.0, 10.0}) {
    int found = 0, born = 0;
    constexpr int kTrials = 300, kFrames = 10;
    for (int t = 0; t < kTrials; ++t) {
      const Led led{20 + rng.uniform() * 120, 15 + rng.uniform() * 90, snr};
      bool hit_any = false;
      for (int frame = 0; frame < kFrames; ++frame) {
        s.render({led}, rng, px);
        const std::size_t n = mf.detect({px.data(), 160, 120, 160}, {}, out.data(), out.size());
        const bool hit = found_near(out.data(), n, led) > 0;
        if (frame == 0) found += hit;
        hit_any |= hit;
      }
      born += hit_any;
    }
    std::printf("new LED, SNR %.1f: found in %.1f %% of single frames, within %d frames %.1f %%\n", snr,
                100.0 * found / kTrials, kFrames, 100.0 * born / kTrials);
    if (snr == 6.0) EXPECT_GE(born, kTrials * 95 / 100);
    else EXPECT_GE(found, kTrials * 99 / 100);
  }
}

// The false-alarm rate birth_snr was chosen for: about 1e-3 points per 752x480 frame of white
// noise (one every 17 s at 60 Hz, a single frame's point that never decodes). Measured: at
// most a few in 1000 frames (sigma 4 on a background of 20, and dark: sigma 1.4 on 6), and
// none at all half a sigma higher.
TEST(MatchedFilter, NoiseFramesGiveNoPoint) {
  struct Case {
    double level, sigma;
    int frames;
  };
  for (const Case c : {Case{20, 4, 1000}, Case{6, 1.4, 1000}}) {
    FastNormal rng(15);
    const NoiseTable noise(c.level, c.sigma, rng);
    std::vector<std::uint8_t> px(752 * 480);
    MatchedFilterDetector shipped({}, 752, 480);
    MatchedFilterParams higher;
    higher.birth_snr += 0.5f;
    MatchedFilterDetector strict(higher, 752, 480);
    std::vector<DetectedPoint> out(kMaxPointsPerFrame);
    std::size_t points = 0, strict_points = 0, overflow = 0;
    for (int frame = 0; frame < c.frames; ++frame) {
      noise.fill(rng, px);
      points += shipped.detect({px.data(), 752, 480, 752}, {}, out.data(), out.size());
      strict_points += strict.detect({px.data(), 752, 480, 752}, {}, out.data(), out.size());
      overflow += shipped.candidate_overflow();
    }
    std::printf("sigma %.1f: %zu false points in %d frames of 752x480 (%zu at birth_snr + 0.5)\n", c.sigma, points,
                c.frames, strict_points);
    EXPECT_LE(points, 5u) << "sigma " << c.sigma << ": false points in " << c.frames << " frames";
    EXPECT_EQ(strict_points, 0u) << "sigma " << c.sigma;
    EXPECT_EQ(overflow, 0u);
  }
}

// Near predictions the threshold is lower (track_snr within track_radius_px): on noise, 20
// predicted places give false points at a measured rate of about 1.3e-2 per prediction and
// frame (the price of finding an SNR-6 LED in 99 % of frames); bounded here at 3e-2.
TEST(MatchedFilter, PredictionsOnNoiseRarelyGivePoints) {
  FastNormal rng(16);
  const NoiseTable noise(20, 4, rng);
  std::vector<std::uint8_t> px(752 * 480);
  MatchedFilterDetector mf({}, 752, 480);
  std::vector<DetectedPoint> out(kMaxPointsPerFrame);
  std::vector<Led> places;
  for (int i = 0; i < 20; ++i) places.push_back({40.0 + 33 * i, 50.0 + 19 * i, 0});
  const Predictions p = predictions_at(places);
  std::size_t points = 0;
  constexpr int kFrames = 1000;
  for (int frame = 0; frame < kFrames; ++frame) {
    noise.fill(rng, px);
    points += mf.detect({px.data(), 752, 480, 752}, p, out.data(), out.size());
  }
  EXPECT_LE(double(points) / (kFrames * 20.0), 3e-2) << points << " false points";
}

// A steady 7x5 grid of LEDs, from faint (SNR 10) to saturated: exactly 35 points, one on each.
TEST(MatchedFilter, GridOf35LedsGives35Points) {
  FastNormal rng(17);
  Scene s(752, 480, 12, 2.5);
  std::vector<Led> grid;
  for (int r = 0; r < 5; ++r)
    for (int c = 0; c < 7; ++c) grid.push_back({80.0 + 95 * c + 0.31 * r, 60.0 + 88 * r + 0.17 * c, 10.0 * std::pow(1.25, r * 7 + c)});
  std::vector<std::uint8_t> px;
  AdaptiveDetector ad(DetectorMode::kLocal, {}, 752, 480);
  for (int frame = 0; frame < 20; ++frame) {
    s.render(grid, rng, px);
    DetectedFrame out;
    out.count = 0;
    ad.process({px.data(), 752, 480, 752}, {}, out);
    EXPECT_EQ(out.count, 35u) << "frame " << frame;
    for (const Led& l : grid) {
      int k = 0;
      for (std::uint32_t i = 0; i < out.count; ++i) k += std::hypot(out.points[i].x - l.x, out.points[i].y - l.y) <= 1.0;
      EXPECT_EQ(k, 1) << "LED at " << l.x << "," << l.y << " SNR " << l.snr << ", frame " << frame;
    }
  }
}

// Two LEDs 3 px apart, the brighter 4x the fainter (SNR 60 and 15), at random orientations
// and sub-pixel positions: two points, one on each.
TEST(MatchedFilter, ClosePairFourToOneGivesTwoPoints) {
  FastNormal rng(18);
  Scene s(160, 120, 20, 4);
  std::vector<std::uint8_t> px;
  MatchedFilterDetector mf({}, 160, 120);
  std::vector<DetectedPoint> out(kMaxPointsPerFrame);
  for (int t = 0; t < 100; ++t) {
    const double a = rng.uniform() * 6.283185307179586;
    const Led bright{70 + rng.uniform(), 55 + rng.uniform(), 60};
    const Led faint{bright.x + 3 * std::cos(a), bright.y + 3 * std::sin(a), 15};
    s.render({bright, faint}, rng, px);
    const std::size_t n = mf.detect({px.data(), 160, 120, 160}, {}, out.data(), out.size());
    EXPECT_EQ(n, 2u) << "trial " << t << " angle " << a;
    EXPECT_EQ(found_near(out.data(), n, bright, 1.0f), 1) << "trial " << t;
    EXPECT_EQ(found_near(out.data(), n, faint, 1.0f), 1) << "trial " << t << " angle " << a;
  }
}

#if defined(__x86_64__)
// The SSE2 and AVX2 pre-filters and noise sums agree (the AVX2 one where the CPU has it).
TEST(MatchedFilter, SimdLevelsAgree) {
  if (std::string(simd_level()) != "avx2") GTEST_SKIP() << "no AVX2 on this CPU";
  FastNormal rng(19);
  Scene s(752, 480, 30, 3);
  std::vector<Led> leds;
  for (int i = 0; i < 40; ++i) leds.push_back({10 + rng.uniform() * 730, 10 + rng.uniform() * 460, 3 + rng.uniform() * 20});
  std::vector<std::uint8_t> px;
  s.render(leds, rng, px);
  const FrameView v{px.data(), 752, 480, 752};
  const int tx = (752 + kTileW - 1) / kTileW, ty = (480 + kTileH - 1) / kTileH;
  std::vector<TileClip> clip(std::size_t(tx * ty));
  for (std::size_t i = 0; i < clip.size(); ++i) clip[i] = {std::uint8_t(5 + i % 20), std::uint8_t(30 + i % 40)};
  std::vector<TileSums> a(clip.size()), b(clip.size());
  tile_sums_sse2(v, clip.data(), tx, a.data());
  tile_sums_avx2(v, clip.data(), tx, b.data());
  for (std::size_t i = 0; i < a.size(); ++i) {
    EXPECT_EQ(a[i].diff_sum, b[i].diff_sum) << i;
    EXPECT_EQ(a[i].level_sum, b[i].level_sum) << i;
    EXPECT_EQ(a[i].diff_n, b[i].diff_n) << i;
  }
  std::vector<PrefilterTile> tiles(clip.size());
  for (std::size_t i = 0; i < tiles.size(); ++i) tiles[i] = {std::uint8_t(20 + i % 7), std::uint8_t(i % 3), std::uint8_t(i % 11 == 0 ? 255 : 25 + i % 40)};
  CandidateList ca(1 << 18), cb(1 << 18);
  prefilter_sse2(v, tiles.data(), tx, ca);
  prefilter_avx2(v, tiles.data(), tx, cb);
  ASSERT_GT(ca.count, 100u);
  const auto sorted = [](const CandidateList& c) {
    std::vector<std::uint32_t> k;
    for (std::size_t i = 0; i < c.count; ++i) k.push_back(std::uint32_t(c.pixels[i].y) << 16 | c.pixels[i].x);
    std::sort(k.begin(), k.end());
    return k;
  };
  EXPECT_EQ(sorted(ca), sorted(cb));
}
#endif
