#include <gtest/gtest.h>

#include <cmath>
#include <filesystem>
#include <set>

#include "alloc_counter.hpp"

#include "fakes/frame_renderer.hpp"
#include "fakes/led_snr.hpp"
#include "fakes/scenario.hpp"
#include "fakes/variant.hpp"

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

// --- Variants (fakes/variant.hpp): the families uvdar-bench --variants draws ---

namespace {
std::uint64_t main_thread_allocations() {
  for (const auto& t : test::alloc::snapshot())
    if (t.main) return t.allocations;
  return 0;
}

// A scene with one LED near the frame centre (facing the camera) and no noise at all, so a
// 3x3 window measures the PSF alone.
Scene quiet_centre_scene() { return one_transmitter(8); }  // code 4 = 0,1,1,1,...: lit in frame 1
void silence(Sensor& se) {
  se.read_noise = se.shot_gain = se.row_noise = se.column_noise = se.fixed_pattern = se.hot_pixel_fraction = 0;
}
// Sum above the background of the 3x3 window at the truth pixel of the first LED.
double window_at_led(const Scene& s, std::uint64_t seq) {
  auto model = std::make_shared<SceneModel>(s, pipeline::CodeBook::builtin_l12(), lens());
  FrameRenderer r(model);
  std::vector<std::uint8_t> f(752 * 480);
  std::vector<LedTruth> t;
  r.render(seq, f.data(), t);
  EXPECT_DOUBLE_EQ(t.at(0).on_fraction, 1.0);
  const int cx = int(std::lround(t[0].pixel.x())), cy = int(std::lround(t[0].pixel.y()));
  double sum = 0, bg = 0;
  for (int y = -1; y <= 1; ++y)
    for (int x = -1; x <= 1; ++x) {
      sum += f[std::size_t(cy + y) * 752 + std::size_t(cx + x)];
      bg += f[std::size_t(cy + y + 40) * 752 + std::size_t(cx + x)];
    }
  return sum - bg;
}
}  // namespace

TEST(SceneVariant, SeedZeroIsTheNominalSceneAndEverySeedIsRepeatable) {
  Scene nominal = one_transmitter(10);
  Scene v0 = nominal;
  apply_variant(v0, 0);
  auto frame = [](const Scene& s, std::uint64_t seq) {
    FrameRenderer r(std::make_shared<SceneModel>(s, pipeline::CodeBook::builtin_l12(), lens()));
    std::vector<std::uint8_t> f(752 * 480);
    std::vector<LedTruth> t;
    r.render(seq, f.data(), t);
    return f;
  };
  EXPECT_EQ(frame(v0, 3), frame(nominal, 3)) << "variant 0 renders the nominal frame";
  for (std::uint64_t seed : {1, 1000003}) {
    Scene a = nominal, b = nominal;
    const auto da = apply_variant(a, seed), db = apply_variant(b, seed);
    EXPECT_EQ(da, db);
    EXPECT_EQ(frame(a, 3), frame(b, 3)) << "seed " << seed << " is deterministic";
    EXPECT_NE(frame(a, 3), frame(nominal, 3)) << "seed " << seed << " changes the frame";
  }
}

TEST(SceneVariant, EveryFamilyIsDrawnAcrossSeeds) {
  std::set<PsfKind> psfs;
  std::set<std::string> noise, backgrounds, clocks;
  auto kind = [](const std::string& line) { return line.substr(0, line.find_first_of(" ,", line.find(": ") + 2)); };
  for (std::uint64_t seed = 1; seed <= 64; ++seed) {
    Scene s = one_transmitter(10);
    const auto lines = apply_variant(s, seed, {250, 2000, 12});
    ASSERT_EQ(lines.size(), 6u);
    psfs.insert(s.sensor.psf);
    EXPECT_GE(s.sensor.read_noise, 1.0);
    EXPECT_LE(s.sensor.read_noise, 6.0);
    EXPECT_GE(s.timing.exposure_us, 250);
    EXPECT_LE(s.timing.exposure_us, 2000);
    noise.insert(lines[1].substr(lines[1].find(", ") + 2, 6));
    backgrounds.insert(kind(lines[2]));
    clocks.insert(kind(lines[4]));
  }
  EXPECT_EQ(psfs.size(), 4u);
  EXPECT_EQ(backgrounds.size(), 4u);
  EXPECT_EQ(clocks.size(), 4u);
  EXPECT_EQ(noise.size(), 4u);
  // A scenario whose exposure is the experiment keeps it.
  Scene fixed = one_transmitter(10, 500);
  apply_variant(fixed, 7);
  EXPECT_EQ(fixed.timing.exposure_us, 500);
}

