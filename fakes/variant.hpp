#pragma once
// Variants of a scene (uvdar-bench --variants): the same experiment seen through another
// camera, lens, LED board, sky and clock, drawn from a variant seed, so that a detector tuned
// on the nominal renderer cannot pass by fitting its exact PSF, noise or background. Each
// family (fakes/variant.cpp) draws one kind of model, not just another value of the nominal
// one: e.g. a defocused disc, not a slightly wider Gaussian.
//
// What stays: the geometry of the experiment (distances, headings, signals) and the LED
// brightness calibration (the 3x3 window at an LED the thesis measured, docs/fake-camera.md),
// so that a presence at 25 m still means 25 m. Variant 0 is the scene unchanged.
#include <cstdint>
#include <string>
#include <vector>

#include "fakes/scene.hpp"

namespace uvdar::fakes {

struct VariantOptions {
  // Exposures the scenario allows (its experiment may be an exposure: then both are that).
  double exposure_min_us = 0, exposure_max_us = 0;  // 0: the scene's exposure only
  int code_length = 12;  // bit phases are drawn over one code period
};

// Applies variant `seed` to `scene` (seed 0: nothing changes) and returns one line per
// family saying what was drawn. Deterministic: the same scene and seed give the same scene.
std::vector<std::string> apply_variant(Scene& scene, std::uint64_t seed, const VariantOptions& opt = {});

}  // namespace uvdar::fakes
