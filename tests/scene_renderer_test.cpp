#include <gtest/gtest.h>

#include <cmath>
#include <filesystem>

#include "fakes/frame_renderer.hpp"
#include "fakes/scenario.hpp"

using namespace uvdar;
using namespace uvdar::fakes;

namespace {
std::shared_ptr<const pipeline::CameraModel> lens() {
  return pipeline::make_ocam(pipeline::OcamCalibration::parse(pipeline::builtin_uvdar_fisheye_calibration(), "b").calib);
}
Scene one_transmitter(double distance, double exposure_us = 1000) {
  Scene s;
  Transmitter tx;
  tx.path = {Pose{0, {0, 0, distance}, 0}};
  tx.arm_signals = {4, -1, -1, -1};  // code 4: 0,1,1,1,...
  s.transmitters = {tx};
  s.timing.exposure_us = exposure_us;
  return s;
}
}  // namespace

// Thesis eq. 3.4: intensity ~ I_max cos(theta) / d^2, scaled by exposure.
TEST(SceneModel, InverseSquareFacingAndExposure) {
  std::vector<LedTruth> a, b, c;
  SceneModel(one_transmitter(5), pipeline::CodeBook::builtin_l12(), lens()).leds(1, a);
  SceneModel(one_transmitter(10), pipeline::CodeBook::builtin_l12(), lens()).leds(1, b);
  SceneModel(one_transmitter(10, 500), pipeline::CodeBook::builtin_l12(), lens()).leds(1, c);
  ASSERT_EQ(a.size(), 1u);
  EXPECT_NEAR((a[0].peak / a[0].facing) / (b[0].peak / b[0].facing),
              b[0].distance * b[0].distance / (a[0].distance * a[0].distance), 1e-9);
  EXPECT_NEAR(c[0].peak, b[0].peak / 2, 1e-9);
  EXPECT_NEAR(a[0].facing, 1.0, 0.01) << "front arm, nose towards the camera: one LED faces it";
  EXPECT_TRUE(a[0].visible());
}

// The exposure window is integrated against the transmitter's own bit clock.
TEST(SceneModel, ExposureStraddlingABitEdgeGivesAPartialLevel) {
  Scene s = one_transmitter(10);
  s.transmitters[0].clock_phase_bits = 1.0 - 0.03;  // the bit edge falls 0.5 ms into exposure
  SceneModel m(s, pipeline::CodeBook::builtin_l12(), lens());
  std::vector<LedTruth> t;
  m.leds(0, t);  // bit 0 (dark) then bit 1 (lit) of code 4 = 0,1,1,1,0,1,1,1,0,1,1,1
  // 0.03 bit = 0.5 ms of the 1 ms exposure is still in bit 0, the rest in bit 1.
  EXPECT_NEAR(t[0].on_fraction, 0.5, 0.01);
  EXPECT_GT(t[0].on_fraction, 0.3);
  EXPECT_LT(t[0].on_fraction, 0.7);
  m.leds(2, t);  // well inside bit 1: fully on
  EXPECT_DOUBLE_EQ(t[0].on_fraction, 1.0);
}

TEST(SceneModel, FreeRunningClockSlipsThroughTheCode) {
  Scene s = one_transmitter(10);
  s.transmitters[0].clock_ppm = 5000;  // 0.5 %: one bit every 200 frames
  SceneModel m(s, pipeline::CodeBook::builtin_l12(), lens());
  std::vector<LedTruth> t;
  int partial = 0;
  for (std::uint64_t seq = 0; seq < 400; ++seq) {
    m.leds(seq, t);
    partial += t[0].on_fraction > 0 && t[0].on_fraction < 1;
  }
  EXPECT_GT(partial, 0) << "edge sampling happens";
  EXPECT_LT(partial, 40);
}

TEST(SceneModel, DeterministicTimingFaults) {
  Scene s = one_transmitter(10);
  s.timing.missed_trigger_probability = 0.02;
  SceneModel a(s, pipeline::CodeBook::builtin_l12(), lens()), b(s, pipeline::CodeBook::builtin_l12(), lens());
  int missed = 0;
  for (std::uint64_t seq = 0; seq < 10000; ++seq) {
    EXPECT_EQ(a.trigger_missed(seq), b.trigger_missed(seq));
    missed += a.trigger_missed(seq);
  }
  EXPECT_NEAR(missed, 200, 60);
}