// Every PSF family keeps the light in the 3x3 window at an LED (what the thesis' tables
// measured), so a distance means the same brightness in every variant.
TEST(SceneVariant, EveryPsfKeepsTheThesisCalibrationOfTheWindowAtAnLed) {
  Scene nominal = quiet_centre_scene();
  silence(nominal.sensor);
  const double reference = window_at_led(nominal, 1);
  ASSERT_GT(reference, 200);
  std::set<PsfKind> seen;
  for (std::uint64_t seed = 1; seen.size() < 4 && seed < 200; ++seed) {
    Scene s = quiet_centre_scene();
    apply_variant(s, seed);
    if (!seen.insert(s.sensor.psf).second) continue;
    silence(s.sensor);
    s.background = nominal.background;  // the PSF alone
    s.transmitters[0].arm_half_span_m = nominal.transmitters[0].arm_half_span_m;
    s.transmitters[0].emission_exponent = 1;
    s.transmitters[0].clock_ppm = 0;
    s.transmitters[0].clock_wander_ppm = 0;
    s.transmitters[0].clock_phase_bits = 0;
    s.timing = nominal.timing;
    EXPECT_NEAR(window_at_led(s, 1) / reference, 1.0, 0.2) << "seed " << seed << " psf " << int(s.sensor.psf);
    // Without the gain the disc or halo would be far off: the test sees a missing gain.
    s.sensor.psf_gain = 1;
    if (s.sensor.psf != PsfKind::kGaussian) {
      EXPECT_GT(std::abs(window_at_led(s, 1) / reference - 1.0), 0.2) << int(s.sensor.psf);
    }
  }
  EXPECT_EQ(seen.size(), 4u);
}

TEST(SceneVariant, RenderingAVariantFrameAllocatesNothing) {
  for (std::uint64_t seed = 1; seed <= 8; ++seed) {
    Scene s = one_transmitter(10);
    apply_variant(s, seed, {250, 2000, 12});
    FrameRenderer r(std::make_shared<SceneModel>(s, pipeline::CodeBook::builtin_l12(), lens()));
    std::vector<std::uint8_t> f(752 * 480);
    std::vector<LedTruth> t;
    r.render(0, f.data(), t);  // the truth vector grows once
    // Reading the counter allocates too: what two reads in a row differ by is its own cost.
    const std::uint64_t first = main_thread_allocations(), before = main_thread_allocations();
    for (std::uint64_t seq = 1; seq < 20; ++seq) r.render(seq, f.data(), t);
    EXPECT_EQ(main_thread_allocations() - before, before - first) << "seed " << seed;
  }
}

TEST(SceneVariant, WanderingClockStaysOnItsMeanRate) {
  Scene s = one_transmitter(10);
  s.transmitters[0].clock_wander_ppm = 1000;
  s.transmitters[0].clock_wander_period_s = 10;
  SceneModel m(s, pipeline::CodeBook::builtin_l12(), lens());
  // Over whole periods the wander averages out; in between the phase is ahead (sin > 0 first).
  // Seen through the LED: the code is the nominal one after a whole period.
  Scene still = one_transmitter(10);
  SceneModel n(still, pipeline::CodeBook::builtin_l12(), lens());
  std::vector<LedTruth> a, b;
  m.leds(600, a);  // t = 10 s
  n.leds(600, b);
  EXPECT_NEAR(a[0].on_fraction, b[0].on_fraction, 1e-6);
  int differ = 0;
  for (std::uint64_t seq = 100; seq < 500; ++seq) {
    m.leds(seq, a);
    n.leds(seq, b);
    differ += a[0].on_fraction != b[0].on_fraction;
  }
  EXPECT_GT(differ, 0) << "in between, the wander shifts the bits";
}

