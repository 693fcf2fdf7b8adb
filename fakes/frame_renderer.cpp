#include "fakes/frame_renderer.hpp"

#include "fakes/psf.hpp"

#include <algorithm>
#include <array>
#include <cmath>
#include <random>

namespace uvdar::fakes {

namespace {
constexpr std::size_t kNormalTable = 1 << 20;  // power of two
constexpr std::uint64_t kNoiseStream = 21, kRowStream = 22, kGlintStream = 23;
constexpr std::uint64_t kColumnStream = 24, kHotStream = 25, kTextureStream = 26, kGroundStream = 27;
constexpr int kClutterMargin = 1024;
}  // namespace

FrameRenderer::FrameRenderer(std::shared_ptr<const SceneModel> scene)
    : scene_(std::move(scene)), w_(scene_->model().width()), h_(scene_->model().height()) {
  const Scene& s = scene_->scene();
  const Background& bg = s.background;
  clutter_w_ = bg.clutter_speed_px_s != 0 ? w_ + kClutterMargin : w_;
  base_.assign(std::size_t(w_) * h_, float(bg.level));
  clutter_.assign(std::size_t(clutter_w_) * h_, 0.f);
  work_.resize(base_.size());
  row_offset_.resize(std::size_t(h_));
  normal_table_.resize(kNormalTable);
  std::mt19937 rng(s.seed);
  std::normal_distribution<float> n01(0.f, 1.f);
  for (float& v : normal_table_) v = n01(rng);
  // Fixed pattern noise: a per-pixel offset that never changes for this camera.
  for (float& v : base_) v += float(s.sensor.fixed_pattern) * n01(rng);
  if (bg.sun) {
    for (int y = 0; y < h_; ++y)
      for (int x = 0; x < w_; ++x) {
        const double r = std::hypot(x - bg.sun_pixel.x(), y - bg.sun_pixel.y());
        float& p = base_[std::size_t(y) * w_ + x];
        if (r <= bg.sun_radius_px) p = 400.f;  // saturates whatever else is added
        else p += float(bg.halo_amplitude * std::exp(-(r - bg.sun_radius_px) * (r - bg.sun_radius_px) /
                                                     (2 * bg.halo_sigma_px * bg.halo_sigma_px)));
      }
  }
  if (bg.clutter_amplitude > 0) {
    // Sum of a few random low-frequency waves: terrain-like, smooth at the LED scale.
    std::uniform_real_distribution<double> ang(0, 2 * M_PI), jit(0.6, 1.6);
    struct Wave { double kx, ky, phase, amp; };
    std::vector<Wave> waves;
    for (int k = 0; k < 6; ++k) {
      const double a = ang(rng), scale = bg.clutter_scale_px * jit(rng);
      waves.push_back({std::cos(a) / scale, std::sin(a) / scale, ang(rng), 1.0 / 6.0});
    }
    for (int y = 0; y < h_; ++y)
      for (int x = 0; x < clutter_w_; ++x) {
        double v = 0;
        for (const Wave& wv : waves) v += wv.amp * std::sin(2 * M_PI * (wv.kx * x + wv.ky * y) + wv.phase);
        clutter_[std::size_t(y) * clutter_w_ + x] = float(bg.clutter_amplitude * (0.5 + v));
      }
  }
  add_variant_layers();
}

namespace {
// A band-limited random texture in [-1, 1]: 12 waves of random direction and phase, their
// wavelengths spread around `scale_px`. Deterministic from (seed, stream).
struct Texture {
  struct Wave { double kx, ky, phase; };
  std::array<Wave, 12> waves{};
  Texture(std::uint64_t seed, std::uint64_t stream, double scale_px) {
    for (std::size_t k = 0; k < waves.size(); ++k) {
      const double a = 2 * M_PI * hash_uniform(seed, stream, 3 * k);
      const double l = scale_px * (0.5 + hash_uniform(seed, stream, 3 * k + 1));
      waves[k] = {std::cos(a) / l, std::sin(a) / l, 2 * M_PI * hash_uniform(seed, stream, 3 * k + 2)};
    }
  }
  [[nodiscard]] double at(double x, double y) const {
    double v = 0;
    for (const Wave& w : waves) v += std::sin(2 * M_PI * (w.kx * x + w.ky * y) + w.phase);
    return v / (3.0 * std::sqrt(0.5 * double(waves.size())));
  }
};
}  // namespace

void FrameRenderer::add_variant_layers() {
  // The variant families of fakes/variant.cpp; each is off (0) in the nominal scenes, so these
  // loops leave a nominal frame as it was.
  const Scene& s = scene_->scene();
  const Background& bg = s.background;
  const Sensor& se = s.sensor;
  const std::uint64_t seed = s.seed;
  if (bg.gradient_dn != 0) {
    // Sky brightening towards the sun, vignetting of the UV filter.
    const double a = bg.gradient_angle_deg * M_PI / 180, ca = std::cos(a), sa = std::sin(a);
    const double span = std::abs(ca) * (w_ - 1) + std::abs(sa) * (h_ - 1);
    for (int y = 0; y < h_; ++y)
      for (int x = 0; x < w_; ++x) {
        const double u = ((x - 0.5 * (w_ - 1)) * ca + (y - 0.5 * (h_ - 1)) * sa) / span + 0.5;  // 0..1
        base_[std::size_t(y) * w_ + x] += float(bg.gradient_dn * u);
      }
  }
  if (bg.texture_amplitude > 0) {
    // Clouds, vegetation, roofs: texture at tens of pixels, not a flat sky.
    const Texture tex(seed, kTextureStream, bg.texture_scale_px);
    for (int y = 0; y < h_; ++y)
      for (int x = 0; x < w_; ++x) base_[std::size_t(y) * w_ + x] += float(bg.texture_amplitude * std::max(0.0, 0.5 + 0.5 * tex.at(x, y)));
  }
  if (bg.horizon) {
    // Ground below a tilted horizon: a step of ground_level, blurred over about a pixel by
    // the optics, with its own texture.
    const double a = bg.horizon_tilt_deg * M_PI / 180, na = std::cos(a), nb = -std::sin(a);
    const double x0 = 0.5 * w_, y0 = bg.horizon_row_fraction * h_;
    const Texture tex(seed, kGroundStream, 12.0);
    for (int y = 0; y < h_; ++y)
      for (int x = 0; x < w_; ++x) {
        const double d = (y - y0) * na + (x - x0) * nb;  // > 0 below the line
        const double g = 1.0 / (1.0 + std::exp(-d / 0.7));
        base_[std::size_t(y) * w_ + x] += float(g * (bg.ground_level + bg.ground_texture * tex.at(x, y)));
      }
  }
  if (se.column_noise > 0) {
    // Column amplifiers of a CMOS sensor: each column has its own fixed offset.
    for (int x = 0; x < w_; ++x) {
      const float off = float(se.column_noise * hash_gaussian(seed, kColumnStream, std::uint64_t(x)));
      for (int y = 0; y < h_; ++y) base_[std::size_t(y) * w_ + x] += off;
    }
  }
  if (se.hot_pixel_fraction > 0) {
    // Hot pixels: a few pixels with a large dark current, steady points that never blink.
    for (std::size_t i = 0; i < base_.size(); ++i)
      if (hash_uniform(seed, kHotStream, 2 * i) < se.hot_pixel_fraction)
        base_[i] += float(se.hot_pixel_peak * (0.3 + 1.4 * hash_uniform(seed, kHotStream, 2 * i + 1)));
  }
}

void FrameRenderer::add_psf(double cx, double cy, double amplitude) {
  const Sensor& se = scene_->scene().sensor;
  if (se.psf == PsfKind::kGaussian) {  // the nominal path, as it always was
    add_spot(cx, cy, amplitude, se.psf_sigma_px);
    if (se.bloom_fraction > 0) add_spot(cx, cy, amplitude * se.bloom_fraction, se.bloom_sigma_px);
    return;
  }
  if (amplitude <= 0) return;
  const LensPosition at = lens_position(cx, cy, w_, h_);
  const int reach = int(std::ceil(psf_reach(se, amplitude, at)));
  const int x0 = std::max(0, int(cx) - reach), x1 = std::min(w_ - 1, int(cx) + reach);
  const int y0 = std::max(0, int(cy) - reach), y1 = std::min(h_ - 1, int(cy) + reach);
  for (int y = y0; y <= y1; ++y) {
    float* row = work_.data() + std::size_t(y) * w_;
    for (int x = x0; x <= x1; ++x) row[x] += float(amplitude * psf_value(se, x - cx, y - cy, at));
  }
}

void FrameRenderer::add_spot(double cx, double cy, double amplitude, double sigma) {
  if (amplitude <= 0) return;
  // Out to where the tail is below a tenth of a grey level.
  const double reach = sigma * std::sqrt(2 * std::log(std::max(amplitude, 1.0) * 10));
  const int r = int(std::ceil(reach));
  const double inv2s2 = 1.0 / (2 * sigma * sigma);
  const int x0 = std::max(0, int(cx) - r), x1 = std::min(w_ - 1, int(cx) + r);
  const int y0 = std::max(0, int(cy) - r), y1 = std::min(h_ - 1, int(cy) + r);
  for (int y = y0; y <= y1; ++y) {
    float* row = work_.data() + std::size_t(y) * w_;
    const double dy2 = (y - cy) * (y - cy);
    for (int x = x0; x <= x1; ++x) {
      const double d2 = (x - cx) * (x - cx) + dy2;
      row[x] += float(amplitude * std::exp(-d2 * inv2s2));
    }
  }
}

double FrameRenderer::background_at(double cx, double cy) const {
  // The median of the 5x5 pixels around the spot: the sky, ground or texture there, not the
  // one pixel's fixed-pattern offset or a hot pixel.
  std::array<float, 25> v{};
  std::size_t n = 0;
  const int x0 = int(std::lround(cx)), y0 = int(std::lround(cy));
  for (int y = std::max(0, y0 - 2); y <= std::min(h_ - 1, y0 + 2); ++y)
    for (int x = std::max(0, x0 - 2); x <= std::min(w_ - 1, x0 + 2); ++x)
      v[n++] = base_[std::size_t(y) * w_ + x] + clutter_[std::size_t(y) * clutter_w_ + x];
  if (n == 0) return scene_->scene().background.level;
  std::nth_element(v.begin(), v.begin() + long(n / 2), v.begin() + long(n));
  return v[n / 2];
}

void FrameRenderer::render(std::uint64_t seq, std::uint8_t* out, std::vector<LedTruth>& truth) {
  const Scene& s = scene_->scene();
  const double t = scene_->trigger_time(seq);
  const int shift = s.background.clutter_speed_px_s != 0
                        ? int(std::fmod(std::fmod(s.background.clutter_speed_px_s * t, kClutterMargin) + kClutterMargin,
                                        double(kClutterMargin)))
                        : 0;
  for (int y = 0; y < h_; ++y) {
    const float* b = base_.data() + std::size_t(y) * w_;
    const float* c = clutter_.data() + std::size_t(y) * clutter_w_ + shift;
    float* o = work_.data() + std::size_t(y) * w_;
    for (int x = 0; x < w_; ++x) o[x] = b[x] + c[x];
  }
  for (std::size_t g = 0; g < s.glints.size(); ++g) {
    const Glint& gl = s.glints[g];
    if (gl.on_probability < 1 && hash_uniform(s.seed, kGlintStream + 100 * g, seq) >= gl.on_probability) continue;
    const Eigen::Vector2d p = gl.pixel + gl.velocity_px_s * t;
    add_spot(p.x(), p.y(), gl.peak, gl.sigma_px);
  }
  scene_->leds(seq, truth);
  for (const LedTruth& led : truth) {
    if (!led.in_image || led.on_fraction <= 0 || led.peak <= 0) continue;
    add_psf(led.pixel.x(), led.pixel.y(), led.peak * led.on_fraction * s.sensor.psf_gain);
  }
  // Sensor noise: shot noise grows with the signal, read noise does not; each row also
  // gets its own offset this frame.
  const float read2 = float(s.sensor.read_noise * s.sensor.read_noise), shot = float(s.sensor.shot_gain);
  for (int y = 0; y < h_; ++y) row_offset_[std::size_t(y)] = float(s.sensor.row_noise * hash_gaussian(s.seed, kRowStream, seq * 4096 + std::uint64_t(y)));
  std::size_t k = std::size_t(hash_uniform(s.seed, kNoiseStream, seq) * double(kNormalTable));
  for (int y = 0; y < h_; ++y) {
    const float* in = work_.data() + std::size_t(y) * w_;
    std::uint8_t* o = out + std::size_t(y) * w_;
    const float ro = row_offset_[std::size_t(y)];
    for (int x = 0; x < w_; ++x) {
      const float v = in[x];
      const float sigma = std::sqrt(read2 + shot * std::max(v, 0.f));
      const float noisy = v + ro + sigma * normal_table_[k++ & (kNormalTable - 1)];
      o[x] = std::uint8_t(std::clamp(noisy + 0.5f, 0.f, 255.f));
    }
  }
}

}  // namespace uvdar::fakes
