// Static mode against UVDAR's CPU detector (uv_led_detect_fast_cpu), point for point. The
// expectation comes from `uvdar_cpu` below: a plain single-pass re-statement of UVDAR's rules
// (docs/architecture.md, "Static mode"), written from the rule statement and sharing no code
// with the detector: no hit lists, no SIMD, its own ring tables.
#include <gtest/gtest.h>

#include <cmath>
#include <random>
#include <string>
#include <vector>

#include "pipeline/static_detector.hpp"
#include "test_util.hpp"

using namespace uvdar::pipeline;
using uvdar::test::Image;

namespace {

struct Px {
  int x, y;
  bool operator==(const Px& o) const { return x == o.x && y == o.y; }
};

struct UvdarOutput {
  std::vector<Px> kept;    // published points, in UVDAR's (row-major) order
  std::vector<Px> vetoed;  // points dropped for being near the sun
  std::vector<Px> sun;     // the sun clusters' integer means
};

// UVDAR's CPU detector, rule by rule:
// - visit pixels row-major; skip a marked pixel; test only a pixel brighter than T;
// - marker: all 16 radius-3 ring pixels at least T_diff darker, else all 24 radius-4 ring
//   pixels; a ring pixel outside the image fails that ring;
// - marker found: walk the pixels at distance < 4 that come later in row-major order (this
//   row at or right of the hit, the 3 rows below); the brightest one not yet marked (first
//   in row-major order on a tie) is the point; mark every one of them;
// - otherwise sun point: brighter than T_sun, both rings inside the image, no pixel of
//   either ring T_diff darker; it joins the first existing cluster whose integer mean
//   (sum / count, truncated) is closer than 20 px, else starts a new cluster;
// - at the end, drop every point closer than 25 px to a cluster's integer mean.
UvdarOutput uvdar_cpu(const Image& img, int t, int t_diff, int t_sun) {
  static const int ring3[16][2] = {{0, 3},  {0, -3}, {3, 0},  {-3, 0}, {1, 3},   {-1, 3},
                                   {1, -3}, {-1, -3}, {3, 1}, {3, -1}, {-3, 1},  {-3, -1},
                                   {2, 2},  {2, -2},  {-2, 2}, {-2, -2}};
  static const int ring4[24][2] = {{0, 4},  {0, -4}, {4, 0},  {-4, 0}, {3, 3},  {3, -3},
                                   {-3, 3}, {-3, -3}, {1, 4}, {-1, 4}, {1, -4}, {-1, -4},
                                   {4, 1},  {4, -1},  {-4, 1}, {-4, -1}, {2, 4}, {-2, 4},
                                   {2, -4}, {-2, -4}, {4, 2},  {4, -2},  {-4, 2}, {-4, -2}};
  const int w = img.width, h = img.height;
  auto v = [&](int x, int y) { return int(img.px[std::size_t(y) * w + x]); };
  auto inside = [&](int x, int y) { return x >= 0 && y >= 0 && x < w && y < h; };
  std::vector<char> marked(std::size_t(w) * h, 0);
  struct Cluster {
    long sx, sy, n;
  };
  std::vector<Cluster> clusters;
  std::vector<Px> points;
  for (int y = 0; y < h; ++y)
    for (int x = 0; x < w; ++x) {
      if (marked[std::size_t(y) * w + x]) continue;
      const int c = v(x, y);
      if (c <= t) continue;
      bool in3 = true, all3 = true, any3 = false, in4 = true, all4 = true, any4 = false;
      for (const auto& o : ring3) {
        if (!inside(x + o[0], y + o[1])) { in3 = false; continue; }
        const bool dark = c - v(x + o[0], y + o[1]) >= t_diff;
        all3 = all3 && dark;
        any3 = any3 || dark;
      }
      for (const auto& o : ring4) {
        if (!inside(x + o[0], y + o[1])) { in4 = false; continue; }
        const bool dark = c - v(x + o[0], y + o[1]) >= t_diff;
        all4 = all4 && dark;
        any4 = any4 || dark;
      }
      if ((in3 && all3) || (in4 && all4)) {
        Px best{x, y};
        int best_v = -1;
        for (int dy = 0; dy <= 3; ++dy)
          for (int dx = -3; dx <= 3; ++dx) {
            if (dx * dx + dy * dy >= 16 || (dy == 0 && dx < 0)) continue;
            const int xx = x + dx, yy = y + dy;
            if (!inside(xx, yy) || marked[std::size_t(yy) * w + xx]) continue;
            if (v(xx, yy) > best_v) { best_v = v(xx, yy); best = {xx, yy}; }
            marked[std::size_t(yy) * w + xx] = 1;
          }
        points.push_back(best);
      } else if (c > t_sun && in3 && in4 && !any3 && !any4) {
        bool joined = false;
        for (auto& cl : clusters) {
          const long dx = x - cl.sx / cl.n, dy = y - cl.sy / cl.n;
          if (dx * dx + dy * dy < 400) {
            cl.sx += x;
            cl.sy += y;
            ++cl.n;
            joined = true;
            break;
          }
        }
        if (!joined) clusters.push_back({x, y, 1});
      }
    }
  UvdarOutput out;
  for (const auto& cl : clusters) out.sun.push_back({int(cl.sx / cl.n), int(cl.sy / cl.n)});
  for (const Px& p : points) {
    bool near = false;
    for (const Px& s : out.sun) near = near || (p.x - s.x) * (p.x - s.x) + (p.y - s.y) * (p.y - s.y) < 625;
    (near ? out.vetoed : out.kept).push_back(p);
  }
  return out;
}

StaticDetectorParams uvdar_params(int t, bool sub_pixel = false) {
  StaticDetectorParams p;
  p.threshold = t;
  p.threshold_diff = t / 2;  // UVDAR derives T_diff = T/2
  p.threshold_sun = 150;
  p.max_points = kMaxPointsPerFrame;
  p.sub_pixel = sub_pixel;
  return p;
}

std::string show(const std::vector<Px>& v) {
  std::string s;
  for (const Px& p : v) s += "(" + std::to_string(p.x) + "," + std::to_string(p.y) + ") ";
  return s;
}

std::vector<Px> points_of(const DetectedFrame& f) {
  std::vector<Px> out;
  for (std::uint32_t i = 0; i < f.count; ++i) out.push_back({int(f.points[i].x), int(f.points[i].y)});
  return out;
}

// Both scans, integer positions: exactly UVDAR's points, in UVDAR's order, and its veto count.
// With sub-pixel centroids on: the same points, each within 1.5 px of UVDAR's.
void expect_uvdar(const Image& img, int t, const UvdarOutput& want) {
  const int w = img.width, h = img.height;
  StaticDetector det(uvdar_params(t), w, h);
  DetectedFrame simd, ref;
  det.detect(img.view(), simd);
  det.detect_reference(img.view(), ref);
  EXPECT_EQ(show(points_of(simd)), show(want.kept)) << "SIMD scan (" << simd_level() << "), T=" << t;
  EXPECT_EQ(show(points_of(ref)), show(want.kept)) << "scalar reference, T=" << t;
  EXPECT_EQ(simd.vetoed, want.vetoed.size()) << "T=" << t;
  EXPECT_EQ(simd.sun_clusters, want.sun.size()) << "T=" << t;
  EXPECT_EQ(ref.vetoed, want.vetoed.size()) << "T=" << t;
  EXPECT_EQ(ref.sun_clusters, want.sun.size()) << "T=" << t;

  StaticDetector sub(uvdar_params(t, true), w, h);
  DetectedFrame centroids;
  sub.detect(img.view(), centroids);
  ASSERT_EQ(centroids.count, want.kept.size()) << "T=" << t;
  for (std::uint32_t i = 0; i < centroids.count; ++i)
    EXPECT_LT(std::hypot(centroids.points[i].x - want.kept[i].x, centroids.points[i].y - want.kept[i].y), 1.5)
        << "point " << i << ", T=" << t;
}

struct SunScene {
  Image img{752, 480};
  std::vector<Px> leds;  // at 10, 25, 40, 60, 100 px from the disc's edge, then one by a glint and one by a patch at 180
};

// A saturated sun disc (radius 30) with a halo falling off outside it, on a noisy
// background, and five LEDs at growing distance from its edge, each in its own direction.
SunScene sun_scene(std::uint32_t seed) {
  SunScene s;
  std::mt19937 rng(seed);
  s.img.noise(rng, 12, 3);
  const double cx = 330.4, cy = 231.7, r = 30;
  for (int y = 0; y < s.img.height; ++y)
    for (int x = 0; x < s.img.width; ++x) {
      const double d = std::hypot(x - cx, y - cy) - r;
      const double add = d <= 0 ? 255.0 : 243.0 * std::exp(-d / 7.0);
      s.img.at(x, y) = std::uint8_t(std::min(255.0, s.img.at(x, y) + add));
    }
  const double gaps[5] = {10, 25, 40, 60, 100};
  const double angles[5] = {0.3, 1.6, 2.9, 4.2, 5.4};
  for (int i = 0; i < 5; ++i) {
    // Near a pixel centre, so that even at T = 200 the peak pixel is above T.
    const double x = std::round(cx + (r + gaps[i]) * std::cos(angles[i])) + 0.2;
    const double y = std::round(cy + (r + gaps[i]) * std::sin(angles[i])) - 0.1;
    s.img.spot(x, y, 235, 0.9);
    s.leds.push_back({int(std::lround(x)), int(std::lround(y))});
  }
  // A glint: a saturated blob whose radius-3 ring is all bright and whose radius-4 ring is
  // bright only along a bar to its right. For UVDAR that is neither a marker nor a sun point
  // (the sun test needs the radius-4 ring too), so the LED 18 px from it is kept.
  for (int y = 380; y <= 400; ++y)
    for (int x = 590; x <= 615; ++x) {
      const int dx = x - 600, dy = y - 390;
      if (dx * dx + dy * dy <= 12 || (dy >= -1 && dy <= 1 && dx >= 0 && dx <= 10)) s.img.at(x, y) = 255;
    }
  s.img.spot(582.2, 389.9, 235, 0.9);
  s.leds.push_back({582, 390});
  // A flat bright patch (a cloud, a lamp) at 180: sun at T = 50 and 100, but at T = 200 it
  // is no sun, since UVDAR tests no pixel at or below T; the LED by it is kept there.
  for (int y = 380; y < 404; ++y)
    for (int x = 100; x < 124; ++x) s.img.at(x, y) = 180;
  s.img.spot(134.2, 391.9, 235, 0.9);
  s.leds.push_back({134, 392});
  return s;
}

bool near_led(const Px& p, const Px& led) { return std::abs(p.x - led.x) <= 2 && std::abs(p.y - led.y) <= 2; }

}  // namespace

