// Bad numbers in a config never get through: NaN and infinities (TOML spells them nan,
// inf, -inf) are rejected with file:line for every numeric key, arrays have ranges, and
// the files a config names (calibration, recording, backends) are checked as start-up
// would check them.
#include <gtest/gtest.h>

#include <cctype>
#include <cstring>
#include <filesystem>
#include <optional>
#include <fstream>
#include <sstream>

#include "daemon/config.hpp"
#include "test_util.hpp"
#include "drivers/backend_registry.hpp"
#include "drivers/gpio/gpio_backend.hpp"
#include "fakes/fake_camera.hpp"
#include "pipeline/camera_model.hpp"
#include "pipeline/frame_limits.hpp"

using namespace uvdar::daemon;

namespace {

using uvdar::test::any_starts_with;
using uvdar::test::joined;
std::string read_file(const std::string& path) {
  std::ifstream in(path);
  std::stringstream ss;
  ss << in.rdbuf();
  return ss.str();
}

// A scratch directory removed at the end of the test.
struct ScratchDir {
  std::filesystem::path path;
  explicit ScratchDir(const std::string& name)
      : path(std::filesystem::temp_directory_path() / ("uvdar-nonfinite-" + std::to_string(::getpid()) + "-" + name)) {
    std::filesystem::remove_all(path);
    std::filesystem::create_directories(path);
  }
  ~ScratchDir() { std::filesystem::remove_all(path); }
  std::string file(const std::string& name, const std::string& text) const {
    const std::string p = (path / name).string();
    std::ofstream(p) << text;
    return p;
  }
};

const char* const kBadNumbers[] = {"nan", "inf", "-inf", "+nan"};

// `key = 1.0 ...` or `key = [1.0, ...`: the key, and where the (first) number starts and
// ends in the line. (Hand-written: GCC 12's <regex> trips -Wmaybe-uninitialized under ASan.)
struct NumericLine {
  std::string key;
  std::size_t begin = 0, end = 0;
};
std::optional<NumericLine> numeric_line(const std::string& l) {
  const auto is_key = [](char c) { return std::isalnum(static_cast<unsigned char>(c)) || c == '_'; };
  std::size_t i = l.find_first_not_of(" \t");
  if (i == std::string::npos || !(std::isalpha(static_cast<unsigned char>(l[i])) || l[i] == '_')) return std::nullopt;
  NumericLine n;
  while (i < l.size() && is_key(l[i])) n.key += l[i++];
  i = l.find_first_not_of(" \t", i);
  if (i == std::string::npos || l[i] != '=') return std::nullopt;
  i = l.find_first_not_of(" \t", i + 1);
  if (i != std::string::npos && l[i] == '[') i = l.find_first_not_of(" \t", i + 1);
  if (i == std::string::npos) return std::nullopt;
  n.begin = i;
  if (l[i] == '-' || l[i] == '+') ++i;
  if (i >= l.size() || !std::isdigit(static_cast<unsigned char>(l[i]))) return std::nullopt;
  while (i < l.size() && (std::isdigit(static_cast<unsigned char>(l[i])) || std::strchr("_.eE+-", l[i]))) ++i;
  n.end = i;
  return n;
}

}  // namespace

