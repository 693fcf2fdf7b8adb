#include <gtest/gtest.h>

#include "daemon/config.hpp"
#include "drivers/aravis/aravis_camera.hpp"
#include "drivers/gpio/gpio_clock.hpp"
#include "drivers/v4l2/v4l2_camera.hpp"

using namespace uvdar::daemon;

namespace {
bool any_starts_with(const std::vector<std::string>& v, const std::string& prefix) {
  for (const auto& s : v)
    if (s.rfind(prefix, 0) == 0) return true;
  return false;
}
std::string joined(const std::vector<std::string>& v) {
  std::string s;
  for (const auto& x : v) s += x + "\n";
  return s;
}
}  // namespace

TEST(Config, EmbeddedDefaultRunsTheFakes) {
  const ConfigResult r = load_config("");
  ASSERT_TRUE(r.ok()) << joined(r.errors);
  EXPECT_TRUE(r.warnings.empty()) << joined(r.warnings);
  ASSERT_EQ(r.config.cameras.size(), 1u);
  EXPECT_EQ(r.config.cameras[0].spec.backend, "fake");
  EXPECT_EQ(r.config.cameras[0].clock.backend, "fake");
  EXPECT_EQ(r.config.cameras[0].detector.threshold, 50);
  EXPECT_EQ(r.config.cameras[0].detector.threshold_diff, 25);
  EXPECT_EQ(r.config.codes.size(), 12);
  ASSERT_TRUE(r.config.cameras[0].model);
  EXPECT_EQ(r.config.cameras[0].model->width(), 752);
}

TEST(Config, SampleFileListsEveryKeyAndParsesCleanly) {
  const ConfigResult r = load_config(std::string(UVDAR_SOURCE_DIR) + "/config/uvdar-rx.toml");
  ASSERT_TRUE(r.ok()) << joined(r.errors);
  EXPECT_TRUE(r.warnings.empty()) << joined(r.warnings);
  const ConfigResult d = load_config("");
  // The sample's values are the defaults.
  EXPECT_EQ(r.config.network.port, d.config.network.port);
  EXPECT_EQ(r.config.tracker.max_missed, d.config.tracker.max_missed);
  EXPECT_EQ(r.config.cameras[0].detector.max_points, d.config.cameras[0].detector.max_points);
}

TEST(Config, ErrorsCarryFileAndLine) {
  const std::string text = "[network]\nport = 70000\n\n[[camera]]\nbackend = \"fake\"\n[camera.detector]\nthreshold = \"high\"\n";
  const ConfigResult r = parse_config(text, "/etc/uvdar-rx/test.toml");
  EXPECT_FALSE(r.ok());
  EXPECT_TRUE(any_starts_with(r.errors, "/etc/uvdar-rx/test.toml:2: 'network.port'")) << joined(r.errors);
  EXPECT_TRUE(any_starts_with(r.errors, "/etc/uvdar-rx/test.toml:7: 'camera[0].detector.threshold' must be an integer"))
      << joined(r.errors);
}

TEST(Config, SyntaxErrorHasItsLine) {
  const ConfigResult r = parse_config("[daemon]\nlog_level = \n", "x.toml");
  ASSERT_FALSE(r.ok());
  EXPECT_TRUE(any_starts_with(r.errors, "x.toml:2:")) << joined(r.errors);
}

TEST(Config, UnknownKeysAreWarnedWithTheirLine) {
  const ConfigResult r = parse_config("[[camera]]\nbackend = \"fake\"\nexposure = 500\n", "x.toml");
  ASSERT_TRUE(r.ok()) << joined(r.errors);
  EXPECT_TRUE(any_starts_with(r.warnings, "x.toml:3: unknown key 'camera[0].exposure'")) << joined(r.warnings);
}

TEST(Config, BadValuesAreRejectedWithAdvice) {
  ConfigResult r = parse_config("[network]\nbind = \"localhost\"\n[[camera]]\n", "x.toml");
  EXPECT_TRUE(any_starts_with(r.errors, "x.toml:2: 'network.bind' must be a numeric IPv4")) << joined(r.errors);
  r = parse_config("[network]\nstatic_destinations = [\"239.1.1.1\"]\n[[camera]]\n", "x.toml");
  EXPECT_TRUE(any_starts_with(r.errors, "x.toml:2: static destination")) << joined(r.errors);
  r = parse_config("[[camera]]\ntrigger = \"sometimes\"\n", "x.toml");
  EXPECT_TRUE(any_starts_with(r.errors, "x.toml:2:")) << joined(r.errors);
  r = parse_config("[codes]\nfile = \"/nonexistent/seq.txt\"\n[[camera]]\n", "x.toml");
  EXPECT_FALSE(r.ok());
  r = parse_config("", "empty.toml");
  EXPECT_TRUE(any_starts_with(r.errors, "empty.toml: no [[camera]]")) << joined(r.errors);
  r = parse_config("[[camera]]\nid = 1\n[[camera]]\nid = 1\n", "x.toml");
  EXPECT_FALSE(r.ok()) << "duplicate camera ids";
}

