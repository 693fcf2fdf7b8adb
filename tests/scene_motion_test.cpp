// The fake camera's occlusions, jumps, receiver yaw and approach/retreat (issue 9, item 4).
#include <gtest/gtest.h>

#include <cmath>

#include "fakes/frame_renderer.hpp"
#include "fakes/scenario.hpp"

using namespace uvdar;
using namespace uvdar::fakes;

namespace {
std::shared_ptr<const pipeline::CameraModel> lens() {
  return pipeline::make_ocam(pipeline::OcamCalibration::parse(pipeline::builtin_uvdar_fisheye_calibration(), "b").calib);
}
Scene facing_transmitter(double distance) {
  Scene s;
  Transmitter tx;
  tx.path = {Pose{0, {0, 0, distance}, 0}};
  tx.arm_signals = {4, -1, -1, -1};  // code 4: 0,1,1,1,...: lit at seq 1-3
  s.transmitters = {tx};
  // No noise and no background: a frame without an LED is all zero.
  s.background.level = 0;
  s.sensor.read_noise = s.sensor.shot_gain = s.sensor.row_noise = s.sensor.fixed_pattern = 0;
  return s;
}
int frame_max(const std::vector<std::uint8_t>& f) { return *std::max_element(f.begin(), f.end()); }
}  // namespace

TEST(SceneOcclusion, HiddenTransmitterRendersNothingIsOutOfViewAndReappearsShifted) {
  Scene s = facing_transmitter(5);
  // Hidden from 1/60 s (seq 1) until 3/60 s; then 1 m to the right.
  s.transmitters[0].occlusions = {Occlusion{1.0 / 60 - 1e-6, 3.0 / 60 - 1e-6, {1, 0, 0}}};
  auto model = std::make_shared<SceneModel>(s, pipeline::CodeBook::builtin_l12(), lens());
  FrameRenderer r(model);
  std::vector<std::uint8_t> f(std::size_t(r.width()) * r.height());
  std::vector<LedTruth> t;
  for (std::uint64_t seq : {1u, 2u}) {
    r.render(seq, f.data(), t);
    ASSERT_EQ(t.size(), 1u);
    EXPECT_TRUE(t[0].occluded);
    EXPECT_FALSE(t[0].visible()) << "seq " << seq;
    EXPECT_EQ(frame_max(f), 0) << "an occluded LED renders nothing, seq " << seq;
  }
  std::vector<LedTruth> before;
  model->leds(0, before);
  r.render(3, f.data(), t);  // lit, back in view
  EXPECT_FALSE(t[0].occluded);
  EXPECT_TRUE(t[0].visible());
  EXPECT_GT(frame_max(f), 100);
  EXPECT_NEAR(t[0].position.x() - before[0].position.x(), 1.0, 1e-9) << "reappears where the shift puts it";
  EXPECT_GT(t[0].pixel.x() - before[0].pixel.x(), 20);
}

TEST(SceneOcclusion, ScenarioKeysWithLineNumbers) {
  const ScenarioResult ok = parse_scenario(
      "[[transmitter]]\noccluded = [[1, 1.5], [3, 3]]\nreappear_shift_m = [[0, 1, 0], [0, -1, 0]]\n"
      "range_rate_m_s = 5\nrange_limits_m = [5, 25]\n",
      "o.toml");
  ASSERT_TRUE(ok.ok()) << ok.errors.front();
  const Transmitter& tx = ok.scenario.transmitters[0].tx;
  ASSERT_EQ(tx.occlusions.size(), 2u);
  EXPECT_EQ(tx.occlusions[1].from_s, 3);
  EXPECT_EQ(tx.occlusions[1].shift_m.y(), -1);
  EXPECT_EQ(tx.range_far_m, 25);
  const ScenarioResult bad = parse_scenario("[[transmitter]]\nsignals = [0, 1, -1, -1]\noccluded = [[2, 1]]\n", "b.toml");
  ASSERT_FALSE(bad.ok());
  EXPECT_NE(bad.errors.front().find("b.toml:3"), std::string::npos) << bad.errors.front();
  const ScenarioResult nan = parse_scenario("[[transmitter]]\noccluded = [[1, nan]]\n", "n.toml");
  ASSERT_FALSE(nan.ok());
  EXPECT_NE(nan.errors.front().find("n.toml:2"), std::string::npos) << nan.errors.front();
  const ScenarioResult count = parse_scenario("[[transmitter]]\noccluded = [[1, 2]]\nreappear_shift_m = [[0, 1, 0], [0, 1, 0]]\n", "c.toml");
  EXPECT_FALSE(count.ok());
  const ScenarioResult limits = parse_scenario("[[transmitter]]\nrange_rate_m_s = 5\n", "r.toml");
  ASSERT_FALSE(limits.ok());
  EXPECT_NE(limits.errors.front().find("r.toml:2"), std::string::npos) << limits.errors.front();
}

