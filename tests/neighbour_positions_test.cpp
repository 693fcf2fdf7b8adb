// NeighbourPositions: frame results of several cameras through one filter per target (the
// daemon's network thread). Two cameras fuse, each camera's output is in its own optical
// frame, LEDs not seen this frame do not count as measurements, and process() allocates
// nothing.
#include <gtest/gtest.h>

#include <random>

#include "alloc_counter.hpp"
#include "pipeline/neighbour_positions.hpp"
#include "pose_synthetic.hpp"

namespace uvdar {
namespace {

using pipeline::FrameResult;
using pipeline::NeighbourPosition;
using pipeline::NeighbourPositions;

// The tracker's view of what `observe` decoded: one track per LED.
void to_result(const std::vector<pipeline::LedObservation>& obs, std::uint16_t camera, std::uint64_t seq,
               FrameResult& r, bool predicted = false) {
  r.meta.camera_id = camera;
  r.meta.trigger_seq = seq;
  r.count = 0;
  for (const auto& o : obs) {
    pipeline::TrackReport& t = r.tracks[r.count++];
    t.track_id = std::uint32_t(o.signal + 1);
    t.signal = std::int16_t(o.signal);
    t.target = std::int16_t(o.signal / 4);
    t.x = float(o.pixel.x());
    t.y = float(o.pixel.y());
    t.bearing_camera = {float(o.bearing.x()), float(o.bearing.y()), float(o.bearing.z())};
    t.peak = std::uint16_t(std::min(255.0, o.peak));
    t.predicted = predicted;
  }
}

struct Rig {
  std::shared_ptr<const pipeline::CameraModel> cam = test::uvdar_fisheye();
  pipeline::CameraMount front = test::mount(0, {0.03, 0, 0.06}), left = test::mount(90, {0, 0.10, 0.06});
  test::Noise noise;
  NeighbourPositions make(bool both = true) const {
    pipeline::NeighbourPositionsConfig c;
    c.estimator = test::params_for(noise);
    c.max_targets = 4;
    std::vector<pipeline::PositionCamera> cams{{0, cam, front, noise.intensity_at_1m, 0}};
    if (both) cams.push_back({1, cam, left, noise.intensity_at_1m, 0});
    return NeighbourPositions(c, cams);
  }
};

double det_of(const Eigen::Matrix3d& m) { return m.determinant(); }

TEST(NeighbourPositions, TwoCamerasFuseIntoOneFilterAndEachReportsInItsOwnFrame) {
  const Rig s;
  test::Truth truth;
  truth.position_body = Eigen::Vector3d(12 * std::cos(M_PI / 4), 12 * std::sin(M_PI / 4), 0);  // 45 deg left
  truth.heading = 2.0;
  const auto geometry = pipeline::uvdar_px4_quadrotor();
  auto run = [&](bool both, NeighbourPosition& last_front) {
    NeighbourPositions np = s.make(both);
    EXPECT_EQ(np.error(), "");
    std::mt19937 rng(3);
    FrameResult r;
    std::array<NeighbourPosition, 8> out;
    int measured = 0;
    for (std::uint64_t seq = 1; seq <= 200; ++seq) {
      to_result(test::observe(geometry, *s.cam, s.front, truth, 1, s.noise, rng), 0, seq, r);
      const std::size_t n = np.process(r, out);
      if (n == 1) {
        EXPECT_EQ(out[0].target, 1);
        measured += out[0].measured;
        last_front = out[0];
      }
      if (both) {
        to_result(test::observe(geometry, *s.cam, s.left, truth, 1, s.noise, rng), 1, seq, r);
        if (np.process(r, out) == 1) {
          measured += out[0].measured;
          // Camera 1's output is in camera 1's optical frame.
          const Eigen::Vector3d expect =
              s.left.body_from_camera.transpose() * (out[0].position_body - s.left.camera_in_body);
          EXPECT_LT((out[0].position_camera - expect).norm(), 1e-9);
        }
      }
    }
    return measured;
  };
  NeighbourPosition fused, single;
  const int fused_measured = run(true, fused);
  const int single_measured = run(false, single);
  EXPECT_GT(fused_measured, 380) << "both cameras' estimates are used";
  EXPECT_GT(single_measured, 190);
  EXPECT_LT((fused.position_body - truth.position_body).norm(), 0.3);
  EXPECT_LT((single.position_body - truth.position_body).norm(), 0.3);
  // The front camera's view of the fused state: in its optical frame, near the truth there.
  const Eigen::Vector3d truth_front = s.front.body_from_camera.transpose() * (truth.position_body - s.front.camera_in_body);
  EXPECT_LT((fused.position_camera - truth_front).norm(), 0.3);
  EXPECT_LT(det_of(fused.covariance_body), 0.5 * det_of(single.covariance_body))
      << "the second camera's measurements shrink the covariance";
  EXPECT_TRUE(fused.heading_known);
  EXPECT_LT(test::angle_error(fused.heading_rad, truth.heading), 0.1);
  // The camera-frame covariance is the body one turned into the camera: same determinant.
  EXPECT_NEAR(det_of(fused.covariance_camera), det_of(fused.covariance_body), 1e-6 * det_of(fused.covariance_body) + 1e-15);
}

TEST(NeighbourPositions, PredictedTracksAreNotMeasurementsAndTheTargetCoastsThenGoes) {
  const Rig s;
  NeighbourPositions np = s.make(false);
  test::Truth truth;
  std::mt19937 rng(5);
  const auto geometry = pipeline::uvdar_px4_quadrotor();
  const auto obs = test::observe(geometry, *s.cam, s.front, truth, 0, s.noise, rng);
  ASSERT_GE(obs.size(), 2u);
  FrameResult r;
  std::array<NeighbourPosition, 8> out;
  to_result(obs, 0, 1, r);
  ASSERT_EQ(np.process(r, out), 1u);
  EXPECT_TRUE(out[0].measured);
  EXPECT_EQ(out[0].led_count, int(obs.size()));
  to_result(obs, 0, 2, r, /*predicted=*/true);
  ASSERT_EQ(np.process(r, out), 1u) << "a target still tracked is reported";
  EXPECT_FALSE(out[0].measured);
  EXPECT_EQ(out[0].led_count, 0);
  to_result(obs, 0, 2 + 121, r, true);  // past max_coast_frames without a measurement
  EXPECT_EQ(np.process(r, out), 0u);
  // A camera it was not given, and targets beyond max_targets, give nothing.
  to_result(obs, 7, 200, r);
  EXPECT_EQ(np.process(r, out), 0u);
  to_result(test::observe(geometry, *s.cam, s.front, truth, 9, s.noise, rng), 0, 201, r);
  EXPECT_EQ(np.process(r, out), 0u);
}

TEST(NeighbourPositions, ProcessAllocatesNothing) {
  const Rig s;
  NeighbourPositions np = s.make(true);
  std::mt19937 rng(7);
  const auto geometry = pipeline::uvdar_px4_quadrotor();
  std::vector<FrameResult> frames(40);
  for (std::size_t i = 0; i < frames.size(); ++i) {
    test::Truth truth;
    truth.position_body = {10 + 0.01 * double(i), 1, 0};
    // Two targets per frame, alternating cameras.
    auto obs = test::observe(geometry, *s.cam, s.front, truth, 0, s.noise, rng);
    truth.position_body = {14, -2, 0};
    const auto more = test::observe(geometry, *s.cam, s.front, truth, 2, s.noise, rng);
    obs.insert(obs.end(), more.begin(), more.end());
    to_result(obs, std::uint16_t(i % 2), 1 + i / 2, frames[i]);
  }
  std::array<NeighbourPosition, 8> out;
  std::size_t total = np.process(frames[0], out);  // warm-up: nothing lazily sized
  static test::alloc::ThreadCount before[256], after[256];
  const auto main_count = [](test::alloc::ThreadCount* v, std::size_t n) {
    for (std::size_t i = 0; i < std::min<std::size_t>(n, 256); ++i)
      if (v[i].main) return v[i].allocations;
    return std::uint64_t(0);
  };
  const std::size_t nb = uvdar_alloc_counter_snapshot(before, 256);
  for (std::size_t i = 1; i < frames.size(); ++i) total += np.process(frames[i], out);
  const std::size_t na = uvdar_alloc_counter_snapshot(after, 256);
  EXPECT_EQ(main_count(after, na), main_count(before, nb));
  EXPECT_GT(total, 60u) << "both targets estimated in most frames";
  EXPECT_GT(np.stats().estimates, 60u);
}

}  // namespace
}  // namespace uvdar
