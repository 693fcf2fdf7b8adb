// The shipped BlinkDiscovery must give exactly the output of its reference (the
// implementation before its speed-up, tests/blink_discovery_reference.*) on every input:
// same points, bit for bit, in the same order, and the same noise figure, frame after frame
// (the stage keeps the previous frame's bins, so whole sequences are compared). The inputs
// are built to reach every branch: dim and bright blinking LEDs, more spots than candidates
// kept, read noise from none to saturating, row banding, hot pixels, flat plateaus, frames
// that jump from black to white, masks, points and predictions already present, odd sizes,
// strides wider than the image, and snr values from the shipped 6 down to ones where nearly
// every window passes.
#include <gtest/gtest.h>

#include <cstring>
#include <random>
#include <sstream>

#include "blink_discovery_reference.hpp"
#include "pipeline/blink_discovery.hpp"
#include "pipeline/blink_discovery_simd.hpp"

using namespace uvdar::pipeline;
using uvdar::test::ReferenceBlinkDiscovery;

namespace {

struct Led {
  double x, y, peak, sigma;
  int period, phase;  // lit when (frame + phase) % period < period / 2
};

struct Case {
  int width, height, pad;  // pad: bytes per row beyond the width (garbage, never pixels)
  double snr;
  double read_sigma, row_sigma, background;
  int leds, hot_pixels;
  bool mask, existing_points, predictions, wild_frames;
  unsigned seed;
  int frames;
};

std::string describe(const Case& c) {
  std::ostringstream s;
  s << c.width << "x" << c.height << " pad " << c.pad << " snr " << c.snr << " read " << c.read_sigma << " row "
    << c.row_sigma << " bg " << c.background << " leds " << c.leds << " hot " << c.hot_pixels << " mask " << c.mask
    << " points " << c.existing_points << " predictions " << c.predictions << " wild " << c.wild_frames << " seed "
    << c.seed;
  return s.str();
}

class Scene {
 public:
  explicit Scene(const Case& c) : c_(c), rng_(c.seed), stride_(c.width + c.pad) {
    const std::size_t n = std::size_t(c.width) * std::size_t(c.height);
    fixed_.resize(n);
    std::normal_distribution<float> fpn(0, 3);
    for (auto& f : fixed_) f = fpn(rng_);
    if (n > 0) {
      std::uniform_int_distribution<std::size_t> px(0, n - 1);
      std::uniform_real_distribution<float> heat(30, 230);
      for (int i = 0; i < c.hot_pixels; ++i) fixed_[px(rng_)] += heat(rng_);
    }
    std::uniform_real_distribution<double> ux(-2, c.width + 2), uy(-2, c.height + 2), peak(3, 260), sig(0.4, 2.5);
    std::uniform_int_distribution<int> period(2, 9), phase(0, 8);
    for (int i = 0; i < c.leds; ++i) leds_.push_back({ux(rng_), uy(rng_), peak(rng_), sig(rng_), period(rng_), phase(rng_)});
    if (c.mask) {
      mask_.assign(n, 1);
      std::uniform_int_distribution<int> mx(0, std::max(0, c.width - 1)), my(0, std::max(0, c.height - 1)), side(1, 40);
      for (int k = 0; k < 6; ++k) {  // rectangles
        const int x0 = mx(rng_), y0 = my(rng_), w = side(rng_), h = side(rng_);
        for (int y = y0; y < std::min(c.height, y0 + h); ++y)
          for (int x = x0; x < std::min(c.width, x0 + w); ++x) mask_[std::size_t(y) * std::size_t(c.width) + std::size_t(x)] = 0;
      }
      if (n > 0) {
        std::uniform_int_distribution<std::size_t> px(0, n - 1);
        for (std::size_t k = 0; k < n / 200; ++k) mask_[px(rng_)] = 0;  // scattered pixels
      }
    }
    buffer_.resize(std::size_t(stride_) * std::size_t(std::max(1, c.height)));
  }

  const std::vector<std::uint8_t>& mask() const { return mask_; }

