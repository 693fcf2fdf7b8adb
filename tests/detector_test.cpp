#include <gtest/gtest.h>

#include <random>

#include "pipeline/static_detector.hpp"
#include "test_util.hpp"

using namespace uvdar::pipeline;
using uvdar::test::Image;

namespace {

void expect_identical(const DetectedFrame& a, const DetectedFrame& b) {
  ASSERT_EQ(a.count, b.count);
  EXPECT_EQ(a.truncated, b.truncated);
  EXPECT_EQ(a.sun_clusters, b.sun_clusters);
  EXPECT_EQ(a.vetoed, b.vetoed);
  for (std::uint32_t i = 0; i < a.count; ++i) {
    EXPECT_EQ(a.points[i].x, b.points[i].x) << i;
    EXPECT_EQ(a.points[i].y, b.points[i].y) << i;
    EXPECT_EQ(a.points[i].peak, b.points[i].peak) << i;
    EXPECT_EQ(a.points[i].pixels, b.points[i].pixels) << i;
  }
}

}  // namespace

TEST(StaticDetector, SimdScanMatchesScalarReferenceOnRandomFrames) {
  std::mt19937 rng(42);
  for (int trial = 0; trial < 60; ++trial) {
    // Odd sizes exercise the scalar edges of each row and the last partial block.
    const int w = 40 + int(rng() % 300), h = 12 + int(rng() % 120);
    Image img(w, h);
    img.noise(rng, double(rng() % 80), 2 + double(rng() % 20));
    for (int s = 0; s < 40; ++s)
      img.spot(rng() % w, rng() % h, 30 + rng() % 400, 0.5 + (rng() % 30) / 10.0);
    if (trial % 3 == 0)  // a saturated "sun"
      for (int y = 0; y < h; ++y)
        for (int x = 0; x < w; ++x)
          if ((x - w / 2) * (x - w / 2) + (y - h / 2) * (y - h / 2) < 36) img.at(x, y) = 255;
    StaticDetectorParams p;
    p.threshold = int(rng() % 200);
    p.threshold_diff = 1 + int(rng() % 60);
    p.threshold_sun = 100 + int(rng() % 150);
    std::vector<std::uint8_t> mask;
    if (trial % 4 == 1) {
      mask.assign(std::size_t(w) * h, 1);
      for (auto& m : mask) m = (rng() % 5) ? 255 : 0;
    }
    StaticDetector det(p, w, h, mask);
    DetectedFrame simd, ref;
    det.detect(img.view(), simd);
    det.detect_reference(img.view(), ref);
    SCOPED_TRACE("trial " + std::to_string(trial) + " " + simd_level());
    expect_identical(simd, ref);
  }
}

#if defined(__x86_64__)
// Both vector instances against the reference, hit for hit (scan_simd runs only one).
TEST(StaticDetector, Sse2AndAvx2ScansMatchTheReferenceHitForHit) {
  std::mt19937 rng(9);
  for (int trial = 0; trial < 40; ++trial) {
    const int w = 20 + int(rng() % 200), h = 10 + int(rng() % 80);
    Image img(w, h);
    img.noise(rng, double(rng() % 120), 2 + double(rng() % 30));
    for (int s = 0; s < 20; ++s) img.spot(rng() % w, rng() % h, 30 + rng() % 400, 0.5 + (rng() % 30) / 10.0);
    std::vector<std::uint8_t> mask(std::size_t(w) * h);
    for (auto& m : mask) m = (rng() % 7) ? 1 : 0;
    const ScanThresholds th{std::uint8_t(rng() % 200), std::uint8_t(1 + rng() % 60), std::uint8_t(100 + rng() % 150)};
    for (const std::uint8_t* m : {static_cast<const std::uint8_t*>(nullptr), static_cast<const std::uint8_t*>(mask.data())}) {
      HitList ref_m(100000), ref_s(100000), got_m(100000), got_s(100000);
      scan_reference(img.view(), m, th, ref_m, ref_s);
      auto same = [&](const HitList& a, const HitList& b) {
        if (a.count != b.count) return false;
        for (std::size_t i = 0; i < a.count; ++i)
          if (a.hits[i].x != b.hits[i].x || a.hits[i].y != b.hits[i].y) return false;
        return true;
      };
      scan_sse2(img.view(), m, th, got_m, got_s);
      EXPECT_TRUE(same(ref_m, got_m) && same(ref_s, got_s)) << "sse2 trial " << trial;
      if (std::string(simd_level()) == "avx2") {
        got_m.clear();
        got_s.clear();
        scan_avx2(img.view(), m, th, got_m, got_s);
        EXPECT_TRUE(same(ref_m, got_m) && same(ref_s, got_s)) << "avx2 trial " << trial;
      }
    }
  }
}

