#pragma once
// Point-spread functions of the fake camera's lens: how one LED's light falls on the pixels.
// One family per way a real UV lens spreads a point (fakes/variant.cpp draws them):
// - kGaussian: a focused lens (optics + pixel integration): a Gaussian core plus a faint,
//   wider Gaussian bloom (scatter in the UV filter). The nominal camera.
// - kDefocusDisc: the lens focused elsewhere (set at infinity, LED at 5 m; focus shifting
//   with temperature): a uniform disc with a soft edge about a pixel wide (diffraction and
//   pixel size).
// - kComatic: off-axis aberrations of a wide fisheye (coma, astigmatism): the spot stretches
//   along the radius from the optical centre and grows a comet tail pointing outwards, both
//   growing with the square of the off-axis distance.
// - kHalo: a dirty, scratched or fogged front element: a normal core plus a strong halo with
//   an exponential fall-off (scatter has long tails, unlike a Gaussian).
// Spots are amplitudes times psf_value(); the amplitude is the LED's calibrated peak times
// Sensor::psf_gain, which keeps the 3x3 window at an LED what the nominal camera gives (the
// statistic the thesis' Tables A.1-A.5 measured, docs/fake-camera.md).
#include "fakes/scene.hpp"

namespace uvdar::fakes {

// Where on the lens a spot falls: rho = 0 at the frame centre, 1 at the corners; (ux, uy) is
// the unit direction away from the centre ((1, 0) at the centre).
struct LensPosition {
  double ux = 1, uy = 0, rho = 0;
};

// Where a spot at pixel (cx, cy) of a w x h frame falls on the lens.
LensPosition lens_position(double cx, double cy, int w, int h);
// Light of a unit-amplitude spot at pixel offset (dx, dy) from its true position.
double psf_value(const Sensor& s, double dx, double dy, const LensPosition& at);
// Radius (px) beyond which a spot of `amplitude` adds less than a tenth of a grey level.
double psf_reach(const Sensor& s, double amplitude, const LensPosition& at);
// psf_value summed over the 3x3 pixels around a spot centred on a pixel at the frame centre.
double psf_window_sum(const Sensor& s);

}  // namespace uvdar::fakes