TEST(FrameRenderer, SpotAtTheTruthPixelSaturatesUpCloseAndIsRepeatable) {
  auto model = std::make_shared<SceneModel>(one_transmitter(3), pipeline::CodeBook::builtin_l12(), lens());
  FrameRenderer r(model);
  std::vector<std::uint8_t> f1(752 * 480), f2(752 * 480);
  std::vector<LedTruth> t;
  r.render(1, f1.data(), t);
  r.render(1, f2.data(), t);
  EXPECT_EQ(f1, f2) << "deterministic";
  const int x = int(std::lround(t[0].pixel.x())), y = int(std::lround(t[0].pixel.y()));
  EXPECT_EQ(f1[std::size_t(y) * 752 + x], 255) << "a LED at 3 m saturates";
  EXPECT_LT(f1[std::size_t(y) * 752 + x + 8], 40) << "and is a point, 8 px away it is background";
  r.render(0, f1.data(), t);  // code 4 starts with 0: LED off
  EXPECT_LT(f1[std::size_t(y) * 752 + x], 40);
}

TEST(FrameRenderer, DesertBackgroundHasSunAndClutter) {
  Scene s = one_transmitter(10);
  s.background.level = 32;
  s.background.clutter_amplitude = 38;
  s.background.sun = true;
  auto model = std::make_shared<SceneModel>(s, pipeline::CodeBook::builtin_l12(), lens());
  FrameRenderer r(model);
  std::vector<std::uint8_t> f(752 * 480);
  std::vector<LedTruth> t;
  r.render(0, f.data(), t);
  EXPECT_EQ(f[std::size_t(s.background.sun_pixel.y()) * 752 + std::size_t(s.background.sun_pixel.x())], 255);
  int lo = 255, hi = 0;
  for (int y = 300; y < 480; y += 7)
    for (int x = 0; x < 752; x += 7) {
      lo = std::min<int>(lo, f[std::size_t(y) * 752 + x]);
      hi = std::max<int>(hi, f[std::size_t(y) * 752 + x]);
    }
  EXPECT_LT(lo, 45);
  EXPECT_GT(hi, 55);
}

TEST(Scenario, ParsesStepsAndTransmittersWithLineNumbers) {
  const std::string text = "title = \"t\"\nsteps_m = [5, 10]\nframes_per_step = 30\nshort_frames_per_step = 10\n"
                           "[[transmitter]]\nstepped = true\nheading_deg = 45\nsignals = [0, 1, 3, -1]\n"
                           "[[transmitter]]\ndistance_m = 4\nbrightnes = 2\n";
  const ScenarioResult r = parse_scenario(text, "/x/range.toml");
  ASSERT_TRUE(r.ok()) << r.errors[0];
  EXPECT_EQ(r.scenario.name, "range");
  ASSERT_EQ(r.warnings.size(), 1u);
  EXPECT_EQ(r.warnings[0].rfind("/x/range.toml:11: unknown key 'transmitter[1].brightnes'", 0), 0u) << r.warnings[0];
  EXPECT_EQ(r.scenario.total_frames(false), 60);
  EXPECT_EQ(r.scenario.total_frames(true), 20);
  EXPECT_EQ(r.scenario.step_of(35, false), 1);
  const Scene s = r.scenario.build(false);
  SceneModel m(s, pipeline::CodeBook::builtin_l12(), lens());
  EXPECT_NEAR(m.pose(s.transmitters[0], 0.1).position.z(), 5, 1e-9);
  EXPECT_NEAR(m.pose(s.transmitters[0], 0.6).position.z(), 10, 1e-9);
  const ScenarioResult bad = parse_scenario("[[transmitter]]\nheading_deg = \"north\"\n", "b.toml");
  EXPECT_FALSE(bad.ok());
  EXPECT_EQ(bad.errors[0].rfind("b.toml:2:", 0), 0u) << bad.errors[0];
}

TEST(Scenario, EveryShippedScenarioLoads) {
  int n = 0;
  for (const auto& e : std::filesystem::directory_iterator(std::string(UVDAR_SOURCE_DIR) + "/bench/scenarios")) {
    const ScenarioResult r = load_scenario(e.path().string());
    EXPECT_TRUE(r.ok()) << e.path() << ": " << (r.errors.empty() ? "" : r.errors[0]);
    EXPECT_TRUE(r.warnings.empty()) << e.path() << ": " << (r.warnings.empty() ? "" : r.warnings[0]);
    ++n;
  }
  EXPECT_GE(n, 7);
}