// The edges of the vector scan: every width from below one SSE2 block to past two AVX2 blocks
// (the scalar-only frames, the pre-tested first and last rows, the shifted last block), rows
// padded past the width (the scan must read only [0, width)), and isolated bright pixels
// everywhere, so the border rows, the edge columns 3 and width-4 and every lane of the
// last block hold hits of both kinds.
TEST(StaticDetector, Sse2AndAvx2ScansMatchTheReferenceAtEveryWidthAndStride) {
  std::mt19937 rng(23);
  int trial = 0;
  std::size_t markers = 0, sun_points = 0;
  for (int w = 7; w <= 84; ++w, ++trial) {
    const int h = 7 + int(rng() % 10), pad = (trial % 3) * 17;
    const int stride = w + pad;
    // Padding bright or dark: a read past the width shows either as a lost or an extra hit.
    std::vector<std::uint8_t> px(std::size_t(stride) * h, (trial / 3) % 2 ? 255 : 0);
    for (int y = 0; y < h; ++y)
      for (int x = 0; x < w; ++x) {
        std::uint8_t& v = px[std::size_t(y) * stride + x];
        v = std::uint8_t(rng() % 20);
        // Denser within 5 px of the frame's edge, where the scan's special cases are.
        const bool edge_band = x < 5 || y < 5 || x >= w - 5 || y >= h - 5;
        if (rng() % (edge_band ? 3 : 12) == 0) v = std::uint8_t(60 + rng() % 196);
      }
    if (trial % 2) {  // a saturated plateau (sun points), anywhere, borders included
      const int bx = int(rng() % std::uint32_t(w)), by = int(rng() % std::uint32_t(h));
      for (int y = by; y < std::min(h, by + 10); ++y)
        for (int x = bx; x < std::min(w, bx + 10); ++x) px[std::size_t(y) * stride + x] = 250;
    }
    const FrameView view{px.data(), w, h, stride};
    std::vector<std::uint8_t> mask(std::size_t(w) * h);
    for (auto& m : mask) m = (rng() % 6) ? 1 : 0;
    const ScanThresholds th{std::uint8_t(40 + rng() % 30), std::uint8_t(20 + rng() % 20), std::uint8_t(120 + rng() % 80)};
    for (const std::uint8_t* m : {static_cast<const std::uint8_t*>(nullptr), static_cast<const std::uint8_t*>(mask.data())}) {
      HitList ref_m(10000), ref_s(10000);
      scan_reference(view, m, th, ref_m, ref_s);
      auto same = [&](const HitList& a, const HitList& b) {
        if (a.count != b.count) return false;
        for (std::size_t i = 0; i < a.count; ++i)
          if (a.hits[i].x != b.hits[i].x || a.hits[i].y != b.hits[i].y) return false;
        return true;
      };
      markers += ref_m.count;  // the cases have hits to compare
      sun_points += ref_s.count;
      HitList got_m(10000), got_s(10000);
      scan_sse2(view, m, th, got_m, got_s);
      EXPECT_TRUE(same(ref_m, got_m) && same(ref_s, got_s)) << "sse2 w " << w << " stride " << stride << (m ? " mask" : "");
      if (std::string(simd_level()) == "avx2") {
        got_m.clear();
        got_s.clear();
        scan_avx2(view, m, th, got_m, got_s);
        EXPECT_TRUE(same(ref_m, got_m) && same(ref_s, got_s)) << "avx2 w " << w << " stride " << stride << (m ? " mask" : "");
      }
    }
  }
  EXPECT_GT(markers, 500u);
  EXPECT_GT(sun_points, 20u);
}
#endif

TEST(StaticDetector, SubPixelCentroidOfOneSpot) {
  Image img(752, 480, 5);
  img.spot(300.3, 200.7, 180, 1.0);
  StaticDetector det({}, 752, 480);
  DetectedFrame out;
  det.detect(img.view(), out);
  ASSERT_EQ(out.count, 1u);
  EXPECT_NEAR(out.points[0].x, 300.3, 0.1);
  EXPECT_NEAR(out.points[0].y, 200.7, 0.1);
  EXPECT_GE(out.points[0].peak, 160);  // the spot's centre is off the pixel grid
}