// Every numeric key the sample config lists (so, by the sample's own test, every numeric
// key the daemon reads), one at a time set to nan / inf / -inf, is an error on its line
// that names the key. An integer key says "must be an integer", a float key "not a finite
// number"; before the fix NaN passed every float range check.
TEST(ConfigNonFinite, EveryNumericKeyOfTheSampleRejectsNanAndInfinityWithItsLine) {
  const std::string path = std::string(UVDAR_SOURCE_DIR) + "/config/uvdar-rx.toml";
  const std::string text = read_file(path);
  ASSERT_FALSE(text.empty());
  std::vector<std::string> lines;
  {
    std::istringstream in(text);
    for (std::string l; std::getline(in, l);) lines.push_back(l);
  }
  int keys = 0;
  for (std::size_t i = 0; i < lines.size(); ++i) {
    const auto m = numeric_line(lines[i]);
    if (!m) continue;
    ++keys;
    const std::string key = m->key;
    for (const char* bad : kBadNumbers) {
      std::vector<std::string> copy = lines;
      copy[i] = lines[i].substr(0, m->begin) + bad + lines[i].substr(m->end);
      std::string changed;
      for (const auto& l : copy) changed += l + "\n";
      const ConfigResult r = parse_config(changed, path);
      const std::string where = path + ":" + std::to_string(i + 1) + ": '";
      bool named = false;
      for (const auto& e : r.errors)
        named |= e.rfind(where, 0) == 0 &&
                 (e.find("." + key + "'") != std::string::npos || e.find("." + key + "[") != std::string::npos);
      EXPECT_TRUE(named) << key << " = " << bad << " (line " << i + 1 << "):\n" << joined(r.errors);
    }
  }
  // The scan must have found the sample's numeric keys (69 today), or this test tests nothing.
  EXPECT_GE(keys, 60);
}

// Keys the sample lists only as comments (they apply to one backend or model), and the
// fake camera's scene keys: the same rule.
TEST(ConfigNonFinite, CommentedAndSceneKeysRejectNanToo) {
  struct Case {
    const char* table;  // the TOML after [[camera]], with BAD where the number goes
    int line;           // the line of BAD in the full text
    const char* key;
  };
  const Case cases[] = {
      {"trigger = \"hardware\"\n[camera.clock]\nbackend = \"gpio\"\nline = 3\ndebounce_us = BAD\n", 6, "clock.debounce_us"},
      {"trigger = \"output\"\n[camera.trigger_output]\nline = 3\ndelay_us = BAD\n", 5, "trigger_output.delay_us"},
      {"trigger = \"output\"\n[camera.trigger_output]\nline = 3\npulse_width_us = BAD\n", 5, "trigger_output.pulse_width_us"},
      {"trigger = \"output\"\n[camera.trigger_output]\nline = 3\nlate_tolerance_us = BAD\n", 5,
       "trigger_output.late_tolerance_us"},
      {"[camera.calibration]\nmodel = \"pinhole\"\nintrinsics = [500, BAD, 376, 240]\n", 4, "calibration.intrinsics[1]"},
      {"[camera.calibration]\nmodel = \"pinhole\"\nintrinsics = [500, 500, 376, 240]\ndistortion = [0, 0, 0, 0, BAD]\n", 5,
       "calibration.distortion[4]"},
      {"[camera.calibration]\nmodel = \"fisheye\"\nintrinsics = [500, 500, 376, 240]\ndistortion = [BAD, 0, 0, 0]\n", 5,
       "calibration.distortion[0]"},
      {"[camera.extrinsics]\nrpy_deg = [0, BAD, 0]\n", 3, "extrinsics.rpy_deg[1]"},
      {"[camera.extrinsics]\nposition_m = [0, 0, BAD]\n", 3, "extrinsics.position_m[2]"},
      {"[camera.pose]\nintensity_at_1m = BAD\n", 3, "pose.intensity_at_1m"},
      {"[pose]\n[[pose.type]]\nleds = [[0.2, 0, 0, 0, 0, 0],\n  [0.1, BAD, 0, 0, 90, 1]]\n", 5, "pose.type[0].leds[1][1]"},
      {"[pose]\n[[pose.type]]\nleds = [[0.2, 0, 0, 0, BAD, 0]]\n", 4, "pose.type[0].leds[0][4]"},
      {"[pose]\npixel_sigma = BAD\n", 3, "pose.pixel_sigma"},
      {"[camera.fake]\npeak_at_1m = BAD\n", 3, "fake.peak_at_1m"},
      {"[camera.fake.timing]\ntrigger_jitter_us = BAD\n", 3, "fake.timing.trigger_jitter_us"},
      {"[camera.fake.background]\nsun_pixel = [BAD, 70]\n", 3, "fake.background.sun_pixel[0]"},
      {"[camera.fake.sensor]\nread_noise = BAD\n", 3, "fake.sensor.read_noise"},
      {"[[camera.fake.transmitter]]\nvelocity = [0, 0, BAD]\n", 3, "velocity[2]"},
      {"[[camera.fake.transmitter]]\nsignals = [0, BAD, 2, 3]\n", 3, "signals[1]"},
      {"[[camera.fake.transmitter]]\ndistance_m = BAD\n", 3, "distance_m"},
      {"[[camera.fake.glint]]\npixel = [100, BAD]\n", 3, "pixel[1]"},
  };
  for (const Case& c : cases)
    for (const char* bad : kBadNumbers) {
      std::string text = std::string("[[camera]]\n") + c.table;
      text.replace(text.find("BAD"), 3, bad);
      const ConfigResult r = parse_config(text, "x.toml");
      const std::string where = "x.toml:" + std::to_string(c.line) + ": '";
      bool named = false;
      for (const auto& e : r.errors) named |= e.rfind(where, 0) == 0 && e.find(std::string(c.key) + "'") != std::string::npos;
      EXPECT_TRUE(named) << c.key << " = " << bad << ":\n" << text << "\n" << joined(r.errors);
    }
}