// 90 deg/s: the bearing turns at exactly that rate, and near the image centre the default
// fisheye moves the spot at about 400 px/s.
TEST(SceneYaw, ReceiverYawTurnsTheBearingAtItsRateAndSweepsTheImage) {
  Scene s = facing_transmitter(10);
  s.receiver_yaw_rate_deg_s = 90;
  SceneModel m(s, pipeline::CodeBook::builtin_l12(), lens());
  std::vector<LedTruth> a, b;
  m.leds(0, a);
  m.leds(6, b);  // 0.1 s later
  const auto azimuth = [](const LedTruth& l) { return std::atan2(l.bearing.x(), l.bearing.z()) * 180 / M_PI; };
  EXPECT_NEAR(azimuth(a[0]) - azimuth(b[0]), 9.0, 1e-6) << "the camera turned right: the LED moved left by 9 deg";
  EXPECT_NEAR(b[0].distance, a[0].distance, 1e-9);
  EXPECT_NEAR(b[0].facing, a[0].facing, 1e-9) << "only the camera turned: the LED still faces it";
  const double px_per_s = (a[0].pixel.x() - b[0].pixel.x()) / 0.1;
  EXPECT_GT(px_per_s, 350);
  EXPECT_LT(px_per_s, 450);
  std::printf("[ yaw 90 deg/s ] %.0f px/s at the image centre (%.1f px a frame at 60 fps)\n", px_per_s, px_per_s / 60);
  // After 2 s the target is behind the camera: the lens polynomial maps such rays into the
  // image too, but they are not seen.
  std::vector<LedTruth> behind;
  for (std::uint64_t seq = 100; seq <= 140; seq += 4) {
    m.leds(seq, behind);
    EXPECT_FALSE(behind[0].in_image) << "seq " << seq << " at " << behind[0].pixel.transpose();
  }
}

TEST(SceneRange, ApproachAndRetreatBounceBetweenTheLimits) {
  Scene s = facing_transmitter(5);
  s.transmitters[0].path = {Pose{0, {1, 0, 5}, 0}};
  s.transmitters[0].range_rate_m_s = 5;
  s.transmitters[0].range_near_m = 5;
  s.transmitters[0].range_far_m = 25;
  SceneModel m(s, pipeline::CodeBook::builtin_l12(), lens());
  const double d0 = std::hypot(1.0, 5.0);
  const auto dist = [&](double t) { return m.pose(m.scene().transmitters[0], t).position.norm(); };
  EXPECT_NEAR(dist(0), d0, 1e-9);
  EXPECT_NEAR(dist(1), d0 + 5, 1e-9);
  EXPECT_NEAR(dist(4), 25 - (d0 + 20 - 25), 1e-9) << "bounced at 25 m";
  EXPECT_NEAR(dist(8), d0, 1e-9) << "one period: 2 x 20 m at 5 m/s";
  const Eigen::Vector3d p = m.pose(m.scene().transmitters[0], 2).position;
  EXPECT_NEAR(p.x() / p.z(), 1.0 / 5.0, 1e-9) << "along its line of sight";
}