  FrameView frame(int f) {
    std::uniform_int_distribution<int> byte(0, 255);
    for (auto& b : buffer_) b = std::uint8_t(byte(rng_));  // the padding stays garbage
    const int kind = c_.wild_frames ? std::uniform_int_distribution<int>(0, 7)(rng_) : 0;
    std::normal_distribution<double> read(0, std::max(1e-9, c_.read_sigma)), row(0, std::max(1e-9, c_.row_sigma));
    for (int y = 0; y < c_.height; ++y) {
      std::uint8_t* out = buffer_.data() + std::size_t(y) * std::size_t(stride_);
      const double ro = c_.row_sigma > 0 ? row(rng_) : 0.0;
      for (int x = 0; x < c_.width; ++x) {
        double v = 0;
        switch (kind) {
          case 1: v = 255; break;                               // white
          case 2: v = 0; break;                                 // black
          case 3: v = byte(rng_); break;                        // uniform bytes
          case 4: v = c_.background + 40 * ((x / 2 + y / 2) % 2); break;  // flat plateaus, ties
          default:
            v = c_.background + fixed_[std::size_t(y) * std::size_t(c_.width) + std::size_t(x)] + ro +
                (c_.read_sigma > 0 ? read(rng_) : 0.0);
        }
        out[x] = std::uint8_t(std::clamp(std::lround(v), 0L, 255L));
      }
    }
    for (const Led& l : leds_) {
      if ((f + l.phase) % l.period >= l.period / 2) continue;
      const int r = int(std::ceil(4 * l.sigma));
      for (int y = std::max(0, int(l.y) - r); y <= std::min(c_.height - 1, int(l.y) + r); ++y)
        for (int x = std::max(0, int(l.x) - r); x <= std::min(c_.width - 1, int(l.x) + r); ++x) {
          std::uint8_t& p = buffer_[std::size_t(y) * std::size_t(stride_) + std::size_t(x)];
          const double d2 = (x - l.x) * (x - l.x) + (y - l.y) * (y - l.y);
          p = std::uint8_t(std::min(255.0, p + l.peak * std::exp(-d2 / (2 * l.sigma * l.sigma))));
        }
    }
    return {buffer_.data(), c_.width, c_.height, stride_};
  }

  // Points an earlier stage found this frame, and the tracker's predictions: some at LEDs.
  void seed_outputs(DetectedFrame& out, Predictions& pred) {
    std::uniform_real_distribution<float> ux(0, float(c_.width)), uy(0, float(c_.height));
    out.count = 0;
    pred.count = 0;
    if (c_.existing_points) {
      for (std::size_t i = 0; i < leds_.size() && i < 5; ++i)
        out.points[out.count++] = {float(leds_[i].x) + 0.7f, float(leds_[i].y) - 1.1f, 100, 4};
      out.points[out.count++] = {ux(rng_), uy(rng_), 50, 2};
    }
    if (c_.predictions) {
      for (std::size_t i = 5; i < leds_.size() && i < 12; ++i)
        pred.points[pred.count++] = {float(leds_[i].x) - 2.2f, float(leds_[i].y) + 0.4f, -1, 1};
      pred.points[pred.count++] = {ux(rng_), uy(rng_), -1, 1};
    }
  }

 private:
  Case c_;
  std::mt19937 rng_;
  int stride_;
  std::vector<float> fixed_;
  std::vector<Led> leds_;
  std::vector<std::uint8_t> mask_;
  std::vector<std::uint8_t> buffer_;
};

bool same_bits(float a, float b) { return std::memcmp(&a, &b, sizeof a) == 0; }

// Runs both over the case's frames; returns the points compared (so a caller can see that
// a case was not vacuous) and fails on the first difference.
int run_case_once(const Case& c) {
  Scene scene(c);
  BlinkDiscovery fast(c.snr, c.width, c.height, scene.mask());
  ReferenceBlinkDiscovery ref(c.snr, c.width, c.height, scene.mask());
  int compared = 0;
  for (int f = 0; f < c.frames; ++f) {
    const FrameView view = scene.frame(f);
    DetectedFrame a, b;
    Predictions pa, pb;
    scene.seed_outputs(a, pa);
    b.count = a.count;
    b.points = a.points;
    pb = pa;
    fast.process(view, c.predictions ? &pa : nullptr, a);
    ref.process(view, c.predictions ? &pb : nullptr, b);
    EXPECT_TRUE(same_bits(fast.last_bin_sigma(), ref.last_bin_sigma()))
        << describe(c) << (uvdar::pipeline::blink_simd::use_avx2() ? " avx2" : " sse2") << " frame " << f << ": sigma " << fast.last_bin_sigma() << " vs " << ref.last_bin_sigma();
    EXPECT_EQ(a.count, b.count) << describe(c) << (uvdar::pipeline::blink_simd::use_avx2() ? " avx2" : " sse2") << " frame " << f;
    if (a.count != b.count) return -1;
    for (std::uint32_t i = 0; i < a.count; ++i) {
      const DetectedPoint &p = a.points[i], &q = b.points[i];
      const bool same = same_bits(p.x, q.x) && same_bits(p.y, q.y) && p.peak == q.peak && p.pixels == q.pixels;
      EXPECT_TRUE(same) << describe(c) << (uvdar::pipeline::blink_simd::use_avx2() ? " avx2" : " sse2") << " frame " << f << " point " << i << ": (" << p.x << ", " << p.y << ", "
                        << p.peak << ", " << p.pixels << ") vs (" << q.x << ", " << q.y << ", " << q.peak << ", "
                        << q.pixels << ")";
      if (!same) return -1;
    }
    compared += int(b.count);
    if (::testing::Test::HasFailure()) return -1;
  }
  return compared;
}

// Both with the AVX2 kernels (where this CPU has them) and without (SSE2 and scalar).
int run_case(const Case& c) {
  uvdar::pipeline::blink_simd::allow_avx2(true);
  const int with = run_case_once(c);
  if (with < 0) return with;
  uvdar::pipeline::blink_simd::allow_avx2(false);
  const int without = run_case_once(c);
  uvdar::pipeline::blink_simd::allow_avx2(true);
  return without < 0 ? without : with;
}

}  // namespace

