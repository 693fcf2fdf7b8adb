#include "fakes/scenario.hpp"

#include "pipeline/target_geometry.hpp"

#include <fstream>
#include <sstream>

namespace uvdar::fakes {

namespace {

void read_vec3(drivers::TomlSection& s, const char* key, Eigen::Vector3d& out, double limit) {
  std::array<double, 3> v{};
  if (s.get_numbers(key, v, -limit, limit)) out = {v[0], v[1], v[2]};
}
void read_vec2(drivers::TomlSection& s, const char* key, Eigen::Vector2d& out, double limit) {
  std::array<double, 2> v{};
  if (s.get_numbers(key, v, -limit, limit)) out = {v[0], v[1]};
}

// `key = [[a, b, ...], ...]`: rows of N finite numbers in [lo, hi]; errors name the row's line.
// False when there was an error (an absent key is none).
template <std::size_t N>
bool read_rows(drivers::TomlSection& t, const char* key, std::vector<std::array<double, N>>& out, double lo, double hi,
               const char* shape) {
  const toml::array* a = t.array(key);
  if (!a) return !t.node(key);
  bool ok = true;
  for (std::size_t i = 0; i < a->size(); ++i) {
    const toml::array* row = a->get(i)->as_array();
    std::array<double, N> v{};
    bool good = row && row->size() == N;
    for (std::size_t k = 0; good && k < N; ++k) {
      const auto x = row->get(k)->value<double>();
      good = x && *x >= lo && *x <= hi;  // NaN and inf fail here
      if (good) v[k] = *x;
    }
    if (!good) {
      t.error(a->get(i), "'" + t.name(key) + "[" + std::to_string(i) + "]' must be " + shape + ", finite, in [" +
                             std::to_string(int(lo)) + ", " + std::to_string(int(hi)) + "]");
      ok = false;
    } else {
      out.push_back(v);
    }
  }
  return ok;
}

// Occlusions (Transmitter::occlusions): occluded = [[from_s, to_s], ...] in time order, and
// optionally reappear_shift_m = [[dx, dy, dz], ...], where it reappears, one per interval.
void read_occlusions(drivers::TomlSection& t, Transmitter& tx) {
  std::vector<std::array<double, 2>> spans;
  std::vector<std::array<double, 3>> shifts;
  const bool spans_ok = read_rows(t, "occluded", spans, 0.0, 1e6, "[from_s, to_s]");
  const bool shifts_ok = read_rows(t, "reappear_shift_m", shifts, -1000.0, 1000.0, "[dx, dy, dz] in metres");
  if (!spans_ok || !shifts_ok) return;
  if (!shifts.empty() && shifts.size() != spans.size()) {
    t.error(t.node("reappear_shift_m"), "'" + t.name("reappear_shift_m") + "' must have one [dx, dy, dz] per interval of '" +
                                            t.name("occluded") + "' (" + std::to_string(spans.size()) + ")");
    return;
  }
  for (std::size_t i = 0; i < spans.size(); ++i) {
    const double prev_end = tx.occlusions.empty() ? 0.0 : tx.occlusions.back().to_s;
    if (spans[i][1] < spans[i][0] || (i > 0 && spans[i][0] < prev_end)) {
      t.error(t.array("occluded")->get(i), "'" + t.name("occluded") + "[" + std::to_string(i) +
                                               "]' must be [from_s, to_s] with from_s <= to_s, after the interval before it");
      tx.occlusions.clear();
      return;
    }
    Occlusion o;
    o.from_s = spans[i][0];
    o.to_s = spans[i][1];
    if (!shifts.empty()) o.shift_m = {shifts[i][0], shifts[i][1], shifts[i][2]};
    tx.occlusions.push_back(o);
  }
}

void read_transmitter(drivers::TomlSection& t, TransmitterSpec& spec) {
  t.get("stepped", spec.stepped);
  t.get("distance_m", spec.distance_m, 0.3, 1000.0);
  t.get("lateral_m", spec.lateral_m, -1000.0, 1000.0);
  t.get("height_m", spec.height_m, -1000.0, 1000.0);
  t.get("heading_deg", spec.heading_deg, -360.0, 360.0);
  t.get("heading_rate_deg_s", spec.tx.heading_rate_deg_s, -3600.0, 3600.0);
  read_vec3(t, "velocity", spec.tx.velocity, 1000.0);
  read_occlusions(t, spec.tx);
  // Approach and retreat: range_rate_m_s along the line of sight, bouncing within range_limits_m.
  t.get("range_rate_m_s", spec.tx.range_rate_m_s, -1000.0, 1000.0);
  std::array<double, 2> limits{};
  if (t.get_numbers("range_limits_m", limits, 0.3, 1e4)) {
    if (limits[0] >= limits[1]) t.error(t.node("range_limits_m"), "'" + t.name("range_limits_m") + "' must be [near, far] with near < far");
    else spec.tx.range_near_m = limits[0], spec.tx.range_far_m = limits[1];
  } else if (spec.tx.range_rate_m_s != 0 && !t.node("range_limits_m")) {
    t.error(t.node("range_rate_m_s"), "'" + t.name("range_rate_m_s") + "' needs range_limits_m = [near, far]");
  }
  std::array<double, 4> sig{};
  if (t.get_numbers("signals", sig, -1.0, 1e6))
    for (std::size_t i = 0; i < 4; ++i) spec.tx.arm_signals[i] = int(sig[i]);
  t.get("clock_ppm", spec.tx.clock_ppm, -1e5, 1e5);
  t.get("clock_phase_bits", spec.tx.clock_phase_bits, -1e6, 1e6);
  t.get("brightness", spec.tx.brightness, 0.0, 1000.0);
  t.get("target_snr", spec.tx.target_snr, 0.0, 1e5);
  // Messages (docs/com.md): "none" (the ID codes only), "uvdar" (UVDAR-COM: the LEDs send
  // UVDAR's frames instead of the codes) or "ours" (data periods between code periods).
  if (const toml::node* n = t.node("message_framing")) {
    std::string f;
    t.get("message_framing", f);
    if (f == "none") spec.tx.message_framing = MessageFraming::kNone;
    else if (f == "uvdar") spec.tx.message_framing = MessageFraming::kUvdar;
    else if (f == "ours") spec.tx.message_framing = MessageFraming::kOurs;
    else t.error(n, "'" + t.name("message_framing") + "' must be \"none\", \"uvdar\" or \"ours\"");
  }
  t.get("message_count", spec.tx.message_count, 1, 10000);
  t.get("message_payload_bytes", spec.tx.message_payload_bytes, 0, 8);
  t.get("message_sender", spec.tx.message_sender, 0, 65535);
  t.get("uvdar_bit_rate_hz", spec.tx.uvdar_bit_rate_hz, 0.1, 10000.0);
}

}  // namespace

void read_scene_body(drivers::TomlSection& s, Scenario& sc) {
  Scene& scene = sc.scene;
  s.get("peak_at_1m", scene.peak_at_1m, 0.0, 1e9);
  s.get("seed", scene.seed, 0, 0xffffffffLL);
  s.get("receiver_yaw_rate_deg_s", scene.receiver_yaw_rate_deg_s, -3600.0, 3600.0);
  {
    drivers::TomlSection t(s.table("timing"), s.name("timing"), s.ctx());
    t.get("frame_rate_hz", scene.timing.frame_rate_hz, 0.1, 10000.0);
    t.get("exposure_us", scene.timing.exposure_us, 1.0, 1e6);
    t.get("exposure_delay_us", scene.timing.exposure_delay_us, 0.0, 1e6);
    t.get("trigger_jitter_us", scene.timing.trigger_jitter_us, 0.0, 1e5);
    t.get("missed_trigger_probability", scene.timing.missed_trigger_probability, 0.0, 1.0);
    t.get("frame_drop_probability", scene.timing.frame_drop_probability, 0.0, 1.0);
  }
  {
    drivers::TomlSection b(s.table("background"), s.name("background"), s.ctx());
    Background& bg = scene.background;
    b.get("level", bg.level, 0.0, 255.0);
    b.get("clutter_amplitude", bg.clutter_amplitude, 0.0, 255.0);
    b.get("clutter_scale_px", bg.clutter_scale_px, 1.0, 1e5);
    b.get("clutter_speed_px_s", bg.clutter_speed_px_s, -1e4, 1e4);
    b.get("sun", bg.sun);
    read_vec2(b, "sun_pixel", bg.sun_pixel, 1e5);
    b.get("sun_radius_px", bg.sun_radius_px, 0.0, 1e4);
    b.get("halo_amplitude", bg.halo_amplitude, 0.0, 1000.0);
    b.get("halo_sigma_px", bg.halo_sigma_px, 0.1, 1e4);
  }
  {
    drivers::TomlSection n(s.table("sensor"), s.name("sensor"), s.ctx());
    Sensor& se = scene.sensor;
    n.get("read_noise", se.read_noise, 0.0, 100.0);
    n.get("shot_gain", se.shot_gain, 0.0, 100.0);
    n.get("row_noise", se.row_noise, 0.0, 100.0);
    n.get("fixed_pattern", se.fixed_pattern, 0.0, 100.0);
    n.get("psf_sigma_px", se.psf_sigma_px, 0.1, 50.0);
    n.get("bloom_fraction", se.bloom_fraction, 0.0, 1.0);
    n.get("bloom_sigma_px", se.bloom_sigma_px, 0.1, 100.0);
  }
  if (const toml::array* txs = s.array("transmitter")) {
    sc.transmitters.clear();
    for (std::size_t i = 0; i < txs->size(); ++i) {
      const toml::table* t = txs->get(i)->as_table();
      if (!t) {
        s.error(txs->get(i), "each [[" + s.name("transmitter") + "]] must be a table");
        continue;
      }
      drivers::TomlSection ts(t, s.name("transmitter[" + std::to_string(i) + "]"), s.ctx());
      TransmitterSpec spec;
      read_transmitter(ts, spec);
      if (spec.stepped && sc.steps_m.empty())
        ts.error(ts.node("stepped"), "'stepped' needs steps_m at the top of the scenario");
      sc.transmitters.push_back(spec);
    }
  }
  if (const toml::array* gl = s.array("glint")) {
    scene.glints.clear();
    for (std::size_t i = 0; i < gl->size(); ++i) {
      const toml::table* t = gl->get(i)->as_table();
      if (!t) continue;
      drivers::TomlSection g(t, s.name("glint[" + std::to_string(i) + "]"), s.ctx());
      Glint glint;
      read_vec2(g, "pixel", glint.pixel, 1e5);
      read_vec2(g, "velocity_px_s", glint.velocity_px_s, 1e5);
      g.get("peak", glint.peak, 0.0, 1e6);
      g.get("sigma_px", glint.sigma_px, 0.1, 50.0);
      g.get("on_probability", glint.on_probability, 0.0, 1.0);
      scene.glints.push_back(glint);
    }
  }
}

Scene Scenario::build(bool short_run) const {
  Scene s = scene;
  s.transmitters.clear();
  const double fps = scene.timing.frame_rate_hz;
  const int per_step = short_run ? short_frames_per_step : frames_per_step;
  for (const TransmitterSpec& spec : transmitters) {
    Transmitter tx = spec.tx;
    tx.path.clear();
    if (spec.stepped) {
      for (std::size_t i = 0; i < steps_m.size(); ++i) {
        const double t0 = double(i) * per_step / fps, t1 = double(i + 1) * per_step / fps;
        const Eigen::Vector3d p(spec.lateral_m, spec.height_m, steps_m[i]);
        tx.path.push_back({t0, p, spec.heading_deg});
        tx.path.push_back({t1 - 1e-6, p, spec.heading_deg});  // hold, then jump to the next step
      }
    } else {
      tx.path.push_back({0, {spec.lateral_m, spec.height_m, spec.distance_m}, spec.heading_deg});
    }
    s.transmitters.push_back(tx);
  }
  return s;
}

int Scenario::total_frames(bool short_run) const {
  if (steps_m.empty()) return short_run ? std::min(frames, short_frames_per_step) : frames;
  return int(steps_m.size()) * (short_run ? short_frames_per_step : frames_per_step);
}

int Scenario::step_of(std::uint64_t seq, bool short_run) const {
  if (steps_m.empty()) return 0;
  const int per_step = short_run ? short_frames_per_step : frames_per_step;
  return std::min(int(steps_m.size()) - 1, int(seq / std::uint64_t(per_step)));
}

double Scenario::nominal_distance(std::size_t tx, int step) const {
  const TransmitterSpec& spec = transmitters[tx];
  if (spec.stepped && !steps_m.empty()) return steps_m[std::size_t(step)];
  return std::hypot(spec.distance_m, std::hypot(spec.lateral_m, spec.height_m));
}

ScenarioResult parse_scenario(const std::string& text, const std::string& source) {
  ScenarioResult r;
  drivers::TomlContext ctx{source, r.errors, r.warnings};
  toml::table root;
  try {
    root = toml::parse(text, source);
  } catch (const toml::parse_error& e) {
    r.errors.push_back(source + ":" + std::to_string(e.source().begin.line) + ": " + std::string(e.description()));
    return r;
  }
  Scenario& sc = r.scenario;
  std::string stem = source.substr(source.rfind('/') + 1);
  sc.name = stem.substr(0, stem.rfind('.'));
  {
    drivers::TomlSection s(&root, "", ctx);
    s.get("title", sc.title);
    s.get("reference", sc.reference);
    if (const toml::array* steps = s.array("steps_m"))
      for (std::size_t i = 0; i < steps->size(); ++i) {
        const auto v = steps->get(i)->value<double>();
        if (!v || !(*v > 0 && *v <= 1e4)) s.error(steps->get(i), "steps_m must hold positive distances in metres (finite, at most 10 km)");
        else sc.steps_m.push_back(*v);
      }
    s.get("frames_per_step", sc.frames_per_step, 1, 10'000'000);
    s.get("short_frames_per_step", sc.short_frames_per_step, 1, 10'000'000);
    s.get("frames", sc.frames, 1, 100'000'000);
    s.get("ids_per_target", sc.ids_per_target, 1, pipeline::kMaxLocalIds);
    std::array<double, 2> ev{};
    if (s.get_numbers("exposure_variants_us", ev, 1.0, 1e5)) {
      if (ev[0] > ev[1]) s.error(s.node("exposure_variants_us"), "exposure_variants_us must be [min, max] with min <= max");
      else {
        sc.exposure_variants_min_us = ev[0];
        sc.exposure_variants_max_us = ev[1];
      }
    }
    read_scene_body(s, sc);
  }
  if (sc.transmitters.empty()) r.errors.push_back(source + ": no [[transmitter]]");
  return r;
}

ScenarioResult load_scenario(const std::string& path) {
  std::string text;
  if (!drivers::read_text_file(path, text)) {
    ScenarioResult r;
    r.errors.push_back(path + ": cannot open the scenario file");
    return r;
  }
  return parse_scenario(text, path);
}

}  // namespace uvdar::fakes
