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
  return {
      {"static", "UVDAR's static test at its real-world settings (T=50, T_diff=25, T_sun=150)",
       [](pipeline::CameraPipelineConfig& c) {
         c.detector.threshold = 50;
         c.detector.threshold_diff = 25;
         c.detector.threshold_sun = 150;
       }},
  };
}

}  // namespace uvdar::bench