TEST(ConfigNonFinite, TheMessageSaysWhatToGive) {
  const ConfigResult r = parse_config("[tracker]\ngate_px = nan\n[[camera]]\n", "x.toml");
  EXPECT_TRUE(any_starts_with(r.errors, "x.toml:2: 'tracker.gate_px' = nan is not a finite number: give a value in [0.5, 200]"))
      << joined(r.errors);
}

TEST(ConfigNonFinite, ArraysHaveRanges) {
  ConfigResult r = parse_config("[[camera]]\n[camera.extrinsics]\nrpy_deg = [0, 0, 400]\n", "x.toml");
  EXPECT_TRUE(any_starts_with(r.errors, "x.toml:3: 'camera[0].extrinsics.rpy_deg[2]' = 400 is out of range [-360, 360]"))
      << joined(r.errors);
  r = parse_config("[[camera]]\nroi = [0, 0, -5, 10]\n", "x.toml");
  EXPECT_TRUE(any_starts_with(r.errors, "x.toml:2: 'camera[0].roi[2]' = -5 is out of range")) << joined(r.errors);
  r = parse_config("[[camera]]\nroi = [0, 0, \"wide\", 10]\n", "x.toml");
  EXPECT_TRUE(any_starts_with(r.errors, "x.toml:2: 'camera[0].roi' must contain only numbers")) << joined(r.errors);
  r = parse_config("[[camera]]\n[camera.calibration]\nmodel = \"pinhole\"\nintrinsics = [1e9, 500, 376, 240]\n", "x.toml");
  EXPECT_TRUE(any_starts_with(r.errors, "x.toml:4: 'camera[0].calibration.intrinsics[0]' = 1e+09 is out of range [-1e+06, 1e+06]"))
      << joined(r.errors);
  // A bad element is reported once: not also as "intrinsics is required".
  EXPECT_EQ(r.errors.size(), 1u) << joined(r.errors);
}

TEST(ConfigNonFinite, FrameSizesHaveALimit) {
  ConfigResult r = parse_config("[[camera]]\nroi = [0, 0, 16384, 16384]\n", "x.toml");
  EXPECT_TRUE(any_starts_with(r.errors, "x.toml:2: 'camera[0].roi' = [x, y, width, height]: frame size 16384x16384 exceeds"))
      << joined(r.errors);
  r = parse_config("[[camera]]\nroi = [0, 0, 20000, 10]\n", "x.toml");
  EXPECT_TRUE(any_starts_with(r.errors, "x.toml:2: 'camera[0].roi[2]' = 20000 is out of range")) << joined(r.errors);
  r = parse_config("[[camera]]\n[camera.calibration]\nmodel = \"pinhole\"\nwidth = 1000000\nheight = 1000000\n"
                   "intrinsics = [500, 500, 376, 240]\n",
                   "x.toml");
  EXPECT_TRUE(any_starts_with(r.errors, "x.toml:4: 'camera[0].calibration.width' = 1000000 is out of range")) << joined(r.errors);
  r = parse_config("[[camera]]\n[camera.calibration]\nmodel = \"pinhole\"\nwidth = 16000\nheight = 16000\n"
                   "intrinsics = [500, 500, 376, 240]\n",
                   "x.toml");
  EXPECT_TRUE(any_starts_with(r.errors, "x.toml:4: camera[0].calibration: frame size 16000x16000 exceeds")) << joined(r.errors);
  // The largest allowed frame is a valid config.
  r = parse_config("[[camera]]\nbackend = \"none\"\nroi = [0, 0, 8192, 8192]\n", "x.toml");
  EXPECT_TRUE(r.ok()) << joined(r.errors);
}

