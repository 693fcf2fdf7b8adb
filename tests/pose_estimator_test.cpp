// The pose estimator on synthetic targets (tests/pose_synthetic.hpp): UVDAR's layout at
// known poses 5-30 m from UVDAR's fisheye, 0.2 px centroid noise, 25 % peak noise, a
// calibration off by up to 30 %, 8-bit clipping. Seeded: every run draws the same trials.
// The figures they print are the ones docs/pose.md states.
#include <gtest/gtest.h>

#include <chrono>
#include <cmath>
#include <cstdio>
#include <random>

#include "alloc_counter.hpp"
#include "fakes/scene.hpp"
#include "pipeline/pose_estimator.hpp"
#include "pipeline/target_geometry.hpp"
#include "pose_synthetic.hpp"

namespace uvdar {
namespace {

using pipeline::LedObservation;
using pipeline::PoseEstimate;
using pipeline::PoseEstimator;
using test::Noise;
using test::Truth;

struct Trials {
  std::vector<double> distance_rel, heading_err_deg, nees, log_range_err, stated_log_sigma;
  int trials = 0, estimated = 0, heading_known = 0;
};

// `trials` poses at `range`; only those with at least `min_leds` (at most `max_leds`) LEDs
// decoded are estimated.
Trials run(double range, int trials, std::uint32_t seed, int min_leds, int max_leds = 16, Noise noise = {}) {
  const auto cam = test::uvdar_fisheye();
  const auto m = test::mount();
  const auto g = pipeline::uvdar_px4_quadrotor();
  const PoseEstimator est(g, *cam, m, test::params_for(noise));
  std::mt19937 rng(seed);
  std::normal_distribution<double> gauss(0, 1);
  Trials r;
  while (r.trials < trials) {
    const Truth t = test::draw_truth(range, rng, m);
    const double scale = std::exp(noise.calibration_log_sigma * gauss(rng));
    auto obs = test::observe(g, *cam, m, t, 3, noise, rng, scale);
    if (int(obs.size()) < min_leds) continue;
    if (int(obs.size()) > max_leds) obs.resize(std::size_t(max_leds));
    ++r.trials;
    PoseEstimate e;
    if (!est.estimate(3, obs, e)) {
      if (getenv("POSE_DEBUG")) {
        std::printf("FAIL n=%zu truth %.2f %.2f %.2f hd %.1f:", obs.size(), t.position_body.x(), t.position_body.y(), t.position_body.z(), t.heading*180/M_PI);
        for (auto& o : obs) std::printf(" [%d px %.1f %.1f peak %.0f]", o.signal, o.pixel.x(), o.pixel.y(), o.peak);
        std::printf("\n");
      }
      continue;
    }
    ++r.estimated;
    const Eigen::Vector3d truth_cam = m.body_from_camera.transpose() * (t.position_body - m.camera_in_body);
    r.distance_rel.push_back(std::abs(e.position_camera.norm() - truth_cam.norm()) / truth_cam.norm());
    const Eigen::Vector3d err = e.position_camera - truth_cam;
    r.nees.push_back(err.dot(e.covariance_camera.ldlt().solve(err)));
    const Eigen::Vector3d u = truth_cam.normalized();
    r.log_range_err.push_back(std::log(e.position_camera.dot(u) / truth_cam.norm()));
    r.stated_log_sigma.push_back(std::sqrt(u.dot(e.covariance_camera * u)) / truth_cam.norm());
    if (e.heading_known) {
      ++r.heading_known;
      r.heading_err_deg.push_back(test::angle_error(e.heading_rad, t.heading) * 180 / M_PI);
    }
  }
  return r;
}

double mean(const std::vector<double>& v) {
  double s = 0;
  for (double x : v) s += x;
  return v.empty() ? NAN : s / double(v.size());
}

TEST(PoseGeometry, UvdarDefaultIsValidAndMatchesTheNotes) {
  const auto g = pipeline::uvdar_px4_quadrotor();
  EXPECT_EQ(pipeline::validate_geometry(g, 4), "");
  ASSERT_EQ(g.leds.size(), 8u);
  // Arms +x+y, +x-y, -x-y, -x+y carry local ids 2 0 3 1; arm length 0.245 m.
  const int ids[4] = {2, 0, 3, 1};
  for (int arm = 0; arm < 4; ++arm) {
    const auto& a = g.leds[std::size_t(2 * arm)];
    const auto& b = g.leds[std::size_t(2 * arm + 1)];
    EXPECT_EQ(a.local_id, ids[arm]);
    EXPECT_EQ(b.local_id, ids[arm]);
    EXPECT_NEAR(a.position.head<2>().norm(), 0.245, 1e-3);
    EXPECT_NEAR(pipeline::emission_axis(a).dot(pipeline::emission_axis(b)), 0, 1e-12) << "90 deg apart";
    // Both point outwards.
    EXPECT_GT(pipeline::emission_axis(a).dot(a.position), 0);
    EXPECT_GT(pipeline::emission_axis(b).dot(b.position), 0);
  }
}

TEST(PoseGeometry, ValidationSaysWhatIsWrong) {
  auto g = pipeline::uvdar_px4_quadrotor();
  EXPECT_NE(pipeline::validate_geometry(g, 3).find("local id 3 is outside 0..2"), std::string::npos);
  auto nan = g;
  nan.leds[1].position.y() = NAN;
  EXPECT_NE(pipeline::validate_geometry(nan, 4).find("LED 1: position is not finite"), std::string::npos);
  auto far = g;
  far.leds[3].local_id = 2;  // an LED of arm 1 claims arm 0's id: 0.35 m from it
  EXPECT_NE(pipeline::validate_geometry(far, 4).find("shares local id 2"), std::string::npos);
  EXPECT_NE(pipeline::validate_geometry(pipeline::TargetGeometry{}, 4).find("no LEDs"), std::string::npos);
  auto yaw = g;
  yaw.leds[0].yaw_rad = INFINITY;
  EXPECT_NE(pipeline::validate_geometry(yaw, 4), "");
}

TEST(PoseEstimator, DistanceErrorMeetsTheIssueTargetWithTwoOrMoreLeds) {
  const double ranges[] = {5, 10, 15, 20, 25, 30};
  for (std::size_t i = 0; i < std::size(ranges); ++i) {
    const Trials r = run(ranges[i], 300, std::uint32_t(100 + i), 2);
    const double med = test::quantile(r.distance_rel, 0.5), p95 = test::quantile(r.distance_rel, 0.95);
    std::printf("range %4.0f m: %d/%d estimated, distance error median %.2f %% p95 %.2f %%, heading known %d, "
                "heading error median %.1f deg p95 %.1f deg, NEES mean %.2f\n",
                ranges[i], r.estimated, r.trials, 100 * med, 100 * p95, r.heading_known,
                test::quantile(r.heading_err_deg, 0.5), test::quantile(r.heading_err_deg, 0.95), mean(r.nees));
    EXPECT_EQ(r.estimated, r.trials) << "two decoded LEDs always give an estimate";
    EXPECT_LE(med, ranges[i] <= 20 ? 0.05 : 0.10) << ranges[i] << " m";
  }
}

TEST(PoseEstimator, HeadingWithinTenDegreesAtTenMetres) {
  const Trials r = run(10, 300, 7, 2);
  const double med = test::quantile(r.heading_err_deg, 0.5);
  std::printf("10 m: heading known in %d of %d, error median %.2f deg p95 %.2f deg\n", r.heading_known, r.trials, med,
              test::quantile(r.heading_err_deg, 0.95));
  EXPECT_LE(med, 10.0);
  EXPECT_GE(r.heading_known, r.trials / 2) << "the LEDs fix the heading in most views at 10 m";
}

TEST(PoseEstimator, CovarianceIsConsistent) {
  // NEES = e^T P^-1 e of the 3-D position error: 3 on average if P is right.
  for (const double range : {10.0, 20.0}) {
    const Trials r = run(range, 400, 11, 2);
    const double nees = mean(r.nees);
    std::printf("%.0f m: NEES mean %.2f (median %.2f) over %zu trials\n", range, nees, test::quantile(r.nees, 0.5),
                r.nees.size());
    EXPECT_GT(nees, 2.0);
    EXPECT_LT(nees, 4.5);
  }
}

TEST(PoseEstimator, OneLedGivesARangeFromBrightnessWithAWideStatedSigma) {
  // Unsaturated from about 12 m on (24000 grey levels at 1 m, 8 bits).
  for (const double range : {15.0, 25.0}) {
    const Trials r = run(range, 400, 21, 1, 1);
    ASSERT_EQ(r.estimated, r.trials);
    double ss = 0;
    for (double e : r.log_range_err) ss += e * e;
    const double measured = std::sqrt(ss / double(r.log_range_err.size()));
    const double stated = test::quantile(r.stated_log_sigma, 0.5);
    std::printf("one LED at %.0f m: distance error median %.1f %% p95 %.1f %%, rms log range error %.3f, "
                "stated relative sigma %.3f, NEES mean %.2f\n",
                range, 100 * test::quantile(r.distance_rel, 0.5), 100 * test::quantile(r.distance_rel, 0.95), measured,
                stated, mean(r.nees));
    EXPECT_LE(test::quantile(r.distance_rel, 0.5), 0.35);
    EXPECT_EQ(r.heading_known, 0) << "one LED does not fix the heading";
    EXPECT_GT(stated, 0.6 * measured);
    EXPECT_LT(stated, 1.6 * measured);
  }
}

TEST(PoseEstimator, DegenerateInputsGiveNoEstimate) {
  const auto cam = test::uvdar_fisheye();
  const auto m = test::mount();
  const Noise noise;
  const PoseEstimator est(pipeline::uvdar_px4_quadrotor(), *cam, m, test::params_for(noise));
  std::mt19937 rng(5);
  const auto obs = test::observe(pipeline::uvdar_px4_quadrotor(), *cam, m, Truth{{10, 0.5, 0}, M_PI}, 1, noise, rng);
  ASSERT_GE(obs.size(), 2u);
  PoseEstimate e;
  EXPECT_TRUE(est.estimate(1, obs, e));
  EXPECT_FALSE(est.estimate(1, {}, e)) << "no LEDs";
  EXPECT_FALSE(est.estimate(0, obs, e)) << "LEDs of another target";
  EXPECT_EQ(e.ignored, int(obs.size()));
  EXPECT_FALSE(est.estimate(-1, obs, e));
  auto bad = obs;
  for (auto& o : bad) o.bearing.x() = NAN;
  EXPECT_FALSE(est.estimate(1, bad, e)) << "NaN bearings";
  bad = obs;
  for (auto& o : bad) o.pixel.y() = INFINITY;
  EXPECT_FALSE(est.estimate(1, bad, e)) << "infinite pixels";
  bad = obs;
  for (auto& o : bad) o.bearing.setZero();
  EXPECT_FALSE(est.estimate(1, bad, e)) << "zero bearings";
  // One NaN LED among good ones is left out, the rest still estimate.
  bad = obs;
  bad[0].bearing.y() = NAN;
  bad[1].peak = NAN;
  if (bad.size() >= 3) {
    EXPECT_TRUE(est.estimate(1, bad, e));
    EXPECT_EQ(e.ignored, 1);
    EXPECT_TRUE(e.position_camera.allFinite() && e.covariance_camera.allFinite());
  }
  // A geometry with local ids 0 and 1 only: LEDs 2 and 3 are not in the layout.
  auto two = pipeline::uvdar_px4_quadrotor();
  std::erase_if(two.leds, [](const pipeline::LedSpec& l) { return l.local_id < 2; });
  for (auto& l : two.leds) l.local_id -= 2;  // now 0, 1
  const PoseEstimator est2(two, *cam, m, test::params_for(noise));
  std::vector<LedObservation> unknown;
  for (const auto& o : obs)
    if (o.signal % 4 >= 2) unknown.push_back(o);
  for (auto& o : unknown) o.signal = 4 + 2 + (o.signal % 2);  // ids 2, 3 of target 1
  EXPECT_FALSE(est2.estimate(1, unknown, e)) << "ids not in the layout";
  // An invalid geometry never estimates, and says why.
  auto broken = pipeline::uvdar_px4_quadrotor();
  broken.leds[0].position.x() = NAN;
  const PoseEstimator est3(broken, *cam, m, test::params_for(noise));
  EXPECT_NE(est3.error(), "");
  EXPECT_FALSE(est3.estimate(1, obs, e));
  // Uncalibrated brightness: one LED gives nothing; two still do.
  auto p = test::params_for(noise);
  p.intensity_at_1m = 0;
  const PoseEstimator est4(pipeline::uvdar_px4_quadrotor(), *cam, m, p);
  EXPECT_FALSE(est4.estimate(1, std::span(obs).first(1), e));
  EXPECT_TRUE(est4.estimate(1, obs, e));
  EXPECT_TRUE(e.position_camera.allFinite());
  // Two points of one LED (both at one pixel): a single LED, never a NaN.
  auto same = obs;
  same[1] = same[0];
  same[1].peak = same[0].peak;
  same.resize(2);
  EXPECT_TRUE(est.estimate(1, same, e));
  EXPECT_EQ(e.led_count, 1);
  EXPECT_TRUE(e.position_camera.allFinite() && e.covariance_camera.allFinite());
}

TEST(PoseEstimator, EstimatesWithoutAllocating) {
  const auto cam = test::uvdar_fisheye();
  const auto m = test::mount();
  const Noise noise;
  const PoseEstimator est(pipeline::uvdar_px4_quadrotor(), *cam, m, test::params_for(noise));
  std::mt19937 rng(9);
  std::vector<std::vector<LedObservation>> sets;
  for (int i = 0; i < 50; ++i) sets.push_back(test::observe(pipeline::uvdar_px4_quadrotor(), *cam, m,
                                                            test::draw_truth(5 + i % 25, rng, m), 0, noise, rng));
  static test::alloc::ThreadCount before[256], after[256];
  const auto main_count = [](test::alloc::ThreadCount* v, std::size_t n) {
    for (std::size_t i = 0; i < std::min<std::size_t>(n, 256); ++i)
      if (v[i].main) return v[i].allocations;
    return std::uint64_t(0);
  };
  PoseEstimate e;
  int estimated = 0;
  const std::size_t nb = uvdar_alloc_counter_snapshot(before, 256);
  const auto t0 = std::chrono::steady_clock::now();
  for (const auto& s : sets) estimated += est.estimate(0, s, e) ? 1 : 0;
  const auto t1 = std::chrono::steady_clock::now();
  const std::size_t na = uvdar_alloc_counter_snapshot(after, 256);
  std::printf("%.0f us per estimate (%zu targets, 5-29 m)\n",
              std::chrono::duration<double, std::micro>(t1 - t0).count() / double(sets.size()), sets.size());
  EXPECT_GT(estimated, 40);
  EXPECT_EQ(main_count(after, na), main_count(before, nb)) << "estimate() allocated";
}

}  // namespace
}  // namespace uvdar

