#pragma once
// The detector modes the bench can run side by side. Each sets up a pipeline config; the
// adaptive modes of the seed thesis (and ours) register here when they land.
#include <functional>
#include <string>
#include <vector>

#include "pipeline/camera_pipeline.hpp"

namespace uvdar::bench {

struct BenchMode {
  std::string name;
  std::string summary;
  std::function<void(pipeline::CameraPipelineConfig&)> configure;
};

inline std::vector<BenchMode> bench_modes() {
  auto uvdar = [](pipeline::CameraPipelineConfig& c) {
    c.detector.threshold = 50;  // every real-world UVDAR launch
    c.detector.threshold_diff = 25;
    c.detector.threshold_sun = 150;
  };
  return {
      {"static", "UVDAR's static test at its real-world settings (T=50, T_diff=25, T_sun=150)",
       [uvdar](pipeline::CameraPipelineConfig& c) {
         uvdar(c);
         c.detector_mode = pipeline::DetectorMode::kStatic;
       }},
      {"otsu", "the seed thesis: static + tracking-driven ROIs, unsharp mask, Otsu (Alg. 1-3)",
       [uvdar](pipeline::CameraPipelineConfig& c) {
         uvdar(c);
         c.detector_mode = pipeline::DetectorMode::kOtsu;
       }},
      {"kl", "the seed thesis with KL-divergence minimisation instead of Otsu",
       [uvdar](pipeline::CameraPipelineConfig& c) {
         uvdar(c);
         c.detector_mode = pipeline::DetectorMode::kKl;
       }},
      {"local", "ours: static + ROIs thresholded above their own noise, local maxima split close LEDs",
       [uvdar](pipeline::CameraPipelineConfig& c) {
         uvdar(c);
         c.detector_mode = pipeline::DetectorMode::kLocal;
       }},
  };
}

}  // namespace uvdar::bench
