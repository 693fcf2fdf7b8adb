// The per-target constant-velocity filter fed by the pose estimator on synthetic targets
// (tests/pose_synthetic.hpp), frame by frame: it converges on a moving target, fuses two
// cameras, refuses outliers, and forgets a target it no longer sees.
#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <random>

#include "alloc_counter.hpp"
#include "pipeline/pose_estimator.hpp"
#include "pipeline/target_filter.hpp"
#include "pose_synthetic.hpp"

namespace uvdar {
namespace {

using pipeline::PoseEstimate;
using pipeline::PoseEstimator;
using pipeline::TargetFilter;
using pipeline::TargetState;

TEST(PoseFilter, ConvergesOnAMovingTarget) {
  const auto cam = test::uvdar_fisheye();
  const auto m = test::mount();
  const auto g = pipeline::uvdar_px4_quadrotor();
  const test::Noise noise;
  const PoseEstimator est(g, *cam, m, test::params_for(noise));
  TargetFilter filter;
  std::mt19937 rng(3);
  // 3 m/s sideways and closing at 60 Hz, 30 deg heading.
  const Eigen::Vector3d start(18, -4, 0.5), velocity(-0.03, 0.04, 0);
  double raw2 = 0, filt2 = 0, vel_err = 0, heading_err = 0, nees = 0;
  int n = 0, used = 0;
  for (std::uint64_t seq = 1; seq <= 300; ++seq) {
    const test::Truth t{start + double(seq) * velocity, 0.5};
    PoseEstimate e;
    if (!est.estimate(2, test::observe(g, *cam, m, t, 2, noise, rng), e)) continue;
    used += filter.update(seq, e) ? 1 : 0;
    TargetState s;
    ASSERT_TRUE(filter.state(seq, s));
    if (seq > 150) {
      raw2 += (e.position_body - t.position_body).squaredNorm();
      const Eigen::Vector3d err = s.position - t.position_body;
      filt2 += err.squaredNorm();
      nees += err.dot(s.position_covariance.ldlt().solve(err));
      vel_err += (s.velocity - velocity).norm();
      heading_err += test::angle_error(s.heading_rad, t.heading);
      ++n;
    }
  }
  ASSERT_GT(n, 140);
  const double raw = std::sqrt(raw2 / n), filt = std::sqrt(filt2 / n);
  std::printf("moving target 18 -> 12 m: rms error per frame %.3f m, filtered %.3f m, velocity error %.4f m/frame, "
              "heading error %.2f deg, filter NEES mean %.2f, %d of 300 measurements used\n",
              raw, filt, vel_err / n, heading_err / n * 180 / M_PI, nees / n, used);
  EXPECT_LT(filt, 0.5 * raw) << "the filter averages the per-frame noise";
  EXPECT_LT(vel_err / n, 0.01) << "velocity within 0.6 m/s";
  EXPECT_LT(heading_err / n * 180 / M_PI, 5.0);
  EXPECT_GT(nees / n, 0.5);
  EXPECT_LT(nees / n, 8.0);
  EXPECT_GT(used, 280) << "few measurements refused by the gate";
}

TEST(PoseFilter, FusesTwoCameras) {
  // A forward camera and one yawed 90 deg to the left; the target 45 deg to the left, 12 m
  // away, seen by both from directions 90 deg apart: each camera is sure of its bearing and
  // unsure of its range, so together they fix the position better than either alone.
  const auto cam = test::uvdar_fisheye();
  const auto front = test::mount(0, {0.05, 0, 0}), left = test::mount(90, {0, 0.05, 0});
  const auto g = pipeline::uvdar_px4_quadrotor();
  const test::Noise noise;
  const PoseEstimator est_front(g, *cam, front, test::params_for(noise)), est_left(g, *cam, left, test::params_for(noise));
  TargetFilter fused, only_front, only_left;
  std::mt19937 rng(4);
  const test::Truth t{{8.5, 8.5, 0.3}, 2.4};
  int both = 0;
  double e_fused = 0, e_front = 0, e_left = 0;
  for (std::uint64_t seq = 1; seq <= 200; ++seq) {
    PoseEstimate a, b;
    const bool ha = est_front.estimate(0, test::observe(g, *cam, front, t, 0, noise, rng), a);
    const bool hb = est_left.estimate(0, test::observe(g, *cam, left, t, 0, noise, rng), b);
    ASSERT_TRUE(ha && hb) << "both cameras see the target";
    ++both;
    fused.update(seq, a);
    fused.update(seq, b);
    only_front.update(seq, a);
    only_left.update(seq, b);
  }
  TargetState f, a, b;
  ASSERT_TRUE(fused.state(200, f));
  ASSERT_TRUE(only_front.state(200, a));
  ASSERT_TRUE(only_left.state(200, b));
  e_fused = (f.position - t.position_body).norm();
  e_front = (a.position - t.position_body).norm();
  e_left = (b.position - t.position_body).norm();
  const double v_fused = f.position_covariance.determinant(), v_front = a.position_covariance.determinant(),
               v_left = b.position_covariance.determinant();
  std::printf("two cameras: error fused %.3f m, front only %.3f m, left only %.3f m; sqrt trace of covariance %.3f, "
              "%.3f, %.3f m\n",
              e_fused, e_front, e_left, std::sqrt(f.position_covariance.trace()),
              std::sqrt(a.position_covariance.trace()), std::sqrt(b.position_covariance.trace()));
  EXPECT_LT(v_fused, 0.5 * std::min(v_front, v_left)) << "fusion shrinks the uncertainty";
  EXPECT_LT(f.position_covariance.trace(), std::min(a.position_covariance.trace(), b.position_covariance.trace()));
  EXPECT_LT(e_fused, 3 * std::sqrt(f.position_covariance.trace())) << "and the fused estimate is where it says";
  EXPECT_EQ(both, 200);
}

PoseEstimate measurement(const Eigen::Vector3d& p, double sigma) {
  PoseEstimate e;
  e.target = 1;
  e.position_body = p;
  e.covariance_body = Eigen::Matrix3d::Identity() * sigma * sigma;
  e.heading_known = true;
  e.heading_rad = 3.1;
  e.heading_sigma_rad = 0.05;
  return e;
}

TEST(PoseFilter, RefusesOutliersThenRestartsWhereTheTargetIs) {
  TargetFilter f;
  std::uint64_t seq = 1;
  for (; seq <= 50; ++seq) ASSERT_TRUE(f.update(seq, measurement({10, 0, 0}, 0.2)));
  EXPECT_FALSE(f.update(seq++, measurement({15, 0, 0}, 0.2))) << "5 m off: outside the gate";
  TargetState s;
  ASSERT_TRUE(f.state(seq, s));
  EXPECT_NEAR(s.position.x(), 10, 0.1) << "the outlier did not move the estimate";
  for (int i = 0; i < 4; ++i) f.update(seq++, measurement({15, 0, 0}, 0.2));
  EXPECT_TRUE(f.update(seq, measurement({15, 0, 0}, 0.2))) << "after 5 refusals the filter restarts";
  ASSERT_TRUE(f.state(seq, s));
  EXPECT_NEAR(s.position.x(), 15, 0.01);
  // The heading wraps across +-pi.
  auto m = measurement({15, 0, 0}, 0.2);
  m.heading_rad = -3.1;
  EXPECT_TRUE(f.update(++seq, m));
  ASSERT_TRUE(f.state(seq, s));
  EXPECT_GT(std::abs(s.heading_rad), 3.0) << "3.1 and -3.1 rad are 0.08 rad apart";
}

// After the target jumps, wide one-LED estimates in between the sharp two-LED ones pass the
// gate; they must not keep the filter on its old state (bench, range-1000us variant 2: 33.7 %
// distance error for a whole 5 m step).
TEST(PoseFilter, WideEstimatesBetweenRefusalsDoNotHoldAStaleState) {
  TargetFilter f;
  std::uint64_t seq = 1;
  for (; seq <= 50; ++seq) ASSERT_TRUE(f.update(seq, measurement({15, 0, 0}, 0.2)));
  bool restarted = false;
  for (int i = 0; i < 40 && !restarted; ++i, ++seq) {
    if (i % 2) f.update(seq, measurement({20, 0, 0}, 8.0));  // one LED: range from brightness
    else f.update(seq, measurement({20, 0, 0}, 0.2));
    TargetState s;
    restarted = f.state(seq, s) && std::abs(s.position.x() - 20) < 0.5;
  }
  EXPECT_TRUE(restarted) << "still at the old place after 40 frames";
  EXPECT_LT(seq, 50u + 12u) << "5 sharp refusals, interleaved with wide estimates, restart it";
}

TEST(PoseFilter, ForgetsATargetItNoLongerSeesAndRefusesNaN) {
  pipeline::TargetFilterParams p;
  p.max_coast_frames = 30;
  pipeline::TargetFilterBank bank(4, p);
  TargetState s;
  EXPECT_FALSE(bank.state(1, 10, s)) << "never seen";
  ASSERT_TRUE(bank.update(10, measurement({10, 1, 0}, 0.3)));
  EXPECT_TRUE(bank.state(1, 40, s));
  EXPECT_FALSE(bank.state(1, 41, s)) << "coasted more than 30 frames";
  auto bad = measurement({NAN, 0, 0}, 0.3);
  EXPECT_FALSE(bank.update(11, bad));
  bad = measurement({10, 0, 0}, 0.3);
  bad.covariance_body(1, 1) = INFINITY;
  EXPECT_FALSE(bank.update(11, bad));
  bad = measurement({10, 0, 0}, 0.3);
  bad.target = 4;
  EXPECT_FALSE(bank.update(11, bad)) << "target beyond the bank";
  bad.target = -1;
  EXPECT_FALSE(bank.update(11, bad));
  ASSERT_TRUE(bank.state(1, 12, s));
  EXPECT_TRUE(s.position.allFinite() && s.position_covariance.allFinite());
  // Updating and reading allocate nothing.
  static test::alloc::ThreadCount before[256], after[256];
  const auto main_count = [](test::alloc::ThreadCount* v, std::size_t n) {
    for (std::size_t i = 0; i < std::min<std::size_t>(n, 256); ++i)
      if (v[i].main) return v[i].allocations;
    return std::uint64_t(0);
  };
  const std::size_t nb = uvdar_alloc_counter_snapshot(before, 256);
  for (std::uint64_t seq = 12; seq < 200; ++seq) {
    bank.update(seq, measurement({10, 1, 0}, 0.3));
    bank.state(1, seq, s);
  }
  const std::size_t na = uvdar_alloc_counter_snapshot(after, 256);
  EXPECT_EQ(main_count(after, na), main_count(before, nb));
}

}  // namespace
}  // namespace uvdar
