#pragma once
// The detector modes the bench runs side by side. Every mode starts from the daemon's
// shipped settings (bench/shipped_config.hpp) and changes only the detector mode, which its
// name says; a mode that pins any other parameter must say so in its name too (e.g.
// "static-T50"), so that a table never shows pinned figures as the daemon's.
#include <string>
#include <vector>

#include "pipeline/camera_pipeline.hpp"

namespace uvdar::bench {

struct BenchMode {
  std::string name;
  std::string summary;
  pipeline::DetectorMode detector_mode;
  // The shipped settings with this mode's changes.
  [[nodiscard]] pipeline::CameraPipelineConfig configure(pipeline::CameraPipelineConfig shipped) const {
    shipped.detector_mode = detector_mode;
    return shipped;
  }
};

inline std::vector<BenchMode> bench_modes() {
  return {
      {"static", "UVDAR's static test alone, at the shipped thresholds (T, T_diff, T_sun)",
       pipeline::DetectorMode::kStatic},
      {"otsu", "the seed thesis: static + tracking-driven ROIs, unsharp mask, Otsu (Alg. 1-3)",
       pipeline::DetectorMode::kOtsu},
      {"kl", "the seed thesis with KL-divergence minimisation instead of Otsu", pipeline::DetectorMode::kKl},
      {"local", "ours: static + ROIs thresholded above their own noise, local maxima split close LEDs",
       pipeline::DetectorMode::kLocal},
  };
}

}  // namespace uvdar::bench
