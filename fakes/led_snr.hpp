#pragma once
// The integrated matched-filter SNR of an LED as the fake camera renders it: the figure the
// receiver's sensitivity is stated in (issue #9: "every LED whose integrated SNR is at least
// 6 is found"; docs/bench.md, "Sensitivity").
//
// For a known template s_i (the LED's light on pixel i, fully lit) in white noise of sigma
// per pixel, the matched filter sum(s_i * x_i) has signal sum(s_i^2) and noise
// sigma * sqrt(sum(s_i^2)), so
//
//     SNR = sum(s_i^2) / (sigma * sqrt(sum(s_i^2))) = sqrt(sum(s_i^2)) / sigma.
//
// s is the PSF the renderer draws for that variant at that place on the lens (fakes/psf.hpp),
// times the LED's amplitude (peak * psf_gain). sigma counts the noise that is white in
// space: read noise, shot noise at the background level there, and the fixed per-pixel
// pattern. Row and column banding and hot pixels are not white and not counted, so a variant
// that has them is harder than its SNR says.
#include <memory>
#include <span>

#include "fakes/frame_renderer.hpp"
#include "fakes/scene.hpp"

namespace uvdar::fakes {

// sqrt(sum s_i^2) / sigma; 0 when sigma <= 0.
double matched_filter_snr(std::span<const double> template_values, double sigma);
// The white per-pixel noise sigma over a background of `background` grey levels.
double white_noise_sigma(const Sensor& sensor, double background);
// The SNR of a spot of `amplitude` at pixel (cx, cy) of a w x h frame over `background`.
double spot_snr(const Sensor& sensor, double amplitude, double cx, double cy, int w, int h, double background);
// The SNR of `led` when fully lit, as `renderer` draws it (0: not in the image).
double led_snr(const FrameRenderer& renderer, const LedTruth& led);

// Sets the brightness of every transmitter with target_snr > 0 so that the median SNR of its
// visible LEDs at trigger 0 is target_snr (the SNR is linear in brightness, but for the
// spot's tail, which the renderer cuts at 0.1 grey levels: within 0.2 %). Call after
// apply_variant: the SNR then holds whatever PSF, noise and background the variant drew.
void calibrate_target_snr(Scene& scene, const pipeline::CodeBook& codes,
                          std::shared_ptr<const pipeline::CameraModel> model);

}  // namespace uvdar::fakes