// The centroid's definition, stated plainly: over the 5x5 around the peak pixel (clipped to
// the frame), weights I * n - S clipped at 0, where S is the sum of the n radius-4 ring
// pixels inside the frame. Spots in the middle and right at every border, so both the
// fixed-offset path and the clipped one are held to it, to the float.
TEST(StaticDetector, SubPixelPositionIsTheWeightedMeanAboveTheRingMean) {
  std::mt19937 rng(11);
  for (int trial = 0; trial < 40; ++trial) {
    Image img(160, 120);
    img.noise(rng, 10, 3);
    const double xs[] = {3.2, 4.6, 80.4, 151.7, 155.9};
    const double ys[] = {3.4, 5.1, 60.3, 113.8, 115.6};
    const double x = xs[rng() % 5] + (rng() % 50) / 100.0, y = ys[rng() % 5] + (rng() % 50) / 100.0;
    img.spot(x, y, 90 + rng() % 160, 0.7 + (rng() % 6) / 10.0);
    StaticDetectorParams peak_only;
    peak_only.sub_pixel = false;
    StaticDetector by_peak(peak_only, img.width, img.height), by_centroid({}, img.width, img.height);
    DetectedFrame peaks, centroids;
    by_peak.detect(img.view(), peaks);
    by_centroid.detect(img.view(), centroids);
    ASSERT_EQ(peaks.count, centroids.count);
    for (std::uint32_t i = 0; i < peaks.count; ++i) {
      const int px = int(peaks.points[i].x), py = int(peaks.points[i].y);
      auto inside = [&](int xx, int yy) { return xx >= 0 && yy >= 0 && xx < img.width && yy < img.height; };
      long ring_sum = 0, ring_n = 0;
      for (const auto& o : kRing4)
        if (inside(px + o[0], py + o[1])) {
          ring_sum += img.at(px + o[0], py + o[1]);
          ++ring_n;
        }
      long sw = 0, sx = 0, sy = 0;
      for (int yy = py - 2; yy <= py + 2; ++yy)
        for (int xx = px - 2; xx <= px + 2; ++xx) {
          if (!inside(xx, yy)) continue;
          const long w = std::max(0L, long(img.at(xx, yy)) * ring_n - ring_sum);
          sw += w;
          sx += w * xx;
          sy += w * yy;
        }
      SCOPED_TRACE("trial " + std::to_string(trial) + " peak " + std::to_string(px) + "," + std::to_string(py));
      ASSERT_GT(sw, 0);
      EXPECT_EQ(centroids.points[i].x, float(double(sx) / double(sw)));
      EXPECT_EQ(centroids.points[i].y, float(double(sy) / double(sw)));
      EXPECT_EQ(centroids.points[i].peak, peaks.points[i].peak);
      EXPECT_EQ(centroids.points[i].pixels, peaks.points[i].pixels);
    }
  }
}

TEST(StaticDetector, RingTestRejectsWideBlobsAndDimSpots) {
  Image img(200, 100, 10);
  img.spot(50, 50, 40, 1.0);   // below T = 50
  for (int y = 40; y < 60; ++y)
    for (int x = 120; x < 140; ++x) img.at(x, y) = 120;  // a flat bright patch, not a point
  StaticDetector det({}, 200, 100);
  DetectedFrame out;
  det.detect(img.view(), out);
  EXPECT_EQ(out.count, 0u);
}

TEST(StaticDetector, SunVetoesMarkersWithinRadius) {
  Image img(300, 200, 10);
  for (int y = 80; y < 120; ++y)
    for (int x = 80; x < 120; ++x) img.at(x, y) = 255;  // the sun
  img.spot(130, 100, 200, 1.0);   // 10 px from the sun's edge: vetoed
  img.spot(250, 100, 200, 1.0);   // far away: kept
  StaticDetector det({}, 300, 200);
  DetectedFrame out;
  det.detect(img.view(), out);
  ASSERT_EQ(out.count, 1u);
  EXPECT_NEAR(out.points[0].x, 250, 0.2);
  EXPECT_GE(out.vetoed, 1u);
  EXPECT_GE(out.sun_clusters, 1u);
}

// UVDAR drops every frame with more than 100 points; we keep the strongest and count.
TEST(StaticDetector, ManySpotsKeepTheStrongestAndCountTheRest) {
  Image img(752, 480, 5);
  int n = 0;
  for (int y = 20; y < 460; y += 20)
    for (int x = 20; x < 740; x += 20, ++n) img.spot(x, y, 60 + (n % 150), 0.8);
  StaticDetectorParams p;
  p.max_points = 100;
  StaticDetector det(p, 752, 480);
  DetectedFrame out;
  det.detect(img.view(), out);
  EXPECT_EQ(out.count, 100u);
  EXPECT_EQ(out.truncated, std::uint32_t(n) - 100u);
  std::uint16_t weakest_kept = 255;
  for (std::uint32_t i = 0; i < out.count; ++i) weakest_kept = std::min(weakest_kept, out.points[i].peak);
  EXPECT_GE(weakest_kept, 60 + 150 - 60) << "the kept points are the brightest ones";
}

TEST(StaticDetector, MaskIgnoresPixels) {
  Image img(100, 100, 5);
  img.spot(30, 30, 200, 1.0);
  img.spot(70, 70, 200, 1.0);
  std::vector<std::uint8_t> mask(100 * 100, 255);
  for (int y = 20; y < 40; ++y)
    for (int x = 20; x < 40; ++x) mask[std::size_t(y) * 100 + x] = 0;
  StaticDetector det({}, 100, 100, mask);
  DetectedFrame out;
  det.detect(img.view(), out);
  ASSERT_EQ(out.count, 1u);
  EXPECT_NEAR(out.points[0].x, 70, 0.2);
}

TEST(StaticDetector, ValidatesParameters) {
  StaticDetectorParams p;
  EXPECT_EQ(validate(p), "");
  p.threshold_diff = 0;  // would make the saturating SIMD test differ from the definition
  EXPECT_NE(validate(p), "");
  p = {};
  p.threshold = 255;
  EXPECT_NE(validate(p), "");
  p = {};
  p.max_points = 0;
  EXPECT_NE(validate(p), "");
}
