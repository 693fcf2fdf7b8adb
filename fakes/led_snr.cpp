#include "fakes/led_snr.hpp"

#include <algorithm>
#include <cmath>
#include <vector>

#include "fakes/psf.hpp"

namespace uvdar::fakes {

double matched_filter_snr(std::span<const double> s, double sigma) {
  if (!(sigma > 0)) return 0;
  double energy = 0;
  for (const double v : s) energy += v * v;
  return std::sqrt(energy) / sigma;
}

double white_noise_sigma(const Sensor& se, double background) {
  return std::sqrt(se.read_noise * se.read_noise + se.shot_gain * std::max(background, 0.0) +
                   se.fixed_pattern * se.fixed_pattern);
}

double spot_snr(const Sensor& se, double amplitude, double cx, double cy, int w, int h, double background) {
  if (!(amplitude > 0)) return 0;
  // The pixels FrameRenderer::add_psf draws the spot on (the same reach, clipped to the frame).
  const LensPosition at = lens_position(cx, cy, w, h);
  const int reach = int(std::ceil(psf_reach(se, amplitude, at)));
  const int x0 = std::max(0, int(cx) - reach), x1 = std::min(w - 1, int(cx) + reach);
  const int y0 = std::max(0, int(cy) - reach), y1 = std::min(h - 1, int(cy) + reach);
  std::vector<double> s;
  s.reserve(std::size_t(std::max(0, x1 - x0 + 1)) * std::size_t(std::max(0, y1 - y0 + 1)));
  for (int y = y0; y <= y1; ++y)
    for (int x = x0; x <= x1; ++x) s.push_back(amplitude * psf_value(se, x - cx, y - cy, at));
  return matched_filter_snr(s, white_noise_sigma(se, background));
}

double led_snr(const FrameRenderer& r, const LedTruth& led) {
  if (!led.in_image) return 0;
  const Sensor& se = r.scene().scene().sensor;
  return spot_snr(se, led.peak * se.psf_gain, led.pixel.x(), led.pixel.y(), r.width(), r.height(),
                  r.background_at(led.pixel.x(), led.pixel.y()));
}

void calibrate_target_snr(Scene& scene, const pipeline::CodeBook& codes, std::shared_ptr<const pipeline::CameraModel> model) {
  bool any = false;
  for (Transmitter& tx : scene.transmitters)
    if (tx.target_snr > 0) {
      tx.brightness = 1;
      any = true;
    }
  if (!any) return;
  auto probe = std::make_shared<SceneModel>(scene, codes, std::move(model));
  const FrameRenderer renderer(probe);
  std::vector<LedTruth> leds;
  probe->leds(0, leds);
  for (std::size_t i = 0; i < scene.transmitters.size(); ++i) {
    Transmitter& tx = scene.transmitters[i];
    if (tx.target_snr <= 0) continue;
    std::vector<double> snr;
    for (const LedTruth& led : leds)
      if (led.transmitter == int(i) && led.visible()) snr.push_back(led_snr(renderer, led));
    if (snr.empty()) continue;
    std::nth_element(snr.begin(), snr.begin() + long(snr.size() / 2), snr.end());
    if (snr[snr.size() / 2] > 0) tx.brightness = tx.target_snr / snr[snr.size() / 2];
  }
}

}  // namespace uvdar::fakes
