#include <gtest/gtest.h>

#include <random>

#include "pipeline/adaptive_detector.hpp"
#include "pipeline/static_detector.hpp"
#include "test_util.hpp"

using namespace uvdar::pipeline;
using uvdar::test::Image;

namespace {
Predictions predict_at(std::initializer_list<std::pair<float, float>> pts) {
  Predictions p;
  for (auto [x, y] : pts) p.points[p.count++] = {x, y, -1, p.count};
  return p;
}
std::array<std::uint32_t, 256> bimodal(int low, int high, std::uint32_t n_low, std::uint32_t n_high) {
  std::array<std::uint32_t, 256> h{};
  for (int d = -3; d <= 3; ++d) {
    h[std::size_t(low + d)] += n_low / 7;
    h[std::size_t(high + d)] += n_high / 7;
  }
  return h;
}
}  // namespace

TEST(AdaptiveDetector, OtsuAndKlSeparateTwoModes) {
  const auto h = bimodal(20, 200, 7000, 700);
  const int otsu = AdaptiveDetector::otsu_threshold(h), kl = AdaptiveDetector::kl_threshold(h);
  EXPECT_GE(otsu, 23);  // foreground is above the threshold: 17..23 is the low mode
  EXPECT_LT(otsu, 197);
  EXPECT_GE(kl, 23);
  EXPECT_LT(kl, 197);
  std::array<std::uint32_t, 256> empty{};
  EXPECT_EQ(AdaptiveDetector::otsu_threshold(empty), 255);
}

TEST(AdaptiveDetector, RoisAroundPredictionsMergeWhenTheyOverlap) {
  AdaptiveDetector ad(DetectorMode::kOtsu, {}, 752, 480);
  std::array<AdaptiveDetector::Roi, kMaxTracks> rois;
  EXPECT_EQ(ad.build_rois(predict_at({}), rois), 0u) << "no feedback: static alone";
  ASSERT_EQ(ad.build_rois(predict_at({{100, 100}, {120, 100}, {400, 300}}), rois), 2u);
  EXPECT_EQ(rois[0].x0, 80);
  EXPECT_EQ(rois[0].x1, 140) << "the two overlapping ROIs became one";
  ASSERT_EQ(ad.build_rois(predict_at({{5, 5}}), rois), 1u);
  EXPECT_EQ(rois[0].x0, 0) << "clipped to the image";
  Predictions many;
  for (int i = 0; i < 60; ++i) many.points[many.count++] = {float(10 * i), 50, -1, std::uint32_t(i)};
  EXPECT_EQ(ad.build_rois(many, rois), 0u) << "MAX_ROIS or more: static alone";
}

// Below the static threshold, a dim LED in a tracked ROI is found; two LEDs three pixels
// apart give two points in our mode.
TEST(AdaptiveDetector, LocalModeFindsDimAndCloseLeds) {
  std::mt19937 rng(3);
  Image img(200, 120);
  img.noise(rng, 6, 1.3);
  img.spot(60.2, 60.4, 30, 0.8);   // dim: peak ~36, static T = 50 misses it
  img.spot(140.0, 60.0, 90, 0.8);  // two LEDs 3.2 px apart
  img.spot(143.2, 60.0, 45, 0.8);
  StaticDetector det({}, 200, 120);
  DetectedFrame out;
  det.detect(img.view(), out);
  EXPECT_EQ(out.count, 1u) << "static sees the bright one only";
  AdaptiveDetector ad(DetectorMode::kLocal, {}, 200, 120);
  ad.process(img.view(), predict_at({{60, 60}, {141, 60}}), out);
  ASSERT_EQ(out.count, 3u);
  int dim = 0, pair = 0;
  for (std::uint32_t i = 0; i < out.count; ++i) {
    if (std::abs(out.points[i].x - 60.2f) < 0.5f) ++dim;
    if (std::abs(out.points[i].x - 140.0f) < 0.7f || std::abs(out.points[i].x - 143.2f) < 0.7f) ++pair;
  }
  EXPECT_EQ(dim, 1);
  EXPECT_EQ(pair, 2);
}

