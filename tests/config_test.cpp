#include <gtest/gtest.h>

#include <unistd.h>

#include <filesystem>
#include <fstream>
#include <functional>
#include <iomanip>
#include <map>
#include <set>
#include <sstream>
#include <toml++/toml.h>

#include "daemon/config.hpp"
#include "test_util.hpp"
#include "drivers/aravis/aravis_camera.hpp"
#include "drivers/gpio/gpio_clock.hpp"
#include "drivers/toml_section.hpp"
#include "drivers/v4l2/v4l2_camera.hpp"
#include "fakes/fake_camera.hpp"
#include "fakes/fake_clock.hpp"

using namespace uvdar::daemon;

namespace {
using uvdar::test::any_starts_with;
using uvdar::test::joined;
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

// config/uvdar-rx.toml claims to list every key with its default. Each key it sets is
// checked against what the loader gives when the key is absent (a file with a bare
// [[camera]]): a sample value that differs from the default fails, and so does a key of
// the sample this table has no check for, or a checked key the sample does not list.
// Backend tables ([camera.aravis], [camera.v4l2], [camera.replay]) only reach the config
// for their backend, so those keys are read from the sample with `backend` set to it.
namespace {

template <typename T>
std::string show(const T& v) {
  std::ostringstream o;
  o << std::setprecision(17);
  if constexpr (requires { v.begin(); v.end(); } && !std::is_convertible_v<T, std::string>) {
    o << "[";
    for (const auto& x : v) o << show(x) << ",";
    o << "]";
  } else if constexpr (std::is_enum_v<T>) {
    o << int(v);
  } else {
    o << v;
  }
  return o.str();
}

std::string show_model(const DaemonConfig& c) {
  const auto& m = *c.cameras.at(0).model;
  std::string s = m.describe() + " " + show(m.width()) + "x" + show(m.height());
  for (const auto& [x, y] : {std::pair{100.0, 80.0}, {376.0, 240.0}, {700.0, 400.0}}) {
    const Eigen::Vector3d r = m.pixel_to_ray(x, y);
    s += " " + show(r.x()) + "," + show(r.y()) + "," + show(r.z());
  }
  return s;
}

std::string show_scene(const DaemonConfig& c) {
  const auto& opt = std::any_cast<const uvdar::fakes::FakeCameraOptions&>(c.cameras.at(0).spec.options);
  std::vector<uvdar::fakes::LedTruth> truth;
  std::string s;
  for (std::uint64_t seq : {0ull, 37ull, 600ull}) {
    opt.scene->leds(seq, truth);
    for (const auto& l : truth)
      s += show(l.signal) + ":" + show(l.on) + ":" + show(l.peak) + ":" + show(l.pixel.x()) + "," + show(l.pixel.y()) + " ";
  }
  return s;
}

using Getter = std::function<std::string(const DaemonConfig&)>;
struct KeyCheck {
  const char* backend;  // the camera backend under which the key reaches the config
  Getter get;
};

const CameraConfig& cam0(const DaemonConfig& c) { return c.cameras.at(0); }
template <typename Opt>
const Opt& opt0(const DaemonConfig& c) { return std::any_cast<const Opt&>(cam0(c).spec.options); }
const uvdar::fakes::FakeClockOptions& fake_clock(const DaemonConfig& c) {
  return std::any_cast<const uvdar::fakes::FakeClockOptions&>(cam0(c).clock.options);
}

std::map<std::string, KeyCheck> key_checks() {
  using uvdar::drivers::ReplayOptions;
  using uvdar::drivers::aravis::AravisOptions;
  using uvdar::drivers::v4l2::V4l2Options;
#define K(key, expr) {key, {"fake", [](const DaemonConfig& c) { return show(expr); }}}
#define KB(key, backend, expr) {key, {backend, [](const DaemonConfig& c) { return show(expr); }}}
  return {
      K("daemon.log_level", c.log_level),
      K("daemon.wait_for_subscriber", c.wait_for_subscriber),
      K("daemon.realtime_priority", c.realtime_priority),
      K("network.bind", c.network.bind),
      K("network.port", c.network.port),
      K("network.max_subscribers", c.network.max_subscribers),
      K("network.default_lease_ms", c.network.default_lease_ms),
      K("network.max_lease_ms", c.network.max_lease_ms),
      K("network.status_interval_ms", c.network.status_interval_ms),
      K("network.multicast_ttl", c.network.multicast_ttl),
      K("network.static_destinations", c.network.static_destinations.size()),
      K("com.enabled", c.com.enabled),
      K("com.uvdar_frames_per_bit", c.com.uvdar_frames_per_bit),
      K("com.group_radius_px", c.com.group_radius_px),
      K("com.interleave_hold_frames", c.com.interleave_hold_frames),
      K("web.enabled", c.web.enabled),
      K("web.bind", c.web.bind),
      K("web.port", c.web.port),
      K("web.max_fps", c.web.max_fps),
      K("codes.file", c.codes_source + " L" + show(c.codes.length()) + " n" + show(c.codes.size())),
      K("codes.ids_per_target", c.ids_per_target),
      K("decoder.max_mismatches", c.decoder.max_mismatches),
      K("decoder.min_margin", c.decoder.min_margin),
      K("decoder.min_known", c.decoder.min_known),
      K("tracker.gate_px", c.tracker.gate_px),
      K("tracker.gate_growth_px", c.tracker.gate_growth_px),
      K("tracker.max_missed", c.tracker.max_missed),
      K("tracker.position_gain", c.tracker.position_gain),
      K("tracker.velocity_gain", c.tracker.velocity_gain),
      K("tracker.hold_frames", c.tracker.hold_frames),
      K("tracker.hold_mismatches", c.tracker.hold_mismatches),
      K("tracker.merge_px", c.tracker.merge_px),
      K("tracker.min_level_ratio", c.tracker.min_level_ratio),
      K("tracker.id_false_alarm", c.tracker.id_false_alarm),
      K("tracker.confirm_frames_noisy", c.tracker.confirm_frames_noisy),
      K("tracker.noisy_frames", c.tracker.noisy_frames),
      K("tracker.noisy_memory_frames", c.tracker.noisy_memory_frames),
      K("tracker.soft_snr", c.tracker.soft_snr),
      K("tracker.echo_px", c.tracker.echo_px),
      K("tracker.min_contrast_snr", c.tracker.min_contrast_snr),
      K("pose.enabled", c.pose.enabled),
      K("pose.pixel_sigma", c.pose.positions.estimator.pixel_sigma),
      K("pose.brightness_log_sigma", c.pose.positions.estimator.brightness_log_sigma),
      K("pose.calibration_log_sigma", c.pose.positions.estimator.calibration_log_sigma),
      K("pose.saturation_level", c.pose.positions.estimator.saturation_level),
      K("pose.max_heading_sigma_rad", c.pose.positions.estimator.max_heading_sigma_rad),
      K("pose.min_range_m", c.pose.positions.estimator.min_range_m),
      K("pose.max_range_m", c.pose.positions.estimator.max_range_m),
      K("pose.accel_sigma", c.pose.positions.filter.accel_sigma),
      K("pose.heading_accel_sigma", c.pose.positions.filter.heading_accel_sigma),
      K("pose.gate_chi2", c.pose.positions.filter.gate_chi2),
      K("pose.max_coast_frames", c.pose.positions.filter.max_coast_frames),
      K("camera.id", cam0(c).spec.id),
      K("camera.backend", cam0(c).spec.backend),
      K("camera.buffers", cam0(c).spec.buffers),
      K("camera.pixel_format", cam0(c).spec.settings.pixel_format),
      K("camera.exposure_us", cam0(c).spec.settings.exposure_us),
      K("camera.gain_db", cam0(c).spec.settings.gain_db),
      K("camera.trigger", cam0(c).spec.settings.trigger),
      K("camera.trigger_source", cam0(c).spec.settings.trigger_source),
      K("camera.trigger_activation", cam0(c).spec.settings.trigger_activation),
      K("camera.frame_rate_hz", cam0(c).spec.settings.frame_rate_hz),
      // A fake camera's ROI is its full frame whatever the key says: read it on a replay.
      KB("camera.roi", "replay",
         (std::array{cam0(c).spec.settings.roi.x, cam0(c).spec.settings.roi.y, cam0(c).spec.settings.roi.width,
                     cam0(c).spec.settings.roi.height})),
      K("camera.mask", cam0(c).mask.size()),
      K("camera.record", cam0(c).record_dir),
      K("camera.clock.backend", cam0(c).clock.backend),
      K("camera.clock.rate_hz", cam0(c).clock.rate_hz),
      K("camera.clock.manual", fake_clock(c).manual),
      K("camera.clock.missed_edge_probability", fake_clock(c).missed_edge_probability),
      K("camera.clock.seed", fake_clock(c).seed),
      KB("camera.aravis.device", "aravis", opt0<AravisOptions>(c).device),
      KB("camera.aravis.packet_size", "aravis", opt0<AravisOptions>(c).packet_size),
      KB("camera.aravis.socket_buffer_bytes", "aravis", opt0<AravisOptions>(c).socket_buffer_bytes),
      KB("camera.aravis.expected_latency_us", "aravis", opt0<AravisOptions>(c).expected_latency_us),
      KB("camera.aravis.stall_timeout_ms", "aravis", opt0<AravisOptions>(c).stall_timeout_ms),
      KB("camera.aravis.reopen_min_ms", "aravis", opt0<AravisOptions>(c).reopen_min_ms),
      KB("camera.aravis.reopen_max_ms", "aravis", opt0<AravisOptions>(c).reopen_max_ms),
      KB("camera.aravis.usb_reset_on_stall", "aravis", opt0<AravisOptions>(c).usb_reset_on_stall),
      KB("camera.v4l2.device", "v4l2", opt0<V4l2Options>(c).device),
      KB("camera.v4l2.trigger_control", "v4l2", opt0<V4l2Options>(c).trigger_control),
      KB("camera.v4l2.trigger_control_on", "v4l2", opt0<V4l2Options>(c).trigger_control_on),
      KB("camera.v4l2.trigger_control_off", "v4l2", opt0<V4l2Options>(c).trigger_control_off),
      KB("camera.v4l2.reopen_min_ms", "v4l2", opt0<V4l2Options>(c).reopen_min_ms),
      KB("camera.v4l2.reopen_max_ms", "v4l2", opt0<V4l2Options>(c).reopen_max_ms),
      K("camera.detector.mode", uvdar::pipeline::to_string(cam0(c).detector_mode)),
      K("camera.detector.threshold", cam0(c).detector.threshold),
      K("camera.detector.threshold_diff", cam0(c).detector.threshold_diff),
      K("camera.detector.threshold_sun", cam0(c).detector.threshold_sun),
      K("camera.detector.sun_veto_radius", cam0(c).detector.sun_veto_radius),
      K("camera.detector.max_points", cam0(c).detector.max_points),
      K("camera.detector.roi_half", cam0(c).adaptive.roi_half),
      K("camera.detector.max_rois", cam0(c).adaptive.max_rois),
      K("camera.detector.unsharp_sigma", cam0(c).adaptive.unsharp_sigma),
      K("camera.detector.unsharp_alpha", cam0(c).adaptive.unsharp_alpha),
      K("camera.detector.unsharp_beta", cam0(c).adaptive.unsharp_beta),
      K("camera.detector.max_contours", cam0(c).adaptive.max_contours),
      K("camera.detector.max_area", cam0(c).adaptive.max_area),
      K("camera.detector.max_roi_points", cam0(c).adaptive.max_points),
      K("camera.detector.static_merge_px", cam0(c).adaptive.static_merge_px),
      K("camera.detector.noise_k", cam0(c).adaptive.noise_k),
      K("camera.detector.min_contrast", cam0(c).adaptive.min_contrast),
      K("camera.detector.min_peak_pixels", cam0(c).adaptive.min_peak_pixels),
      K("camera.detector.candidate_k", cam0(c).adaptive.candidate_k),
      K("camera.detector.point_snr", cam0(c).adaptive.point_snr),
      K("camera.detector.discovery_snr", cam0(c).adaptive.discovery_snr),
      K("camera.detector.probe_sigma_px", cam0(c).adaptive.probe_sigma_px),
      K("camera.detector.probe_link_px", cam0(c).adaptive.probe_link_px),
      K("camera.calibration.model", show_model(c)),
      K("camera.calibration.file", show_model(c)),
      K("camera.extrinsics.rpy_deg", (std::array{cam0(c).body_from_camera(0, 0), cam0(c).body_from_camera(0, 1),
                                                 cam0(c).body_from_camera(0, 2), cam0(c).body_from_camera(1, 0),
                                                 cam0(c).body_from_camera(1, 1), cam0(c).body_from_camera(1, 2),
                                                 cam0(c).body_from_camera(2, 0), cam0(c).body_from_camera(2, 1),
                                                 cam0(c).body_from_camera(2, 2)})),
      K("camera.extrinsics.position_m", (std::array{cam0(c).camera_in_body.x(), cam0(c).camera_in_body.y(),
                                                    cam0(c).camera_in_body.z()})),
      K("camera.pose.intensity_at_1m", cam0(c).intensity_at_1m),
      K("camera.pose.dark_level", cam0(c).dark_level),
      KB("camera.replay.path", "replay", opt0<ReplayOptions>(c).path),
      KB("camera.replay.speed", "replay", opt0<ReplayOptions>(c).speed),
      K("camera.fake.scenario", show_scene(c)),
  };
#undef K
#undef KB
}

// Dotted names of every value the TOML text sets ([[camera]] entries as "camera.").
void leaf_keys(const toml::table& t, const std::string& prefix, std::set<std::string>& out) {
  for (const auto& [k, v] : t) {
    const std::string name = prefix + std::string(k.str());
    if (const toml::table* sub = v.as_table()) leaf_keys(*sub, name + ".", out);
    else if (const toml::array* a = v.as_array(); a && !a->empty() && a->get(0)->is_table())
      for (const auto& e : *a) leaf_keys(*e.as_table(), name + ".", out);
    else out.insert(name);
  }
}

}  // namespace

TEST(Config, SampleFileListsEveryKeyWithItsDefault) {
  const std::string path = std::string(UVDAR_SOURCE_DIR) + "/config/uvdar-rx.toml";
  std::string text;
  ASSERT_TRUE(uvdar::drivers::read_text_file(path, text));
  const ConfigResult r = parse_config(text, path);
  ASSERT_TRUE(r.ok()) << joined(r.errors);
  EXPECT_TRUE(r.warnings.empty()) << joined(r.warnings);

  std::set<std::string> sample_keys;
  leaf_keys(toml::parse(text, path), "", sample_keys);
  const auto checks = key_checks();
  for (const auto& k : sample_keys) EXPECT_TRUE(checks.count(k)) << "the sample sets '" << k << "': add its check here";
  for (const auto& [k, check] : checks) EXPECT_TRUE(sample_keys.count(k)) << "the sample does not list '" << k << "'";

  // The sample and the defaults, each loaded once per backend the checks need.
  const std::string camera_backend_line = "\nbackend = \"fake\"              # fake, replay";
  ASSERT_NE(text.find(camera_backend_line), std::string::npos) << "the [[camera]] backend line moved";
  // The replay backend has no default recording (the sample's path = "" means "required")
  // and the loader opens the one it is given: both sides get the same one-frame recording.
  const std::filesystem::path recording = std::filesystem::temp_directory_path() / ("uvdar-config-test-" + std::to_string(::getpid()));
  std::filesystem::create_directories(recording);
  std::ofstream(recording / "f1.pgm", std::ios::binary) << "P5\n752 480\n255\n" << std::string(752 * 480, '\x06');
  std::ofstream(recording / "frames.csv") << "seq,t_trigger_ns,exposure_us,file\n1,16666667,1000,f1.pgm\n";
  struct Cleanup {
    std::filesystem::path dir;
    ~Cleanup() { std::filesystem::remove_all(dir); }
  } cleanup{recording};
  const std::string replay_path_line = "\npath = \"\"";
  ASSERT_NE(text.find(replay_path_line), std::string::npos) << "the [camera.replay] path line moved";
  std::map<std::string, ConfigResult> sample, defaults;
  for (const std::string backend : {"fake", "aravis", "v4l2", "replay"}) {
    std::string t = text;
    t.replace(t.find(camera_backend_line), std::string("\nbackend = \"fake\"").size(), "\nbackend = \"" + backend + "\"");
    std::string bare = "[[camera]]\nbackend = \"" + backend + "\"\n";
    if (backend == "replay") {
      t.replace(t.find(replay_path_line), replay_path_line.size(), "\npath = \"" + recording.string() + "\"");
      bare += "[camera.replay]\npath = \"" + recording.string() + "\"\n";
    }
    sample.emplace(backend, parse_config(t, path));
    defaults.emplace(backend, parse_config(bare, "defaults.toml"));
    ASSERT_TRUE(sample.at(backend).ok()) << backend << ": " << joined(sample.at(backend).errors);
    ASSERT_TRUE(defaults.at(backend).ok()) << backend << ": " << joined(defaults.at(backend).errors);
  }
  int compared = 0;
  for (const auto& [k, check] : checks) {
    if (!sample_keys.count(k)) continue;
    EXPECT_EQ(check.get(sample.at(check.backend).config), check.get(defaults.at(check.backend).config))
        << "config/uvdar-rx.toml: '" << k << "' is not the default";
    ++compared;
  }
  EXPECT_EQ(compared, int(sample_keys.size()));

  // And the loader's default is the default-constructed struct's, wherever the struct
  // holds the value itself (not the lens, the scene or the codes, which the loader builds).
  std::map<std::string, DaemonConfig> constructed;
  for (const std::string backend : {"fake", "aravis", "v4l2", "replay"}) {
    DaemonConfig c;
    CameraConfig cam;
    cam.spec.backend = backend;
    cam.clock.options = uvdar::fakes::FakeClockOptions{};
    if (backend == "aravis") cam.spec.options = uvdar::drivers::aravis::AravisOptions{};
    if (backend == "v4l2") cam.spec.options = uvdar::drivers::v4l2::V4l2Options{};
    if (backend == "replay") cam.spec.options = uvdar::drivers::ReplayOptions{};
    c.cameras.push_back(std::move(cam));
    constructed.emplace(backend, std::move(c));
  }
  const std::set<std::string> built_by_the_loader = {"camera.calibration.model", "camera.calibration.file",
                                                     "camera.fake.scenario", "camera.extrinsics.rpy_deg", "codes.file",
                                                     "camera.replay.path"};  // required: given on both sides above
  int against_structs = 0;
  for (const auto& [k, check] : checks) {
    if (built_by_the_loader.count(k)) continue;
    EXPECT_EQ(check.get(defaults.at(check.backend).config), check.get(constructed.at(check.backend)))
        << "'" << k << "': the loader's default is not the struct's";
    ++against_structs;
  }
  EXPECT_EQ(against_structs, int(checks.size() - built_by_the_loader.size()));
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

// A deployed config that still sets tracker.confirm_frames keeps loading: the key is
// ignored, with its line and what replaced it; the new key is range-checked.
TEST(Config, TheRetiredConfirmFramesIsWarnedAboutNotFatal) {
  const ConfigResult r = parse_config("[tracker]\nconfirm_frames = 3\n[[camera]]\nbackend = \"fake\"\n", "x.toml");
  ASSERT_TRUE(r.ok()) << joined(r.errors);
  EXPECT_TRUE(any_starts_with(r.warnings, "x.toml:2: 'tracker.confirm_frames' is retired and ignored: a new ID's "
                                          "evidence is set by 'tracker.id_false_alarm'"))
      << joined(r.warnings);
  EXPECT_EQ(r.warnings.size(), 1u) << joined(r.warnings);
  for (const char* bad : {"0", "0.7", "nan", "-1e-3"}) {
    const ConfigResult b = parse_config(std::string("[tracker]\nid_false_alarm = ") + bad + "\n[[camera]]\nbackend = \"fake\"\n", "x.toml");
    EXPECT_FALSE(b.ok()) << bad;
    EXPECT_TRUE(any_starts_with(b.errors, "x.toml:2: 'tracker.id_false_alarm'")) << bad << ": " << joined(b.errors);
  }
  const ConfigResult ok = parse_config("[tracker]\nid_false_alarm = 1e-4\n[[camera]]\nbackend = \"fake\"\n", "x.toml");
  ASSERT_TRUE(ok.ok()) << joined(ok.errors);
  EXPECT_FLOAT_EQ(ok.config.tracker.id_false_alarm, 1e-4f);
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

// [com]: the message receiver's keys reach the pipeline's ComParams; bad values name the
// file, the line and the range (nan and inf: ConfigNonFinite, from the sample's keys).
TEST(Config, ComKeysAreReadAndCheckedWithTheirLines) {
  ConfigResult r = parse_config(
      "[codes]\nids_per_target = 2\n[com]\nenabled = false\nuvdar_frames_per_bit = 2.5\ngroup_radius_px = 12.0\n"
      "interleave_hold_frames = 90\n[[camera]]\n",
      "x.toml");
  ASSERT_TRUE(r.ok()) << joined(r.errors);
  EXPECT_FALSE(r.config.com.enabled);
  EXPECT_EQ(r.config.com.uvdar_frames_per_bit, 2.5);
  EXPECT_EQ(r.config.com.group_radius_px, 12.0f);
  EXPECT_EQ(r.config.com.interleave_hold_frames, 90);
  EXPECT_EQ(r.config.com.ids_per_target, 2) << "from codes.ids_per_target";
  for (const auto& [text, error] : std::vector<std::pair<std::string, std::string>>{
           {"[com]\nuvdar_frames_per_bit = 0.5\n", "x.toml:2: 'com.uvdar_frames_per_bit' = 0.5 is out of range"},
           {"[com]\n\ngroup_radius_px = -1.0\n", "x.toml:3: 'com.group_radius_px'"},
           {"[com]\ninterleave_hold_frames = 0\n", "x.toml:2: 'com.interleave_hold_frames' = 0 is out of range"},
           {"[com]\ninterleave_hold_frames = 1.5\n", "x.toml:2: 'com.interleave_hold_frames' must be an integer"},
           {"[com]\nenabled = 1\n", "x.toml:2: 'com.enabled' must be true or false"},
           {"[com]\nuvdar_frames_per_bit = nan\n", "x.toml:2: 'com.uvdar_frames_per_bit'"},
           {"[com]\ngroup_radius_px = inf\n", "x.toml:2: 'com.group_radius_px'"},
       }) {
    r = parse_config(text + "[[camera]]\n", "x.toml");
    EXPECT_FALSE(r.ok()) << text;
    EXPECT_TRUE(any_starts_with(r.errors, error)) << text << joined(r.errors);
  }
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

// [[pose.type]]: a target type's LEDs reach the positions config; every mistake names its
// line and says what to give.
TEST(Config, PoseTypesAreReadAndCheckedWithTheirLines) {
  const std::string good =
      "[pose]\n"
      "[[pose.type]]\n"
      "name = \"wide\"\n"
      "targets = [1]\n"
      "leds = [[0.4, 0.0, 0.0, 0.0, 0.0, 0], [0.0, 0.4, 0.0, 0.0, 90.0, 1],\n"
      "        [-0.4, 0.0, 0.0, 0.0, 180.0, 2], [0.0, -0.4, 0.0, 10.0, -90.0, 3]]\n"
      "[[camera]]\nbackend = \"fake\"\n"
      "[camera.extrinsics]\nposition_m = [0.03, 0.10, 0.06]\n"
      "[camera.pose]\nintensity_at_1m = 24000\n";
  const ConfigResult r = parse_config(good, "p.toml");
  ASSERT_TRUE(r.ok()) << joined(r.errors);
  EXPECT_TRUE(r.warnings.empty()) << joined(r.warnings);
  const auto& pc = r.config.pose.positions;
  ASSERT_EQ(pc.types.size(), 2u);  // the built-in default and "wide"
  EXPECT_EQ(pc.types[1].name, "wide");
  ASSERT_EQ(pc.types[1].leds.size(), 4u);
  EXPECT_DOUBLE_EQ(pc.types[1].leds[3].position.y(), -0.4);
  EXPECT_NEAR(pc.types[1].leds[3].pitch_rad, 10 * M_PI / 180, 1e-12);
  EXPECT_NEAR(pc.types[1].leds[3].yaw_rad, -M_PI / 2, 1e-12);
  EXPECT_EQ(pc.types[1].leds[3].local_id, 3);
  EXPECT_EQ(pc.default_type, 0);
  ASSERT_GT(pc.type_of_target.size(), 1u);
  EXPECT_EQ(pc.type_of_target[1], 1);
  EXPECT_EQ(pc.type_of_target[0], -1);
  EXPECT_EQ(pc.max_targets, (r.config.codes.size() + 3) / 4);
  EXPECT_DOUBLE_EQ(r.config.cameras[0].intensity_at_1m, 24000);
  EXPECT_DOUBLE_EQ(r.config.cameras[0].camera_in_body.y(), 0.10);

  struct Bad {
    std::string pose;
    std::string starts;  // the error's beginning, line included
  };
  const Bad bad[] = {
      {"[[pose.type]]\nleds = [[0.2, 0, 0, 0, 0, 7]]\n", "x.toml:3: "},  // local id 7 with 4 per target
      {"[[pose.type]]\nleds = [[0.2, 0, 0, 0, 0, 0],\n  [0.2, 0.1, 0, 0, 0, 0]]\n", "x.toml:3: 'pose.type[0].leds': "},
      {"[[pose.type]]\nleds = [[0.2, 0, 0, 0, 0]]\n", "x.toml:3: 'pose.type[0].leds[0]' must be [x, y, z, pitch_deg, yaw_deg, local_id]"},
      {"[[pose.type]]\nleds = [[0.2, 0, 0, 0, 0, 0.5]]\n", "x.toml:3: 'pose.type[0].leds[0][5]' (local_id) must be an integer"},
      {"[[pose.type]]\nleds = [[20.0, 0, 0, 0, 0, 0]]\n", "x.toml:3: 'pose.type[0].leds[0][0]' = 20 is out of range"},
      {"[[pose.type]]\nname = \"a\"\n", "x.toml:2: [pose.type[0]] needs 'leds'"},
      {"[[pose.type]]\ntargets = [100000]\nleds = [[0.2, 0, 0, 0, 0, 0]]\n", "x.toml:3: 'pose.type[0].targets' must list"},
      {"[[pose.type]]\ntargets = [5000]\nleds = [[0.2, 0, 0, 0, 0, 0]]\n", "x.toml:3: target 5000 does not exist"},
      {"min_range_m = 5.0\nmax_range_m = 2.0\n", "x.toml:3: 'pose.min_range_m' must be below"},
  };
  for (const Bad& b : bad) {
    const std::string text = "[pose]\n" + b.pose + "[[camera]]\nbackend = \"fake\"\n";
    const ConfigResult e = parse_config(text, "x.toml");
    EXPECT_FALSE(e.ok()) << text;
    EXPECT_TRUE(any_starts_with(e.errors, b.starts)) << text << "\n" << joined(e.errors);
  }

  // UVDAR's layout needs 4 ids per target: with fewer, positions are off, and the warning
  // says how to turn them on.
  const ConfigResult few = parse_config("[codes]\nids_per_target = 2\n[[camera]]\nbackend = \"fake\"\n", "x.toml");
  ASSERT_TRUE(few.ok()) << joined(few.errors);
  EXPECT_FALSE(few.config.pose.enabled);
  EXPECT_TRUE(any_starts_with(few.warnings, "x.toml: positions off")) << joined(few.warnings);
}
