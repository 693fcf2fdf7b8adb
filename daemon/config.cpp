#include "daemon/config.hpp"
#include "daemon/mask_image.hpp"

#include <Eigen/Geometry>
#include <arpa/inet.h>
#include <unistd.h>
#include <cerrno>
#include <cstdlib>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <set>
#include <sstream>
#include <toml++/toml.h>

#include "drivers/aravis/aravis_camera.hpp"
#include "drivers/gpio/gpio_clock.hpp"
#include "drivers/recording.hpp"
#include "drivers/toml_section.hpp"
#include "drivers/v4l2/v4l2_camera.hpp"
#include "fakes/fake_camera.hpp"
#include "fakes/led_snr.hpp"
#include "fakes/scenario.hpp"
#include "fakes/fake_clock.hpp"
#include "pipeline/frame_limits.hpp"

namespace uvdar::daemon {

namespace {

using drivers::TomlContext;
using drivers::TomlSection;

bool parse_destination(const std::string& s, Destination& d) {
  const std::size_t colon = s.rfind(':');
  if (colon == std::string::npos) return false;
  d.address = s.substr(0, colon);
  in_addr a{};
  if (inet_pton(AF_INET, d.address.c_str(), &a) != 1) return false;
  try {
    const int port = std::stoi(s.substr(colon + 1));
    if (port < 1 || port > 65535) return false;
    d.port = std::uint16_t(port);
  } catch (...) {
    return false;
  }
  return true;
}

// The camera looks forward along the body's x axis by default: optical z -> body x,
// optical x (right) -> body -y, optical y (down) -> body -z. rpy rotates that mount.
Eigen::Matrix3d body_from_camera(const std::array<double, 3>& rpy_deg) {
  Eigen::Matrix3d base;
  base << 0, 0, 1, -1, 0, 0, 0, -1, 0;
  const double k = M_PI / 180.0;
  const Eigen::Matrix3d r = (Eigen::AngleAxisd(rpy_deg[2] * k, Eigen::Vector3d::UnitZ()) *
                             Eigen::AngleAxisd(rpy_deg[1] * k, Eigen::Vector3d::UnitY()) *
                             Eigen::AngleAxisd(rpy_deg[0] * k, Eigen::Vector3d::UnitX()))
                                .toRotationMatrix();
  return r * base;
}

// Under systemd the key file is root-only and LoadCredential= hands the service its own
// copy: "${CREDENTIALS_DIRECTORY}/name" names it (docs/deployment.md). Relative paths are
// relative to the config file, as everywhere else.
std::string resolve_key_file(std::string& file, const std::string& base_dir) {
  for (const std::string var : {"${CREDENTIALS_DIRECTORY}", "$CREDENTIALS_DIRECTORY"}) {
    if (file.rfind(var + "/", 0) != 0) continue;
    const char* dir = std::getenv("CREDENTIALS_DIRECTORY");
    if (!dir || !*dir)
      return "'" + file + "' names a systemd credential but CREDENTIALS_DIRECTORY is not set: run the unit with "
             "LoadCredential= (docs/deployment.md), or check the config with CREDENTIALS_DIRECTORY=<dir of the key>";
    file = std::string(dir) + file.substr(var.size());
    return {};
  }
  if (file[0] != '/' && !base_dir.empty()) file = base_dir + "/" + file;
  return {};
}

void read_detector(TomlSection& s, pipeline::StaticDetectorParams& p) {
  s.get("threshold", p.threshold, 0, 254);
  p.threshold_diff = std::max(1, p.threshold / 2);  // UVDAR derives T_diff = T/2
  s.get("threshold_diff", p.threshold_diff, 1, 255);
  s.get("threshold_sun", p.threshold_sun, 0, 254);
  s.get("sun_veto_radius", p.sun_veto_radius, 0.0, 1000.0);
  s.get("max_points", p.max_points, 1, pipeline::kMaxPointsPerFrame);
}

std::shared_ptr<const pipeline::CameraModel> read_calibration(TomlSection& s, const std::string& base_dir) {
  std::string model = "ocam", file;
  s.get("model", model);
  s.get("file", file);
  if (!file.empty() && file[0] != '/' && !base_dir.empty()) file = base_dir + "/" + file;
  if (model == "ocam") {
    auto r = file.empty() ? pipeline::OcamCalibration::parse(pipeline::builtin_uvdar_fisheye_calibration(),
                                                             "<builtin UVDAR fisheye>")
                          : pipeline::OcamCalibration::load(file);
    if (!r.ok()) {
      s.error(s.node("file"), r.error);
      return nullptr;
    }
    return pipeline::make_ocam(r.calib);
  }
  int w = 752, h = 480;
  s.get("width", w, 1, pipeline::kMaxFrameSide);
  s.get("height", h, 1, pipeline::kMaxFrameSide);
  if (const std::string err = pipeline::frame_size_error(w, h); !err.empty()) {
    s.error(s.node("width"), s.path() + ": " + err);
    return nullptr;
  }
  std::array<double, 4> k{0, 0, 0, 0};
  const std::size_t errors_before = s.ctx().errors.size();
  if (!s.get_numbers("intrinsics", k, -1e6, 1e6)) {
    if (s.ctx().errors.size() == errors_before)  // absent, rather than wrong (already reported)
      s.error(s.node("intrinsics"), "'" + s.name("intrinsics") + "' = [fx, fy, cx, cy] is required for model '" + model + "'");
    return nullptr;
  }
  const pipeline::Intrinsics in{k[0], k[1], k[2], k[3]};
  if (in.fx <= 0 || in.fy <= 0) {
    s.error(s.node("intrinsics"), "fx and fy must be positive");
    return nullptr;
  }
  if (model == "pinhole") {
    std::array<double, 5> d{0, 0, 0, 0, 0};
    s.get_numbers("distortion", d, -1e4, 1e4);
    return pipeline::make_pinhole(w, h, in, d);
  }
  if (model == "fisheye") {
    std::array<double, 4> d{0, 0, 0, 0};
    s.get_numbers("distortion", d, -1e4, 1e4);
    return pipeline::make_fisheye(w, h, in, d);
  }
  s.error(s.node("model"), "'" + s.name("model") + "' must be ocam, pinhole or fisheye (got '" + model + "')");
  return nullptr;
}

// [camera.fake]: a scenario file (bench/scenarios/*.toml), or the built-in two-drone scene,
// with any scene key of the table overriding it.
fakes::Scene read_fake_scene(TomlSection& s, const std::string& base_dir) {
  std::string file;
  s.get("scenario", file);
  fakes::Scenario sc;
  sc.scene = fakes::builtin_scene();
  if (!file.empty()) {
    if (file[0] != '/' && !base_dir.empty()) file = base_dir + "/" + file;
    fakes::ScenarioResult r = fakes::load_scenario(file);
    for (const auto& e : r.errors) s.error(s.node("scenario"), e);
    for (const auto& w : r.warnings) s.ctx().warnings.push_back(w);
    if (r.ok()) sc = r.scenario;
  }
  read_scene_body(s, sc);
  return sc.transmitters.empty() ? sc.scene : sc.build(false);
}

drivers::TriggerMode parse_trigger(TomlSection& s, const std::string& v) {
  if (v == "software") return drivers::TriggerMode::kSoftware;
  if (v == "hardware") return drivers::TriggerMode::kHardware;
  if (v == "free-run") return drivers::TriggerMode::kFreeRun;
  if (v == "output") return drivers::TriggerMode::kOutput;
  s.error(s.node("trigger"),
          "'" + s.name("trigger") + "' must be software, hardware, output or free-run (got '" + v + "')");
  return drivers::TriggerMode::kSoftware;
}

// chip + line (offset) or line_name, as [camera.clock] and [camera.trigger_output] name a line.
drivers::gpio::LineAddress read_line_address(TomlSection& s) {
  drivers::gpio::LineAddress a;
  s.get("chip", a.chip);
  s.get("line", a.offset, 0, 4095);
  s.get("line_name", a.name);
  s.get("active_low", a.active_low);
  if (a.offset < 0 && a.name.empty())
    s.error(s.self(), "[" + s.path() + "] names no GPIO line: set line = <offset> (with chip) or line_name = \"...\"");
  return a;
}

drivers::aravis::AravisOptions read_aravis(TomlSection& s) {
  drivers::aravis::AravisOptions o;
  s.get("device", o.device);
  s.get("packet_size", o.packet_size, 0, 65535);
  s.get("socket_buffer_bytes", o.socket_buffer_bytes, 65536, 1 << 30);
  s.get("expected_latency_us", o.expected_latency_us, 0.0, 1e6);
  s.get("stall_timeout_ms", o.stall_timeout_ms, 0.0, 600000.0);
  s.get("reopen_min_ms", o.reopen_min_ms, 10.0, 600000.0);
  s.get("reopen_max_ms", o.reopen_max_ms, 10.0, 600000.0);
  s.get("usb_reset_on_stall", o.usb_reset_on_stall);
  return o;
}

drivers::v4l2::V4l2Options read_v4l2(TomlSection& s) {
  drivers::v4l2::V4l2Options o;
  s.get("device", o.device);
  s.get("trigger_control", o.trigger_control);
  s.get("trigger_control_on", o.trigger_control_on, -(1LL << 31), (1LL << 31) - 1);
  s.get("trigger_control_off", o.trigger_control_off, -(1LL << 31), (1LL << 31) - 1);
  s.get("reopen_min_ms", o.reopen_min_ms, 10.0, 600000.0);
  s.get("reopen_max_ms", o.reopen_max_ms, 10.0, 600000.0);
  return o;
}

std::string names(const std::vector<std::string>& summaries) {
  std::string out;
  for (const std::string& line : summaries) {
    if (!out.empty()) out += ", ";
    out += line.substr(0, line.find(':'));  // "name: summary" lines
  }
  return out;
}

// What the replay camera will open at start, opened now: a missing or broken recording
// is a config error (exit 2, with the line of replay.path), also for --check-config.
void check_recording(TomlSection& r, const std::string& path, TomlSection& camera) {
  if (path.empty()) {
    r.error(r.node("path") ? r.node("path") : camera.node("backend"),
            "backend = \"replay\" needs '" + r.name("path") + "' = the recording directory (docs/recording.md)");
    return;
  }
  drivers::RecordingReader reader;
  std::string err = reader.open(path);
  int w = 0, h = 0;
  if (err.empty()) err = reader.probe_size(w, h);
  if (!err.empty()) r.error(r.node("path"), "'" + r.name("path") + "': " + err);
}

// The recorder creates the directory and its parents at start: the deepest part of the
// path that exists already must be a directory this user can write to.
std::string record_dir_error(const std::string& dir) {
  namespace fs = std::filesystem;
  std::error_code ec;
  fs::path p = fs::absolute(dir, ec);
  while (!p.empty() && !fs::exists(p, ec) && p != p.parent_path()) p = p.parent_path();
  if (!fs::is_directory(p, ec))
    return "cannot record to '" + dir + "': " + p.string() + " is not a directory";
  if (::access(p.c_str(), W_OK | X_OK) != 0)
    return "cannot record to '" + dir + "': " + p.string() + " is not writable by this user (" +
           std::strerror(errno) + ")";
  return {};
}

// One [[pose.type]]: name, the target ids that use it, and its LEDs, one row each:
// [x, y, z, pitch_deg, yaw_deg, local_id].
bool read_target_type(TomlSection& s, int ids_per_target, pipeline::TargetGeometry& g, std::vector<int>& targets,
                      bool& is_default) {
  s.get("name", g.name);
  if (g.name.empty()) g.name = s.path();
  s.get("default", is_default);
  bool ok = true;
  if (const toml::array* a = s.array("targets")) {
    for (std::size_t i = 0; i < a->size(); ++i) {
      const auto v = a->get(i)->value_exact<std::int64_t>();
      if (!v || *v < 0 || *v > 65535) {
        s.error(a->get(i), "'" + s.name("targets") + "' must list target ids (integers 0..65535)");
        ok = false;
      } else {
        targets.push_back(int(*v));
      }
    }
  }
  const toml::array* leds = s.array("leds");
  if (!leds || leds->empty()) {
    s.error(leds ? static_cast<const toml::node*>(leds) : s.self(),
            "[" + s.path() + "] needs 'leds' = [[x, y, z, pitch_deg, yaw_deg, local_id], ...] (m, the target's body "
            "frame x forward, y left, z up; docs/pose.md)");
    return false;
  }
  const double k = M_PI / 180.0;
  for (std::size_t i = 0; i < leds->size(); ++i) {
    const toml::node* row = leds->get(i);
    const toml::array* r = row->as_array();
    const std::string row_name = s.name("leds") + "[" + std::to_string(i) + "]";
    const std::string what = "'" + row_name + "'";
    if (!r || r->size() != 6) {
      s.error(row, what + " must be [x, y, z, pitch_deg, yaw_deg, local_id]");
      ok = false;
      continue;
    }
    std::array<double, 6> v{};
    bool row_ok = true;
    for (std::size_t j = 0; j < 6 && row_ok; ++j) {
      const auto x = r->get(j)->value<double>();
      const double lo = j < 3 ? -10.0 : j < 5 ? -360.0 : 0.0, hi = j < 3 ? 10.0 : j < 5 ? 360.0 : 15.0;
      if (!x) {
        s.error(r->get(j), what + " must contain only numbers");
        row_ok = false;
      } else if (const std::string why = TomlSection::range_error(*x, lo, hi); !why.empty()) {
        s.error(r->get(j), "'" + row_name + "[" + std::to_string(j) + "]' = " + why);
        row_ok = false;
      } else if (j == 5 && *x != std::floor(*x)) {
        s.error(r->get(j), "'" + row_name + "[5]' (local_id) must be an integer");
        row_ok = false;
      }
      if (row_ok) v[j] = *x;
    }
    if (!row_ok) {
      ok = false;
      continue;
    }
    pipeline::LedSpec led;
    led.position = Eigen::Vector3d(v[0], v[1], v[2]);
    led.pitch_rad = v[3] * k;
    led.yaw_rad = v[4] * k;
    led.local_id = int(v[5]);
    g.leds.push_back(led);
  }
  if (ok) {
    if (const std::string err = pipeline::validate_geometry(g, ids_per_target); !err.empty()) {
      s.error(leds, "'" + s.name("leds") + "': " + err);
      ok = false;
    }
  }
  return ok;
}

void read_pose(TomlSection& p, DaemonConfig& cfg) {
  PoseConfig& pose = cfg.pose;
  pipeline::PoseEstimatorParams& e = pose.positions.estimator;
  pipeline::TargetFilterParams& f = pose.positions.filter;
  p.get("enabled", pose.enabled);
  p.get("pixel_sigma", e.pixel_sigma, 0.01, 20.0);
  p.get("brightness_log_sigma", e.brightness_log_sigma, 0.01, 5.0);
  p.get("calibration_log_sigma", e.calibration_log_sigma, 0.01, 5.0);
  p.get("saturation_level", e.saturation_level, 1.0, 65535.0);
  p.get("max_heading_sigma_rad", e.max_heading_sigma_rad, 0.0, 3.15);
  p.get("min_range_m", e.min_range_m, 0.01, 1000.0);
  p.get("max_range_m", e.max_range_m, 0.1, 10000.0);
  if (e.min_range_m >= e.max_range_m)
    p.error(p.node("max_range_m") ? p.node("max_range_m") : p.node("min_range_m"),
            "'pose.min_range_m' must be below 'pose.max_range_m'");
  p.get("accel_sigma", f.accel_sigma, 1e-7, 1.0);
  p.get("heading_accel_sigma", f.heading_accel_sigma, 1e-7, 1.0);
  p.get("gate_chi2", f.gate_chi2, 1.0, 1e6);
  p.get("max_coast_frames", f.max_coast_frames, 1, 100000);
  e.ids_per_target = cfg.ids_per_target;
  const int targets = (cfg.codes.size() + cfg.ids_per_target - 1) / cfg.ids_per_target;
  pose.positions.max_targets = std::max(1, targets);
  pose.positions.type_of_target.assign(std::size_t(pose.positions.max_targets), -1);
  const toml::array* types = p.array("type");
  bool custom_default = false;
  if (types) {
    for (std::size_t i = 0; i < types->size(); ++i) {
      const toml::table* t = types->get(i)->as_table();
      if (!t) {
        p.error(types->get(i), "each [[pose.type]] must be a table");
        continue;
      }
      TomlSection ts(t, "pose.type[" + std::to_string(i) + "]", p.ctx());
      pipeline::TargetGeometry g;
      std::vector<int> ids;
      bool is_default = false;
      if (!read_target_type(ts, cfg.ids_per_target, g, ids, is_default)) continue;
      const int index = int(pose.positions.types.size());
      pose.positions.types.push_back(std::move(g));
      if (is_default) {
        if (custom_default) ts.error(ts.node("default"), "only one [[pose.type]] may have default = true");
        custom_default = true;
        pose.positions.default_type = index;
      }
      for (int id : ids) {
        if (id >= pose.positions.max_targets) {
          ts.error(ts.node("targets"), "target " + std::to_string(id) + " does not exist: the code book has " +
                                           std::to_string(cfg.codes.size()) + " codes, " +
                                           std::to_string(cfg.ids_per_target) + " per target");
          continue;
        }
        int& slot = pose.positions.type_of_target[std::size_t(id)];
        if (slot >= 0) ts.error(ts.node("targets"), "target " + std::to_string(id) + " is listed by two [[pose.type]]s");
        slot = index;
      }
    }
  }
  if (pose.enabled && !custom_default) {
    if (const std::string err = pipeline::validate_geometry(pose.positions.types[0], cfg.ids_per_target); !err.empty()) {
      p.ctx().warnings.push_back(p.ctx().source + ": positions off for targets without a [[pose.type]]: UVDAR's built-in LED "
                                 "layout does not fit codes.ids_per_target = " + std::to_string(cfg.ids_per_target) +
                                 " (" + err + "); give a [[pose.type]] with default = true");
      pose.enabled = false;
    }
  }
}

void read_camera(const toml::table* t, std::size_t index, TomlContext& ctx, DaemonConfig& cfg, const std::string& base_dir,
                 const drivers::BackendRegistry* backends) {
  TomlSection s(t, "camera[" + std::to_string(index) + "]", ctx);
  CameraConfig cam;
  cam.spec.id = std::uint16_t(index);
  s.get("id", cam.spec.id, 0, 65535);
  s.get("backend", cam.spec.backend);
  if (backends && !backends->has_camera(cam.spec.backend))
    s.error(s.node("backend") ? s.node("backend") : s.self(),
            "'" + s.name("backend") + "' = '" + cam.spec.backend + "' is not a camera backend (known: " +
                names(backends->camera_backends()) + "; run --list-devices)");
  s.get("buffers", cam.spec.buffers, 2, 64);
  drivers::CameraSettings& st = cam.spec.settings;
  s.get("pixel_format", st.pixel_format);
  s.get("exposure_us", st.exposure_us, 1.0, 1e6);
  s.get("gain_db", st.gain_db, -20.0, 60.0);
  std::string trigger = "software";
  s.get("trigger", trigger);
  st.trigger = parse_trigger(s, trigger);
  s.get("trigger_source", st.trigger_source);
  s.get("trigger_activation", st.trigger_activation);
  s.get("frame_rate_hz", st.frame_rate_hz, 0.1, 10000.0);
  std::array<double, 4> roi{0, 0, 0, 0};
  if (s.get_numbers("roi", roi, 0.0, double(pipeline::kMaxFrameSide))) {
    st.roi = {int(roi[0]), int(roi[1]), int(roi[2]), int(roi[3])};
    if (st.roi.width != 0 || st.roi.height != 0)
      if (const std::string err = pipeline::frame_size_error(st.roi.width, st.roi.height); !err.empty())
        s.error(s.node("roi"), "'" + s.name("roi") + "' = [x, y, width, height]: " + err);
  }
  s.get("record", cam.record_dir);
  if (!cam.record_dir.empty()) {
    if (const std::string err = record_dir_error(cam.record_dir); !err.empty()) s.error(s.node("record"), err);
  }
  std::string mask;
  s.get("mask", mask);

  {
    TomlSection c(s.table("clock"), s.name("clock"), ctx);
    cam.clock.backend = st.trigger == drivers::TriggerMode::kFreeRun ? "none" : "fake";
    c.get("backend", cam.clock.backend);
    if (backends && !backends->has_clock(cam.clock.backend))
      c.error(c.node("backend") ? c.node("backend") : s.node("clock") ? s.node("clock") : s.self(),
              "'" + c.name("backend") + "' = '" + cam.clock.backend + "' is not a clock backend (known: " +
                  names(backends->clock_backends()) + "; run --list-devices)");
    c.get("rate_hz", cam.clock.rate_hz, 0.1, 10000.0);
    fakes::FakeClockOptions fake;
    c.get("manual", fake.manual);
    c.get("missed_edge_probability", fake.missed_edge_probability, 0.0, 1.0);
    c.get("seed", fake.seed, 0, 0xffffffffLL);
    if (cam.clock.backend == "fake") cam.clock.options = fake;
    if (cam.clock.backend == "gpio") {
      drivers::gpio::GpioClockOptions g;
      g.line = read_line_address(c);
      std::string edge = "falling";
      c.get("edge", edge);
      if (!drivers::gpio::parse_edge_select(edge, g.edges))
        c.error(c.node("edge"), "'" + c.name("edge") + "' must be rising, falling or both (got '" + edge + "')");
      c.get("debounce_us", g.debounce_us, 0.0, 1e6);
      cam.clock.options = g;
    }
    st.trigger_rate_hz = cam.clock.rate_hz;
  }
  if (st.trigger == drivers::TriggerMode::kOutput) {
    TomlSection o(s.table("trigger_output"), s.name("trigger_output"), ctx);
    if (cam.clock.backend == "none")
      s.error(s.node("trigger"), "trigger = \"output\" times its pulses from the clock: set [camera.clock] backend "
                                 "to gpio or fake");
    if (!s.table("trigger_output")) {
      s.error(s.node("trigger"), "trigger = \"output\" needs a [camera.trigger_output] table naming the GPIO output line");
    } else {
      drivers::gpio::TriggerOutputOptions out;
      out.line = read_line_address(o);
      o.get("delay_us", out.delay_us, 0.0, 1e6);
      o.get("pulse_width_us", out.pulse_width_us, 1.0, 1e6);
      o.get("late_tolerance_us", out.late_tolerance_us, 0.0, 1e6);
      if (out.pulse_width_us * 1e-6 * cam.clock.rate_hz >= 1.0)
        o.error(o.node("pulse_width_us"), "the pulse (" + std::to_string(out.pulse_width_us) +
                                              " us) is as long as the clock period: no edge could start a new one");
      cam.trigger_output = out;
    }
  }
  {
    TomlSection a(s.table("aravis"), s.name("aravis"), ctx);
    drivers::aravis::AravisOptions opt = read_aravis(a);
    if (cam.spec.backend == "aravis") cam.spec.options = opt;
  }
  {
    TomlSection v(s.table("v4l2"), s.name("v4l2"), ctx);
    drivers::v4l2::V4l2Options opt = read_v4l2(v);
    if (cam.spec.backend == "v4l2") cam.spec.options = opt;
  }
  {
    TomlSection d(s.table("detector"), s.name("detector"), ctx);
    read_detector(d, cam.detector);
    std::string mode = pipeline::to_string(cam.detector_mode);
    d.get("mode", mode);
    if (!pipeline::parse_detector_mode(mode, cam.detector_mode))
      d.error(d.node("mode"), "'" + d.name("mode") + "' must be static, otsu, kl or local (got '" + mode + "')");
    pipeline::AdaptiveParams& a = cam.adaptive;
    d.get("roi_half", a.roi_half, 3, 200);
    d.get("max_rois", a.max_rois, 1, int(pipeline::kMaxTracks));
    d.get("unsharp_sigma", a.unsharp_sigma, 0.5, 20.0);
    d.get("unsharp_alpha", a.unsharp_alpha, -10.0, 10.0);
    d.get("unsharp_beta", a.unsharp_beta, -10.0, 10.0);
    d.get("max_contours", a.max_contours, 1, 1000);
    d.get("max_area", a.max_area, 1, 100000);
    d.get("max_roi_points", a.max_points, 1, 1000);
    d.get("static_merge_px", a.static_merge_px, 0.0, 100.0);
    d.get("noise_k", a.noise_k, 0.0, 100.0);
    d.get("min_contrast", a.min_contrast, 0, 255);
    d.get("min_peak_pixels", a.min_peak_pixels, 1, 9);
    d.get("candidate_k", a.candidate_k, 0.0, 100.0);
    d.get("point_snr", a.point_snr, 0.0, 1000.0);
    d.get("discovery_snr", a.discovery_snr, 0.0, 1000.0);
    d.get("probe_sigma_px", a.probe_sigma_px, 0.3, 5.0);
    d.get("probe_link_px", a.probe_link_px, 0.0, 20.0);
  }
  {
    TomlSection c(s.table("calibration"), s.name("calibration"), ctx);
    cam.model = read_calibration(c, base_dir);
  }
  {
    TomlSection e(s.table("extrinsics"), s.name("extrinsics"), ctx);
    std::array<double, 3> rpy{0, 0, 0};
    e.get_numbers("rpy_deg", rpy, -360.0, 360.0);
    cam.body_from_camera = body_from_camera(rpy);
    std::array<double, 3> pos{0, 0, 0};
    e.get_numbers("position_m", pos, -100.0, 100.0);
    cam.camera_in_body = Eigen::Vector3d(pos[0], pos[1], pos[2]);
  }
  {
    TomlSection p(s.table("pose"), s.name("pose"), ctx);
    p.get("intensity_at_1m", cam.intensity_at_1m, 0.0, 1e9);
    p.get("dark_level", cam.dark_level, 0.0, 65535.0);
  }
  {
    TomlSection r(s.table("replay"), s.name("replay"), ctx);
    drivers::ReplayOptions opt;
    r.get("path", opt.path);
    r.get("speed", opt.speed, 0.0, 1000.0);
    if (!opt.path.empty() && opt.path[0] != '/' && !base_dir.empty()) opt.path = base_dir + "/" + opt.path;
    if (cam.spec.backend == "replay") {
      cam.spec.options = opt;
      check_recording(r, opt.path, s);
    }
  }
  {
    TomlSection f(s.table("fake"), s.name("fake"), ctx);
    fakes::Scene scene = read_fake_scene(f, base_dir);
    // The camera's settings drive what it renders.
    scene.timing.frame_rate_hz = st.trigger == drivers::TriggerMode::kFreeRun ? st.frame_rate_hz : cam.clock.rate_hz;
    scene.timing.exposure_us = st.exposure_us;
    if (cam.spec.backend == "fake" && cam.model) fakes::calibrate_target_snr(scene, cfg.codes, cam.model);
    if (cam.spec.backend == "fake" && cam.model)
      cam.spec.options = fakes::FakeCameraOptions{std::make_shared<fakes::SceneModel>(scene, cfg.codes, cam.model)};
  }
  if (cam.model && cam.spec.backend == "fake") {
    st.roi = {0, 0, cam.model->width(), cam.model->height()};
  }
  if (!mask.empty()) {
    if (mask[0] != '/' && !base_dir.empty()) mask = base_dir + "/" + mask;
    MaskImage m;
    if (const std::string err = read_mask_image(mask, m); !err.empty())
      s.error(s.node("mask"), "cannot read mask image '" + mask + "': " + err + " (an 8-bit grey PNG or a PGM, 0 = ignore)");
    else if (cam.model && (m.width != cam.model->width() || m.height != cam.model->height()))
      s.error(s.node("mask"), "mask is " + std::to_string(m.width) + "x" + std::to_string(m.height) +
                                  " but the camera is " + std::to_string(cam.model->width()) + "x" +
                                  std::to_string(cam.model->height()));
    else cam.mask = std::move(m.pixels);
  }
  if (const std::string err = pipeline::validate(cam.detector); !err.empty())
    s.error(s.node("detector"), s.name("detector") + ": " + err);
  for (const CameraConfig& other : cfg.cameras)
    if (other.spec.id == cam.spec.id) s.error(s.node("id"), "camera id " + std::to_string(cam.spec.id) + " is used twice");
  cfg.cameras.push_back(std::move(cam));
}

}  // namespace

const std::string& embedded_default_config() {
  static const std::string text = R"(# Embedded default: one fake camera on a fake 60 Hz clock, watching two drones
# (about 6 m and 14 m away) that blink the seed thesis' L12 codes.
[[camera]]
id = 0
backend = "fake"
[camera.clock]
backend = "fake"
rate_hz = 60
)";
  return text;
}