// The fake camera's scene truth (fakes/scene.hpp: arm signals, heading 0 = nose towards the
// camera, photometry peak_at_1m * facing / d^2) through the estimator: the conventions the
// bench will score against agree. The fake's arms (+x+y, +x-y, -x-y, -x+y) carry UVDAR's
// local ids 2 0 3 1 here; its camera is the daemon's default forward mount, so its heading h
// is h + 180 deg relative to the observer's nose.
namespace uvdar {
namespace {

TEST(PoseEstimator, AgreesWithTheFakeCamerasSceneTruth) {
  const auto cam = test::uvdar_fisheye();
  test::Noise noise;
  auto params = test::params_for(noise);
  const auto m = test::mount(0, {0, 0, 0});
  const PoseEstimator est(pipeline::uvdar_px4_quadrotor(), *cam, m, params);
  std::mt19937 rng(8);
  std::normal_distribution<double> gauss(0, 1);
  for (const double heading_deg : {0.0, 30.0, -70.0, 150.0}) {
    fakes::Scene scene;
    fakes::Transmitter tx;
    tx.path = {fakes::Pose{0, {1.5, 0.4, 12}, heading_deg}};
    tx.arm_signals = {4 + 2, 4 + 0, 4 + 3, 4 + 1};  // target 1
    scene.transmitters = {tx};
    const fakes::SceneModel model(scene, pipeline::CodeBook::builtin_l12(), cam);
    std::vector<fakes::LedTruth> leds;
    model.leds(1, leds);
    std::vector<LedObservation> obs;
    for (const auto& l : leds) {
      if (!l.visible()) continue;
      LedObservation o;
      o.signal = l.signal;
      o.pixel = l.pixel + noise.pixel_sigma * Eigen::Vector2d(gauss(rng), gauss(rng));
      o.bearing = cam->pixel_to_ray(o.pixel.x(), o.pixel.y());
      o.peak = std::min(255.0, l.peak);
      obs.push_back(o);
    }
    ASSERT_GE(obs.size(), 2u) << heading_deg;
    PoseEstimate e;
    ASSERT_TRUE(est.estimate(1, obs, e)) << heading_deg;
    const Eigen::Vector3d truth(1.5, 0.4, 12);
    EXPECT_LT((e.position_camera - truth).norm() / truth.norm(), 0.05) << heading_deg;
    if (e.heading_known) {
      EXPECT_LT(test::angle_error(e.heading_rad, (heading_deg + 180) * M_PI / 180) * 180 / M_PI, 10) << heading_deg;
    }
    std::printf("fake scene, heading %.0f deg: %zu LEDs, distance error %.2f %%, heading %s %.1f deg\n", heading_deg,
                obs.size(), 100 * std::abs(e.position_camera.norm() - truth.norm()) / truth.norm(),
                e.heading_known ? "known" : "unknown", e.heading_rad * 180 / M_PI);
  }
}

}  // namespace
}  // namespace uvdar