TEST(ConfigNonFinite, OcamCalibrationRejectsNonFiniteAndDegenerateValues) {
  const std::string good(uvdar::pipeline::builtin_uvdar_fisheye_calibration());
  ASSERT_TRUE(uvdar::pipeline::OcamCalibration::parse(good, "c.txt").ok());
  struct Case {
    std::string from, to;
    int line;
  };
  const Case cases[] = {
      {"-2.595400e+02", "nan", 2},        {"-2.595400e+02", "inf", 2},
      {"388.573293", "1e999", 4},         {"229.580000", "-inf", 6},
      {"1.000314 -0.000012 -0.000158", "1 1 1", 8},  // c - d*e = 0: no inverse for pixel_to_ray
      {"480 752", "1e300 752", 10},       {"480 752", "480 20000", 10},
      {"480 752", "480.5 752", 10},       {"5 -2.595400e+02", "1e300 -2.595400e+02", 2},
  };
  for (const Case& c : cases) {
    std::string text = good;
    ASSERT_NE(text.find(c.from), std::string::npos) << c.from;
    text.replace(text.find(c.from), c.from.size(), c.to);
    const auto r = uvdar::pipeline::OcamCalibration::parse(text, "c.txt");
    EXPECT_EQ(r.error.rfind("c.txt:" + std::to_string(c.line) + ": ", 0), 0u) << c.to << ": " << r.error;
  }
  // Through the config, with the line of calibration.file.
  ScratchDir dir("ocam");
  std::string text = good;
  text.replace(text.find("229.580000"), 10, "nan");
  const std::string calib = dir.file("calib.txt", text);
  const ConfigResult r = parse_config("[[camera]]\n[camera.calibration]\nfile = \"" + calib + "\"\n", "x.toml");
  EXPECT_TRUE(any_starts_with(r.errors, "x.toml:3: " + calib + ":6: ")) << joined(r.errors);
}

TEST(ConfigNonFinite, NamedFilesThatAreNotRegularFilesAreErrors) {
  // /dev/zero would be read for ever; a directory is not a sequence file.
  ConfigResult r = parse_config("[codes]\nfile = \"/dev/zero\"\n[[camera]]\n", "x.toml");
  EXPECT_TRUE(any_starts_with(r.errors, "x.toml:2: /dev/zero: not a regular file")) << joined(r.errors);
  r = parse_config("[[camera]]\n[camera.calibration]\nfile = \"/dev/zero\"\n", "x.toml");
  EXPECT_TRUE(any_starts_with(r.errors, "x.toml:3: /dev/zero: not a regular file")) << joined(r.errors);
  r = load_config("/dev/zero");
  EXPECT_FALSE(r.ok());
}

namespace {
uvdar::drivers::BackendRegistry daemon_registry() {
  uvdar::drivers::BackendRegistry reg;
  uvdar::drivers::register_builtin_backends(reg);
  uvdar::fakes::register_fake_backends(reg);
  uvdar::drivers::gpio::register_gpio_backend(reg);
  return reg;
}
}  // namespace