// The shipped size, with what a real sensor adds and blinking LEDs dim and bright.
TEST(BlinkDiscoveryEquivalence, FullFrameSensorScenes) {
  int points = 0;
  points += run_case({752, 480, 0, 6.0, 3.0, 1.5, 20, 30, 60, false, false, false, false, 1, 24});
  points += run_case({752, 480, 0, 6.0, 2.0, 0.0, 20, 12, 0, true, true, true, false, 2, 16});
  points += run_case({752, 480, 16, 6.0, 8.0, 4.0, 60, 200, 200, false, false, false, false, 3, 12});  // > 64 candidates
  points += run_case({752, 480, 0, 6.0, 0.0, 0.0, 20, 20, 0, false, false, false, false, 4, 10});      // no noise at all
  points += run_case({752, 480, 3, 3.0, 3.0, 6.0, 100, 40, 30, true, true, true, true, 5, 20});        // wild frames
  ASSERT_FALSE(HasFailure());
  EXPECT_GT(points, 200);  // the comparison had points to compare
}

// Small and odd sizes (down to no window at all), strides wider than the image, masks,
// existing points and predictions, every snr: random cases.
TEST(BlinkDiscoveryEquivalence, RandomSmallAndOddFrames) {
  std::mt19937 rng(2026);
  std::uniform_int_distribution<int> wdim(2, 160), hdim(1, 120), pad(0, 37), leds(0, 80), hot(0, 40), coin(0, 1),
      frames(2, 10);
  std::uniform_real_distribution<double> read(0, 25), row(0, 10), bg(0, 200);
  // Width from 2: the reference divides by zero at width 1 (see the last test).
  const double snrs[] = {6.0, 4.0, 2.0, 1.0, 0.3, 12.0};
  int points = 0;
  for (int i = 0; i < 400 && !HasFailure(); ++i) {
    Case c{wdim(rng), hdim(rng), pad(rng), snrs[i % 6], read(rng), row(rng), bg(rng), leds(rng), hot(rng),
           coin(rng) == 1, coin(rng) == 1, coin(rng) == 1, coin(rng) == 1, unsigned(rng()), frames(rng)};
    if (i % 7 == 0) c.read_sigma = 0;
    points += std::max(0, run_case(c));
  }
  ASSERT_FALSE(HasFailure());
  EXPECT_GT(points, 1000);
}

// Mid sizes around the SIMD group widths (8 and 16 bins) and odd widths at every residue.
TEST(BlinkDiscoveryEquivalence, WidthsAroundVectorGroups) {
  int points = 0;
  for (int w = 8; w <= 80 && !HasFailure(); ++w)
    points += std::max(0, run_case({w, 40 + w % 5, w % 3, w % 2 ? 2.0 : 6.0, 4.0, 2.0, 30, 12, 5, w % 4 == 0,
                                    w % 5 == 0, w % 6 == 0, w % 3 == 0, unsigned(w), 6}));
  for (int w : {640, 641, 743, 751, 753, 1280, 1920})
    points += std::max(0, run_case({w, 64 + w % 7, w % 5, 3.0, 5.0, 3.0, 40, 40, 20, true, false, true, true,
                                    unsigned(w), 6}));
  ASSERT_FALSE(HasFailure());
  EXPECT_GT(points, 100);
}

// A frame one pixel wide has no bin: the reference divided by its zero bins a row
// (SIGFPE); the shipped stage finds nothing there.
TEST(BlinkDiscoveryEquivalence, OnePixelWideFrameFindsNothing) {
  std::vector<std::uint8_t> px(64, 200);
  BlinkDiscovery disc(6.0, 1, 64, {});
  for (int f = 0; f < 3; ++f) {
    px[std::size_t(f) * 7] = std::uint8_t(f % 2 ? 255 : 0);
    DetectedFrame out;
    disc.process({px.data(), 1, 64, 1}, nullptr, out);
    EXPECT_EQ(out.count, 0u);
  }
}