TEST(Scenario, ExposureVariantsAreARangeTheScenarioAllows) {
  const std::string body = "\n[[transmitter]]\ndistance_m = 4\n";
  const ScenarioResult ok = parse_scenario("exposure_variants_us = [250, 2000]" + body, "a.toml");
  ASSERT_TRUE(ok.ok()) << ok.errors[0];
  const VariantOptions v = ok.scenario.variant_options(12);
  EXPECT_EQ(v.exposure_min_us, 250);
  EXPECT_EQ(v.exposure_max_us, 2000);
  const ScenarioResult none = parse_scenario(body, "b.toml");
  EXPECT_EQ(none.scenario.variant_options(12).exposure_max_us, 0) << "by default the exposure is the experiment's";
  const ScenarioResult bad = parse_scenario("exposure_variants_us = [2000, 250]" + body, "c.toml");
  ASSERT_FALSE(bad.ok());
  EXPECT_EQ(bad.errors[0].rfind("c.toml:1:", 0), 0u) << bad.errors[0];
}

// fakes/led_snr.hpp: the integrated matched-filter SNR, sqrt(sum s_i^2) / sigma.
TEST(LedSnr, TemplateEnergyOverSigma) {
  const std::vector<double> s{3, 4};  // sqrt(9 + 16) = 5
  EXPECT_DOUBLE_EQ(matched_filter_snr(s, 2.0), 2.5);
  EXPECT_DOUBLE_EQ(matched_filter_snr(s, 0.0), 0.0);
}

TEST(LedSnr, GaussianSpotGivesTheAnalyticValue) {
  // A Gaussian spot of peak A and sigma s, centred on a pixel: sum over the pixel grid of
  // A^2 exp(-r^2 / s^2) = A^2 pi s^2 (to 1e-4 for s >= 1 px, Poisson summation), so
  // SNR = A sqrt(pi) s / sigma, sigma^2 = read^2 + shot_gain * background + fixed_pattern^2.
  Sensor se;
  se.psf = PsfKind::kGaussian;
  se.psf_sigma_px = 1.2;
  se.bloom_fraction = 0;
  se.read_noise = 3;
  se.shot_gain = 0.25;
  se.fixed_pattern = 2;
  const double background = 28;  // sigma^2 = 9 + 7 + 4 = 20
  EXPECT_DOUBLE_EQ(white_noise_sigma(se, background), std::sqrt(20.0));
  const double a = 40, expected = a * std::sqrt(M_PI) * 1.2 / std::sqrt(20.0);
  const double snr = spot_snr(se, a, 376, 240, 752, 480, background);
  EXPECT_NEAR(snr, expected, 1e-3 * expected);
  // Linear in the template: twice the amplitude, twice the SNR; four times the noise
  // variance, half of it.
  EXPECT_NEAR(spot_snr(se, 2 * a, 376, 240, 752, 480, background), 2 * snr, 1e-9 * snr);
  se.read_noise = std::sqrt(4 * 20.0 - 7 - 4);
  EXPECT_NEAR(spot_snr(se, a, 376, 240, 752, 480, background), snr / 2, 1e-9 * snr);
}

TEST(LedSnr, CalibrationSetsTheTargetWhateverTheVariant) {
  // target_snr sets the brightness so that the LED's SNR, as rendered by that variant, is the
  // target: the nominal camera and a variant with another PSF and noise give the same.
  for (const std::uint64_t variant : {0ULL, 3ULL, 5ULL}) {
    Scene s = one_transmitter(10);
    s.transmitters[0].target_snr = 6;
    apply_variant(s, variant);
    calibrate_target_snr(s, pipeline::CodeBook::builtin_l12(), lens());
    auto model = std::make_shared<SceneModel>(s, pipeline::CodeBook::builtin_l12(), lens());
    const FrameRenderer r(model);
    std::vector<LedTruth> leds;
    model->leds(0, leds);
    ASSERT_EQ(leds.size(), 1u);
    // Not exact: the renderer stops a spot where its tail falls below 0.1 grey levels, which
    // depends on the amplitude (the nominal bloom's tail: 0.1 %).
    EXPECT_NEAR(led_snr(r, leds[0]), 6.0, 0.01) << "variant " << variant;
    EXPECT_LT(s.transmitters[0].brightness, 0.5) << "variant " << variant;  // 10 m at brightness 1 is far above 6
  }
}
