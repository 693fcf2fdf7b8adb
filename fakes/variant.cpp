#include "fakes/variant.hpp"

#include <algorithm>
#include <cmath>
#include <cstdio>

#include "fakes/psf.hpp"

namespace uvdar::fakes {

namespace {

// Draws of one family: its own hash stream, so adding a draw to one family never shifts
// what another family draws for the same seed.
class Draw {
 public:
  Draw(std::uint64_t seed, std::uint64_t family) : seed_(seed), stream_(0x56415200u + family) {}
  double uniform(double lo, double hi) { return lo + (hi - lo) * hash_uniform(seed_, stream_, n_++); }
  double log_uniform(double lo, double hi) { return std::exp(uniform(std::log(lo), std::log(hi))); }
  double sign() { return uniform(0, 1) < 0.5 ? -1 : 1; }
  int pick(int n) { return std::min(n - 1, int(uniform(0, n))); }

 private:
  std::uint64_t seed_, stream_, n_ = 0;
};

enum Family : std::uint64_t { kPsf = 1, kNoise, kBackground, kLedBoard, kClock, kExposure, kSeed };

std::string format(const char* f, double a = 0, double b = 0, double c = 0, double d = 0) {
  char buf[200];
  std::snprintf(buf, sizeof buf, f, a, b, c, d);
  return buf;
}

// The lens. psf_gain keeps the light in the 3x3 window at an LED what the scene's own lens
// gives, so the thesis' calibration (and with it what a distance means) holds for every PSF.
std::string draw_psf(Sensor& s, Draw d) {
  const double reference = psf_window_sum(s);
  std::string what;
  switch (d.pick(4)) {
    case 0:  // a focused lens, sharper or softer than nominal, with its filter's scatter
      s.psf = PsfKind::kGaussian;
      s.psf_sigma_px = d.uniform(0.6, 1.2);
      s.bloom_fraction = d.uniform(0.005, 0.03);
      s.bloom_sigma_px = d.uniform(2.0, 3.5);
      what = format("psf: Gaussian sigma %.2f px, bloom %.3f at %.1f px", s.psf_sigma_px, s.bloom_fraction, s.bloom_sigma_px);
      break;
    case 1:  // focus set elsewhere than the LEDs
      s.psf = PsfKind::kDefocusDisc;
      s.psf_disc_radius_px = d.uniform(1.0, 2.2);
      what = format("psf: defocus disc radius %.2f px", s.psf_disc_radius_px);
      break;
    case 2:  // fisheye off-axis aberration
      s.psf = PsfKind::kComatic;
      s.psf_sigma_px = d.uniform(0.7, 0.95);
      s.psf_coma = d.uniform(0.5, 1.5);
      s.psf_coma_tail_px = d.uniform(1.0, 3.0);
      what = format("psf: comatic sigma %.2f px, radial stretch %.2f and tail %.1f px at the corner", s.psf_sigma_px,
                    s.psf_coma, s.psf_coma_tail_px);
      break;
    default:  // dirty or fogged front element
      s.psf = PsfKind::kHalo;
      s.psf_sigma_px = d.uniform(0.7, 1.0);
      s.bloom_fraction = d.uniform(0.03, 0.12);
      s.bloom_sigma_px = d.uniform(2.0, 6.0);
      what = format("psf: halo, core sigma %.2f px, exponential halo %.3f over %.1f px", s.psf_sigma_px, s.bloom_fraction,
                    s.bloom_sigma_px);
      break;
  }
  s.psf_gain = reference / psf_window_sum(s);
  return what + format(" (gain %.2f)", s.psf_gain);
}

// The sensor: read noise anywhere in 1-6 DN, and one kind of structured noise on top.
std::string draw_noise(Sensor& s, Draw d) {
  s.read_noise = d.log_uniform(1.0, 6.0);
  s.shot_gain = d.uniform(0.05, 0.12);
  s.row_noise = d.uniform(0.2, 0.6);
  s.column_noise = 0;
  s.fixed_pattern = d.uniform(0.4, 1.0);
  s.hot_pixel_fraction = 0;
  std::string what;
  switch (d.pick(4)) {
    case 0:
      what = format("plain (shot gain %.2f, row %.2f, fixed pattern %.2f)", s.shot_gain, s.row_noise, s.fixed_pattern);
      break;
    case 1:  // high conversion gain: few electrons per grey level, shot noise dominates bright pixels
      s.shot_gain = d.uniform(0.15, 0.4);
      what = format("shot-limited (gain %.2f)", s.shot_gain);
      break;
    case 2:  // row and column amplifier noise (CMOS banding)
      s.row_noise = d.uniform(0.8, 2.0);
      s.column_noise = d.uniform(0.5, 2.5);
      what = format("banding (row %.2f per frame, column %.2f fixed)", s.row_noise, s.column_noise);
      break;
    default:  // dark-signal non-uniformity of a warm sensor, with hot pixels
      s.fixed_pattern = d.uniform(1.2, 3.0);
      s.hot_pixel_fraction = d.log_uniform(1e-4, 6e-4);
      s.hot_pixel_peak = d.uniform(30, 150);
      what = format("fixed pattern %.2f, hot pixels %.5f of ~%.0f DN", s.fixed_pattern, s.hot_pixel_fraction,
                    s.hot_pixel_peak);
      break;
  }
  return format("noise: read %.2f DN, ", s.read_noise) + what;
}

// The sky behind the transmitters, on top of the scenario's own (its sun and clutter stay).
std::string draw_background(Background& b, Draw d) {
  switch (d.pick(4)) {
    case 0:
      return "background: the scenario's own";
    case 1:  // sky brighter towards the sun, filter vignetting
      b.gradient_dn = d.uniform(5, 25);
      b.gradient_angle_deg = d.uniform(0, 360);
      return format("background: gradient %.1f DN across, rising towards %.0f deg", b.gradient_dn, b.gradient_angle_deg);
    case 2:  // clouds, vegetation, roofs
      b.texture_amplitude = d.uniform(3, 12);
      b.texture_scale_px = d.log_uniform(6, 40);
      return format("background: texture %.1f DN at %.0f px", b.texture_amplitude, b.texture_scale_px);
    default:  // the ground below a tilted horizon (the receiver banks)
      b.horizon = true;
      b.horizon_row_fraction = d.uniform(0.35, 0.75);
      b.horizon_tilt_deg = d.uniform(-15, 15);
      b.ground_level = d.uniform(8, 30);
      b.ground_texture = d.uniform(2, 8);
      return format("background: horizon at %.2f of the height, tilt %.1f deg, ground +%.1f DN, texture %.1f",
                    b.horizon_row_fraction, b.horizon_tilt_deg, b.ground_level, b.ground_texture);
  }
}

// Each transmitter's frame size and LED lens: other airframes, other LED optics. The on-axis
// intensity (the calibration) is the same for every pattern.
std::string draw_led_boards(std::vector<Transmitter>& txs, Draw d) {
  std::string what = "LED boards:";
  for (Transmitter& tx : txs) {
    tx.arm_half_span_m = kArmHalfSpan * d.uniform(0.75, 1.3);
    tx.emission_exponent = d.log_uniform(0.7, 1.5);
    what += format(" [arm %.3f m, cos^%.2f]", tx.arm_half_span_m, tx.emission_exponent);
  }
  return what;
}

// Clocks: each transmitter's RC oscillator and the receiver's trigger, one kind of fault on
// top of the scenario's (which stays as the floor). Bit phases are always redrawn: where a
// bit edge falls in the exposure is chance in flight.
std::string draw_clocks(Scene& s, Draw d, int code_length) {
  for (Transmitter& tx : s.transmitters) tx.clock_phase_bits = d.uniform(0, code_length);
  switch (d.pick(4)) {
    case 0:  // good oscillators
      for (Transmitter& tx : s.transmitters) tx.clock_ppm += d.uniform(-300, 300);
      return "clocks: steady (+-300 ppm), phases redrawn";
    case 1: {  // RC oscillators off nominal and wandering with temperature
      std::string what = "clocks: drift";
      for (Transmitter& tx : s.transmitters) {
        tx.clock_ppm += d.sign() * d.uniform(1000, 6000);
        tx.clock_wander_ppm = d.uniform(200, 1500);
        tx.clock_wander_period_s = d.uniform(10, 60);
        what += format(" [%+.0f ppm, wander %.0f ppm / %.0f s]", tx.clock_ppm, tx.clock_wander_ppm, tx.clock_wander_period_s);
      }
      return what;
    }
    case 2:  // trigger latency jitter (a loaded flight computer, USB)
      s.timing.trigger_jitter_us = std::max(s.timing.trigger_jitter_us, d.uniform(50, 300));
      return format("clocks: trigger jitter %.0f us", s.timing.trigger_jitter_us);
    default:  // missed triggers and dropped frames
      s.timing.missed_trigger_probability = std::max(s.timing.missed_trigger_probability, d.uniform(0.005, 0.03));
      s.timing.frame_drop_probability = std::max(s.timing.frame_drop_probability, d.uniform(0, 0.005));
      return format("clocks: missed triggers %.3f, dropped frames %.4f", s.timing.missed_trigger_probability,
                    s.timing.frame_drop_probability);
  }
}

// Exposure, where the scenario allows a range: the LEDs scale with it (scene.cpp) and so does
// the scene's own sky radiance, which the scenario states at its nominal exposure.
std::string draw_exposure(Scene& s, Draw d, const VariantOptions& opt) {
  if (!(opt.exposure_max_us > opt.exposure_min_us && opt.exposure_min_us > 0))
    return format("exposure: %.0f us (the scenario's)", s.timing.exposure_us);
  const double e = d.log_uniform(opt.exposure_min_us, opt.exposure_max_us), k = e / s.timing.exposure_us;
  s.timing.exposure_us = e;
  Background& b = s.background;
  for (double* v : {&b.level, &b.clutter_amplitude, &b.halo_amplitude, &b.gradient_dn, &b.texture_amplitude,
                    &b.ground_level, &b.ground_texture})
    *v *= k;
  for (Glint& g : s.glints) g.peak *= k;
  return format("exposure: %.0f us (sky and glints x%.2f)", e, k);
}

}  // namespace

std::vector<std::string> apply_variant(Scene& scene, std::uint64_t seed, const VariantOptions& opt) {
  if (seed == 0) return {"nominal: the scenario as written"};
  std::vector<std::string> out;
  out.push_back(draw_psf(scene.sensor, Draw(seed, kPsf)));
  out.push_back(draw_noise(scene.sensor, Draw(seed, kNoise)));
  out.push_back(draw_background(scene.background, Draw(seed, kBackground)));
  out.push_back(draw_led_boards(scene.transmitters, Draw(seed, kLedBoard)));
  out.push_back(draw_clocks(scene, Draw(seed, kClock), opt.code_length));
  out.push_back(draw_exposure(scene, Draw(seed, kExposure), opt));  // last: scales what the others drew
  // Another noise realisation too: the scene seed drives every per-frame random draw.
  scene.seed = std::uint32_t(hash_uniform(scene.seed, 0x56415200u + kSeed, seed) * 4294967296.0);
  return out;
}

}  // namespace uvdar::fakes