TEST(Config, CodesFileAndCalibrationFromFiles) {
  const std::string text = "[codes]\nfile = \"" + std::string(UVDAR_SOURCE_DIR) +
                           "/config/sequences_L12.txt\"\n[[camera]]\n[camera.calibration]\nmodel = \"pinhole\"\n"
                           "intrinsics = [600, 600, 376, 240]\ndistortion = [0.1, 0, 0, 0, 0]\n";
  const ConfigResult r = parse_config(text, "x.toml");
  ASSERT_TRUE(r.ok()) << joined(r.errors);
  EXPECT_EQ(r.config.codes.length(), 12);
  EXPECT_NE(r.config.cameras[0].model->describe().find("pinhole"), std::string::npos);
}

TEST(Config, ExtrinsicsMapOpticalToBody) {
  const ConfigResult r = load_config("");
  const Eigen::Vector3d forward = r.config.cameras[0].body_from_camera * Eigen::Vector3d(0, 0, 1);
  EXPECT_NEAR(forward.x(), 1.0, 1e-12);
  const Eigen::Vector3d right = r.config.cameras[0].body_from_camera * Eigen::Vector3d(1, 0, 0);
  EXPECT_NEAR(right.y(), -1.0, 1e-12);
  const ConfigResult yawed = parse_config("[[camera]]\n[camera.extrinsics]\nrpy_deg = [0, 0, 90]\n", "x.toml");
  ASSERT_TRUE(yawed.ok());
  const Eigen::Vector3d f2 = yawed.config.cameras[0].body_from_camera * Eigen::Vector3d(0, 0, 1);
  EXPECT_NEAR(f2.y(), 1.0, 1e-12) << "a camera yawed 90 deg looks to the left";
}

TEST(Config, HardwareBackendsTakeTheirTables) {
  const ConfigResult r = parse_config(R"([[camera]]
backend = "aravis"
trigger = "output"
exposure_us = 800
[camera.clock]
backend = "gpio"
rate_hz = 30
chip = "gpiochip2"
line = 17
edge = "rising"
debounce_us = 20
[camera.trigger_output]
chip = "gpiochip2"
line_name = "CAM_TRIG"
delay_us = 150
pulse_width_us = 300
[camera.aravis]
device = "MV-GX01"
packet_size = 9000
stall_timeout_ms = 1500
[[camera]]
id = 1
backend = "v4l2"
trigger = "hardware"
pixel_format = "Mono10"
[camera.clock]
backend = "gpio"
line_name = "UVDAR_CLK"
chip = ""
[camera.v4l2]
device = "/dev/video2"
trigger_control = "trigger_mode"
)", "hw.toml");
  ASSERT_TRUE(r.ok()) << joined(r.errors);
  EXPECT_TRUE(r.warnings.empty()) << joined(r.warnings);
  const CameraConfig& a = r.config.cameras[0];
  EXPECT_EQ(a.spec.settings.trigger, uvdar::drivers::TriggerMode::kOutput);
  EXPECT_EQ(a.spec.settings.trigger_rate_hz, 30);
  const auto& clk = std::any_cast<const uvdar::drivers::gpio::GpioClockOptions&>(a.clock.options);
  EXPECT_EQ(clk.line.chip, "gpiochip2");
  EXPECT_EQ(clk.line.offset, 17);
  EXPECT_EQ(clk.edges, uvdar::drivers::gpio::EdgeSelect::kRising);
  EXPECT_EQ(clk.debounce_us, 20);
  ASSERT_TRUE(a.trigger_output);
  EXPECT_EQ(a.trigger_output->line.name, "CAM_TRIG");
  EXPECT_EQ(a.trigger_output->delay_us, 150);
  const auto& arv = std::any_cast<const uvdar::drivers::aravis::AravisOptions&>(a.spec.options);
  EXPECT_EQ(arv.device, "MV-GX01");
  EXPECT_EQ(arv.packet_size, 9000);
  EXPECT_EQ(arv.stall_timeout_ms, 1500);
  const CameraConfig& v = r.config.cameras[1];
  const auto& v4 = std::any_cast<const uvdar::drivers::v4l2::V4l2Options&>(v.spec.options);
  EXPECT_EQ(v4.device, "/dev/video2");
  EXPECT_EQ(v4.trigger_control, "trigger_mode");
  EXPECT_EQ(v.spec.settings.pixel_format, "Mono10");
}

TEST(Config, HardwareMistakesNameTheFileLineAndTheFix) {
  const ConfigResult r = parse_config(R"([[camera]]
backend = "aravis"
trigger = "output"
[camera.clock]
backend = "gpio"
edge = "sideways"
)", "bad.toml");
  ASSERT_FALSE(r.ok());
  const std::string e = joined(r.errors);
  EXPECT_NE(e.find("bad.toml:3: trigger = \"output\" needs a [camera.trigger_output] table"), std::string::npos) << e;
  EXPECT_NE(e.find("bad.toml:4: [camera[0].clock] names no GPIO line"), std::string::npos) << e;
  EXPECT_NE(e.find("bad.toml:6: 'camera[0].clock.edge' must be rising, falling or both"), std::string::npos) << e;
  const ConfigResult w = parse_config("[[camera]]\nbackend = \"fake\"\n[camera.clock]\nrate_hz = 1000\n"
                                      "[camera.aravis]\npacket_size = 70000\n", "w.toml");
  EXPECT_NE(joined(w.errors).find("w.toml:6: 'camera[0].aravis.packet_size' = 70000 is out of range"), std::string::npos)
      << joined(w.errors);
}