TEST(ConfigChecks, UnknownBackendsAreErrorsOnTheirLine) {
  const auto reg = daemon_registry();
  ConfigResult r = parse_config("[[camera]]\nbackend = \"fkae\"\n", "x.toml", &reg);
  EXPECT_TRUE(any_starts_with(r.errors, "x.toml:2: 'camera[0].backend' = 'fkae' is not a camera backend (known: ")) << joined(r.errors);
  r = parse_config("[[camera]]\nbackend = \"fake\"\n[camera.clock]\nbackend = \"gpoi\"\n", "x.toml", &reg);
  EXPECT_TRUE(any_starts_with(r.errors, "x.toml:4: 'camera[0].clock.backend' = 'gpoi' is not a clock backend (known: fake, gpio, none"))
      << joined(r.errors);
  // Without a registry (library use), names are not checked; with it, the known ones pass.
  EXPECT_TRUE(parse_config("[[camera]]\nbackend = \"fkae\"\n", "x.toml").ok());
  EXPECT_TRUE(parse_config("[[camera]]\nbackend = \"fake\"\n[camera.clock]\nbackend = \"fake\"\n", "x.toml", &reg).ok());
}

TEST(ConfigChecks, ReplayRecordingIsOpenedAtLoad) {
  ConfigResult r = parse_config("[[camera]]\nbackend = \"replay\"\n[camera.replay]\npath = \"/nonexistent/rec\"\n", "x.toml");
  EXPECT_TRUE(any_starts_with(r.errors, "x.toml:4: 'camera[0].replay.path': /nonexistent/rec/frames.csv: cannot open"))
      << joined(r.errors);
  r = parse_config("[[camera]]\nbackend = \"replay\"\n", "x.toml");
  EXPECT_TRUE(any_starts_with(r.errors, "x.toml:2: backend = \"replay\" needs 'camera[0].replay.path'")) << joined(r.errors);

  ScratchDir dir("replay");
  dir.file("frames.csv", "seq,t_trigger_ns,exposure_us,file\n1,1000,1000,f1.pgm\n");
  dir.file("f1.pgm", "P5\n1000000 1000000\n255\n");
  r = parse_config("[[camera]]\nbackend = \"replay\"\n[camera.replay]\npath = \"" + dir.path.string() + "\"\n", "x.toml");
  EXPECT_TRUE(any_starts_with(r.errors, "x.toml:4: 'camera[0].replay.path': " + (dir.path / "f1.pgm").string() +
                                            ": frame size 1000000x1000000 exceeds the limit"))
      << joined(r.errors);
  dir.file("f1.pgm", "P5\n4 2\n255\n12345678");
  r = parse_config("[[camera]]\nbackend = \"replay\"\n[camera.replay]\npath = \"" + dir.path.string() + "\"\n", "x.toml");
  EXPECT_TRUE(r.ok()) << joined(r.errors);
  // A broken frames.csv keeps its own line in the message.
  dir.file("frames.csv", "seq,t_trigger_ns,exposure_us,file\n1,1000,1000,f1.pgm\nx,1,1,f1.pgm\n");
  r = parse_config("[[camera]]\nbackend = \"replay\"\n[camera.replay]\npath = \"" + dir.path.string() + "\"\n", "x.toml");
  EXPECT_TRUE(any_starts_with(r.errors, "x.toml:4: 'camera[0].replay.path': " + (dir.path / "frames.csv").string() + ":3: seq"))
      << joined(r.errors);
}

TEST(ConfigChecks, RecordDirectoryMustBeCreatable) {
  ScratchDir dir("record");
  const std::string file = dir.file("plain", "x");
  ConfigResult r = parse_config("[[camera]]\nrecord = \"" + file + "/flight\"\n", "x.toml");
  EXPECT_TRUE(any_starts_with(r.errors, "x.toml:2: cannot record to '" + file + "/flight': " + file + " is not a directory"))
      << joined(r.errors);
  r = parse_config("[[camera]]\nrecord = \"" + (dir.path / "a/b/flight").string() + "\"\n", "x.toml");
  EXPECT_TRUE(r.ok()) << joined(r.errors);
}

TEST(ConfigChecks, OutputTriggerNeedsAClock) {
  const ConfigResult r = parse_config(
      "[[camera]]\ntrigger = \"output\"\n[camera.clock]\nbackend = \"none\"\n[camera.trigger_output]\nline = 3\n", "x.toml");
  EXPECT_TRUE(any_starts_with(r.errors, "x.toml:2: trigger = \"output\" times its pulses from the clock")) << joined(r.errors);
}