ConfigResult parse_config(const std::string& text, const std::string& source, const drivers::BackendRegistry* backends) {
  ConfigResult r;
  r.config.source = source;
  TomlContext ctx{source, r.errors, r.warnings};
  toml::table root;
  try {
    root = toml::parse(text, source);
  } catch (const toml::parse_error& e) {
    r.errors.push_back(source + ":" + std::to_string(e.source().begin.line) + ": " + std::string(e.description()));
    return r;
  }
  std::string base_dir;
  if (const std::size_t slash = source.rfind('/'); slash != std::string::npos && source[0] != '<')
    base_dir = source.substr(0, slash);
  DaemonConfig& cfg = r.config;
  TomlSection top(&root, "", ctx);
  {
    TomlSection d(top.table("daemon"), "daemon", ctx);
    d.get("log_level", cfg.log_level);
    static const std::set<std::string> levels{"trace", "debug", "info", "warn", "error", "critical", "off"};
    if (!levels.count(cfg.log_level))
      d.error(d.node("log_level"), "'daemon.log_level' must be one of trace, debug, info, warn, error, critical, off");
    d.get("wait_for_subscriber", cfg.wait_for_subscriber);
    d.get("realtime_priority", cfg.realtime_priority, 0, 99);
  }
  {
    TomlSection n(top.table("network"), "network", ctx);
    NetworkConfig& net = cfg.network;
    n.get("bind", net.bind);
    in_addr a{};
    if (inet_pton(AF_INET, net.bind.c_str(), &a) != 1)
      n.error(n.node("bind"), "'network.bind' must be a numeric IPv4 address (e.g. 0.0.0.0 or 127.0.0.1)");
    n.get("port", net.port, 1, 65535);
    n.get("max_subscribers", net.max_subscribers, 1, 1024);
    n.get("max_lease_ms", net.max_lease_ms, 1000, 3'600'000);
    n.get("default_lease_ms", net.default_lease_ms, 1000, 3'600'000);
    n.get("status_interval_ms", net.status_interval_ms, 100, 60'000);
    n.get("multicast_ttl", net.multicast_ttl, 0, 255);
    if (const toml::array* dests = n.array("static_destinations")) {
      for (std::size_t i = 0; i < dests->size(); ++i) {
        Destination d;
        const auto v = dests->get(i)->value_exact<std::string>();
        if (!v || !parse_destination(*v, d))
          n.error(dests->get(i), "static destination must be \"IPv4:port\" (e.g. \"239.255.60.1:24901\")");
        else net.static_destinations.push_back(d);
      }
    }
    if (net.default_lease_ms > net.max_lease_ms) net.default_lease_ms = net.max_lease_ms;
  }
  {
    TomlSection a(top.table("auth"), "auth", ctx);
    std::string& file = cfg.network.auth_key_file;
    a.get("key_file", file);
    if (!file.empty()) {
      const std::string err = resolve_key_file(file, base_dir);
      protocol::AuthKey key;
      if (!err.empty()) a.error(a.node("key_file"), "'auth.key_file': " + err);
      else if (const std::string e = protocol::load_key_file(file, key); !e.empty())
        a.error(a.node("key_file"), "'auth.key_file': " + e);
      else cfg.network.auth_key = key;
    }
  }
  {
    TomlSection w(top.table("web"), "web", ctx);
    WebConfig& web = cfg.web;
    w.get("enabled", web.enabled);
    w.get("bind", web.bind);
    in_addr a{};
    if (inet_pton(AF_INET, web.bind.c_str(), &a) != 1)
      w.error(w.node("bind"), "'web.bind' must be a numeric IPv4 address (127.0.0.1 keeps the page on this machine)");
    w.get("port", web.port, 0, 65535);  // 0: any free port (the log says which)
    w.get("max_fps", web.max_fps, 0.1, 5.0);
  }
  {
    TomlSection c(top.table("codes"), "codes", ctx);
    std::string file;
    c.get("file", file);
    if (!file.empty()) {
      if (file[0] != '/' && !base_dir.empty()) file = base_dir + "/" + file;
      auto book = pipeline::CodeBook::load(file);
      if (!book.ok()) c.error(c.node("file"), book.error);
      else {
        cfg.codes = std::move(book.book);
        cfg.codes_source = file;
      }
    }
    c.get("ids_per_target", cfg.ids_per_target, 1, 1000);
  }
  {
    TomlSection d(top.table("decoder"), "decoder", ctx);
    d.get("max_mismatches", cfg.decoder.max_mismatches, 0, pipeline::kMaxCodeLength);
    d.get("min_margin", cfg.decoder.min_margin, 0, pipeline::kMaxCodeLength);
    d.get("min_known", cfg.decoder.min_known, -1, pipeline::kMaxCodeLength);
  }
  {
    TomlSection t(top.table("tracker"), "tracker", ctx);
    t.get("gate_px", cfg.tracker.gate_px, 0.5, 200.0);
    t.get("gate_growth_px", cfg.tracker.gate_growth_px, 0.0, 50.0);
    t.get("max_missed", cfg.tracker.max_missed, 0, 1000);
    t.get("position_gain", cfg.tracker.position_gain, 0.0, 1.0);
    t.get("velocity_gain", cfg.tracker.velocity_gain, 0.0, 1.0);
    t.get("hold_frames", cfg.tracker.hold_frames, -1, 10000);
    t.get("merge_px", cfg.tracker.merge_px, 0.0, 50.0);
    t.get("min_level_ratio", cfg.tracker.min_level_ratio, 0.0, 1.0);
    t.get("id_false_alarm", cfg.tracker.id_false_alarm, 1e-12, 0.5);
    t.retired("confirm_frames",
              "a new ID's evidence is set by 'tracker.id_false_alarm' (pipeline/tracker.hpp; docs/bench.md, "
              "\"A new ID's evidence from a stated false-alarm rate\")");
    t.get("confirm_frames_noisy", cfg.tracker.confirm_frames_noisy, 1, 64);
    t.get("noisy_frames", cfg.tracker.noisy_frames, 1, 100000);
    t.get("noisy_memory_frames", cfg.tracker.noisy_memory_frames, 0, 10'000'000);
    t.get("hold_mismatches", cfg.tracker.hold_mismatches, 0, 8);
    t.get("soft_snr", cfg.tracker.soft_snr, 0.0, 100.0);
    t.get("echo_px", cfg.tracker.echo_px, 0.0, 50.0);
    t.get("min_contrast_snr", cfg.tracker.min_contrast_snr, 0.0, 100.0);
  }
  {
    TomlSection p(top.table("pose"), "pose", ctx);
    read_pose(p, cfg);
  }
  {
    TomlSection c(top.table("com"), "com", ctx);
    pipeline::ComParams& com = cfg.com;
    c.get("enabled", com.enabled);
    // UVDAR's bit lasts this many camera frames (60 fps / 20 bit/s); a run of samples is
    // rounded to bits by it, so below 1 a bit would be shorter than a frame.
    c.get("uvdar_frames_per_bit", com.uvdar_frames_per_bit, 1.0, 100.0);
    c.get("group_radius_px", com.group_radius_px, 0.0, 1000.0);
    c.get("interleave_hold_frames", com.interleave_hold_frames, 1, 10'000'000);
    com.ids_per_target = cfg.ids_per_target;
  }
  if (const toml::array* cams = top.array("camera")) {
    for (std::size_t i = 0; i < cams->size(); ++i) {
      const toml::table* t = cams->get(i)->as_table();
      if (!t) r.errors.push_back(ctx.where(cams->get(i)) + "each [[camera]] must be a table");
      else read_camera(t, i, ctx, cfg, base_dir, backends);
    }
  }
  if (cfg.cameras.empty())
    r.errors.push_back(source + ": no [[camera]] configured: add one (backend = \"fake\", \"replay\" or \"none\")");
  return r;
}

ConfigResult load_config(const std::string& path, const drivers::BackendRegistry* backends) {
  if (path.empty()) return parse_config(embedded_default_config(), "<embedded default>", backends);
  std::string text;
  if (!drivers::read_text_file(path, text)) {
    ConfigResult r;
    r.errors.push_back(path + ": cannot open the config file (check the path given to --config)");
    return r;
  }
  return parse_config(text, path, backends);
}

}  // namespace uvdar::daemon