// Otsu on a dim ROI splits the noise into many contours: the thesis' filter then empties
// the ROI (its known weakness at long range); ours thresholds above the noise instead.
TEST(AdaptiveDetector, ThesisModeEmptiesANoisyRoiOursDoesNot) {
  std::mt19937 rng(4);
  Image img(120, 120);
  img.noise(rng, 6, 1.5);
  img.spot(60.3, 60.1, 20, 0.8);
  DetectedFrame thesis, ours;
  thesis.count = ours.count = 0;
  AdaptiveDetector(DetectorMode::kOtsu, {}, 120, 120).process(img.view(), predict_at({{60, 60}}), thesis);
  AdaptiveDetector(DetectorMode::kLocal, {}, 120, 120).process(img.view(), predict_at({{60, 60}}), ours);
  EXPECT_EQ(thesis.count, 0u);
  ASSERT_EQ(ours.count, 1u);
  EXPECT_NEAR(ours.points[0].x, 60.3, 0.5);
}

TEST(AdaptiveDetector, ModeNames) {
  DetectorMode m;
  for (const char* n : {"static", "otsu", "kl", "local"}) {
    ASSERT_TRUE(parse_detector_mode(n, m));
    EXPECT_STREQ(to_string(m), n);
  }
  EXPECT_FALSE(parse_detector_mode("adaptive", m));
}

// Three LEDs 2.1 px apart (a drone at 30 m): the probes' joint fit reads each LED's own
// light, whichever of them are lit, and pulls an offset prediction onto its LED.
TEST(AdaptiveDetector, ProbesSeparateLedsTwoPixelsApart) {
  const std::array<float, 3> xs = {100.0f, 102.1f, 104.2f};
  std::mt19937 rng(5);
  for (int pattern = 0; pattern < 8; ++pattern) {
    Image img(200, 120);
    img.noise(rng, 7, 1.3);
    for (int k = 0; k < 3; ++k)
      if (pattern & (1 << k)) img.spot(xs[std::size_t(k)], 60.0, k == 1 ? 38 : 19, 0.8);
    AdaptiveDetector ad(DetectorMode::kLocal, {}, 200, 120);
    DetectedFrame out;
    // Predictions as a tracker would have them: the middle one 0.6 px off.
    const Predictions p = predict_at({{xs[0], 60.0f}, {xs[1] + 0.6f, 60.2f}, {xs[2], 60.0f}});
    out.meta.trigger_seq = p.for_seq;
    ad.probe(img.view(), p, out);
    ASSERT_EQ(out.probe_count, 3u);
    for (int k = 0; k < 3; ++k) {
      const Probe& pr = out.probes[std::size_t(k)];
      const bool lit = pattern & (1 << k);
      if (lit) {
        EXPECT_GT(pr.amplitude, 5 * pr.noise) << "pattern " << pattern << " LED " << k;
      } else {
        EXPECT_LT(pr.amplitude, 4 * pr.noise + 3) << "pattern " << pattern << " LED " << k << ": a neighbour's light";
      }
    }
    if (pattern & 2) {
      // One Gauss-Newton step per frame: it moves the prediction (0.6 px off) towards the
      // LED; the tracker's filter repeats it every frame.
      EXPECT_LT(std::abs(out.probes[1].x - xs[1]), 0.45f) << "pattern " << pattern;
    }
  }
}

TEST(AdaptiveDetector, ProbesOnlyForThisFramesPredictionsAndOnlyInLocalMode) {
  Image img(200, 120);
  AdaptiveDetector local(DetectorMode::kLocal, {}, 200, 120), otsu(DetectorMode::kOtsu, {}, 200, 120);
  DetectedFrame out;
  Predictions p = predict_at({{50, 50}});
  p.for_seq = 7;
  out.meta.trigger_seq = 8;
  local.probe(img.view(), p, out);
  EXPECT_EQ(out.probe_count, 0u) << "stale predictions are not probed";
  out.meta.trigger_seq = 7;
  otsu.probe(img.view(), p, out);
  EXPECT_EQ(out.probe_count, 0u);
  local.probe(img.view(), p, out);
  EXPECT_EQ(out.probe_count, 1u);
}