// The evaluation's finding: LEDs 25-60 px from the sun that UVDAR keeps and we vetoed. UVDAR
// vetoes from the merged sun clusters' means, which sit inside the disc, so only the LED
// 10 px from the edge goes; and at T = 200 (UVDAR's code default) the halo between T_sun
// and T is no sun at all.
TEST(StaticUvdar, SunVetoMatchesUvdarPointForPoint) {
  for (std::uint32_t seed : {1u, 2u, 3u})
    for (int t : {50, 100, 200}) {
      SCOPED_TRACE("seed " + std::to_string(seed) + ", T=" + std::to_string(t));
      const SunScene s = sun_scene(seed);
      const UvdarOutput want = uvdar_cpu(s.img, t, t / 2, 150);
      ASSERT_FALSE(want.sun.empty()) << "the scene must hold a sun for UVDAR";
      // Which LEDs UVDAR keeps, from the rule statement: every LED is a marker; the one
      // 10 px from the edge is closer than 25 px to a sun mean, the others are not.
      std::vector<bool> kept(7, false), vetoed(7, false);
      for (int i = 0; i < 7; ++i) {
        for (const Px& p : want.kept) kept[i] = kept[i] || near_led(p, s.leds[i]);
        for (const Px& p : want.vetoed) vetoed[i] = vetoed[i] || near_led(p, s.leds[i]);
        EXPECT_TRUE(kept[i] != vetoed[i]) << "LED " << i << " must be found once, kept or vetoed";
      }
      EXPECT_TRUE(vetoed[0]) << "the LED 10 px from the edge is vetoed";
      for (int i = 1; i < 5; ++i) EXPECT_TRUE(kept[i]) << "LED " << i << " (25-100 px from the edge) is kept";
      EXPECT_TRUE(kept[5]) << "the LED 18 px from the glint is kept";
      if (t == 200) {
        EXPECT_TRUE(kept[6]) << "at T = 200 the patch at 180 is no sun";
      } else {
        EXPECT_TRUE(vetoed[6]) << "at T <= 150 the patch at 180 is sun";
      }
      expect_uvdar(s.img, t, want);
    }
}

