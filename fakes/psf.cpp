#include "fakes/psf.hpp"

#include <algorithm>
#include <cmath>

namespace uvdar::fakes {

namespace {
constexpr double kMaxReachPx = 40;
constexpr double kDiscEdgePx = 0.8;       // soft edge of the defocus disc
constexpr double kComaTailShare = 0.35;   // comet tail amplitude relative to the core

double gauss(double d2, double sigma) { return std::exp(-d2 / (2 * sigma * sigma)); }
// Where a Gaussian of peak `a` falls below 0.1 grey levels.
double gauss_reach(double a, double sigma) { return sigma * std::sqrt(2 * std::log(std::max(a, 1.0) * 10)); }
}  // namespace

LensPosition lens_position(double cx, double cy, int w, int h) {
  LensPosition at;
  const double ox = cx - 0.5 * w, oy = cy - 0.5 * h, r = std::hypot(ox, oy);
  at.rho = r / std::hypot(0.5 * w, 0.5 * h);
  if (r > 1e-9) at = {ox / r, oy / r, at.rho};
  return at;
}

double psf_value(const Sensor& s, double dx, double dy, const LensPosition& at) {
  const double d2 = dx * dx + dy * dy;
  switch (s.psf) {
    case PsfKind::kGaussian:
      return gauss(d2, s.psf_sigma_px) + s.bloom_fraction * gauss(d2, s.bloom_sigma_px);
    case PsfKind::kDefocusDisc:
      return std::clamp((s.psf_disc_radius_px - std::sqrt(d2)) / kDiscEdgePx + 0.5, 0.0, 1.0);
    case PsfKind::kComatic: {
      const double r = dx * at.ux + dy * at.uy, t = -dx * at.uy + dy * at.ux;  // radial, tangential
      const double sr = s.psf_sigma_px * (1 + s.psf_coma * at.rho * at.rho), st = s.psf_sigma_px;
      const double core = std::exp(-(r * r / (2 * sr * sr) + t * t / (2 * st * st)));
      const double rt = r - s.psf_coma_tail_px * at.rho * at.rho, srt = 1.5 * sr, stt = 1.2 * st;
      const double tail = kComaTailShare * std::exp(-(rt * rt / (2 * srt * srt) + t * t / (2 * stt * stt)));
      return core + tail;
    }
    case PsfKind::kHalo:
      return gauss(d2, s.psf_sigma_px) + s.bloom_fraction * std::exp(-std::sqrt(d2) / s.bloom_sigma_px);
  }
  return 0;
}

double psf_reach(const Sensor& s, double a, const LensPosition& at) {
  double reach = 0;
  switch (s.psf) {
    case PsfKind::kGaussian:
      reach = std::max(gauss_reach(a, s.psf_sigma_px), gauss_reach(a * s.bloom_fraction, s.bloom_sigma_px));
      break;
    case PsfKind::kDefocusDisc:
      reach = s.psf_disc_radius_px + kDiscEdgePx;
      break;
    case PsfKind::kComatic: {
      const double sr = s.psf_sigma_px * (1 + s.psf_coma * at.rho * at.rho);
      reach = std::max(gauss_reach(a, sr), s.psf_coma_tail_px * at.rho * at.rho + gauss_reach(a * kComaTailShare, 1.5 * sr));
      break;
    }
    case PsfKind::kHalo:
      reach = std::max(gauss_reach(a, s.psf_sigma_px), s.bloom_sigma_px * std::log(std::max(a * s.bloom_fraction * 10, 1.0)));
      break;
  }
  return std::min(reach, kMaxReachPx);
}

double psf_window_sum(const Sensor& s) {
  double sum = 0;
  for (int y = -1; y <= 1; ++y)
    for (int x = -1; x <= 1; ++x) sum += psf_value(s, x, y, LensPosition{});
  return sum;
}

}  // namespace uvdar::fakes