// No sun: UVDAR's threshold + ring test and its suppression, on noise, spots of every size
// and close pairs (2-6 px apart, where the suppression half-disc decides between one point
// and two).
TEST(StaticUvdar, NoSunFrameMatchesUvdarPointForPoint) {
  std::mt19937 rng(7);
  for (int trial = 0; trial < 12; ++trial) {
    Image img(320 + int(rng() % 300), 200 + int(rng() % 150));
    img.noise(rng, 8 + double(rng() % 20), 2 + double(rng() % 5));
    for (int s = 0; s < 30; ++s) {
      const double x = 6 + rng() % (img.width - 12), y = 6 + rng() % (img.height - 12);
      const double peak = 40 + rng() % 200, sigma = 0.6 + (rng() % 15) / 10.0;
      img.spot(x + (rng() % 100) / 100.0, y + (rng() % 100) / 100.0, peak, sigma);
      if (s % 3 == 0) {  // a neighbour 2-6 px away
        const double a = (rng() % 628) / 100.0, d = 2 + (rng() % 40) / 10.0;
        img.spot(x + d * std::cos(a), y + d * std::sin(a), 40 + rng() % 200, 0.8);
      }
    }
    for (int t : {50, 100, 200}) {
      SCOPED_TRACE("trial " + std::to_string(trial) + ", T=" + std::to_string(t));
      const UvdarOutput want = uvdar_cpu(img, t, t / 2, 150);
      ASSERT_TRUE(want.sun.empty());
      if (t == 50) {
        EXPECT_GE(want.kept.size(), 20u) << "the frame must hold points to compare";
      }
      expect_uvdar(img, t, want);
    }
  }
}

// Two LEDs 4-5 px apart side by side are two points for UVDAR (the second lies outside the
// first hit's half-disc); the 5 px clustering this replaced reported one.
TEST(StaticUvdar, LedsFourToFivePixelsApartAreTwoPoints) {
  for (double gap : {4.0, 4.5, 5.0}) {
    Image img(200, 100, 10);
    img.spot(100, 50, 150, 0.8);
    img.spot(100 + gap, 50, 150, 0.8);
    const UvdarOutput want = uvdar_cpu(img, 50, 25, 150);
    ASSERT_EQ(want.kept.size(), 2u) << "gap " << gap;
    expect_uvdar(img, 50, want);
  }
}
