#pragma once
// Scenario files (bench/scenarios/*.toml): a scene plus the experiment around it: distance
// steps, frames per step (full and CI-short), and which transmitters walk the steps. The
// same reader serves the daemon's [camera.fake] section, so any scenario can also run live
// or be written out as a recording.
#include <string>
#include <vector>

#include "drivers/toml_section.hpp"
#include "fakes/scene.hpp"
#include "fakes/variant.hpp"

namespace uvdar::fakes {

struct TransmitterSpec {
  Transmitter tx;            // signals, clock, brightness, velocity
  bool stepped = false;      // distance follows the scenario's steps
  double distance_m = 10;    // when not stepped
  double lateral_m = 0;      // camera x (right)
  double height_m = 0;       // camera y (down is positive)
  double heading_deg = 0;
};

struct Scenario {
  std::string name;          // file stem
  std::string title;
  std::string reference;     // which thesis experiment it reproduces
  std::vector<double> steps_m;
  int frames_per_step = 600;
  int short_frames_per_step = 120;
  int frames = 600;          // total, when there are no steps
  // Exposures a variant may draw (exposure_variants_us = [min, max]); none: the scene's
  // exposure is the experiment and every variant keeps it.
  double exposure_variants_min_us = 0, exposure_variants_max_us = 0;
  // How many signals make one drone in this scene (ids_per_target = N), where the daemon
  // config's grouping does not fit its transmitters (swarm: four drones of two signals each
  // in a 12-code book, more than 12 / 4 targets). 0: the config's codes.ids_per_target. Only
  // what groups tracks into drones follows it (positions, messages), not decoding.
  int ids_per_target = 0;
  Scene scene;               // transmitters are built by build()
  std::vector<TransmitterSpec> transmitters;

  // The scene with every transmitter's path laid out for a full or a short run.
  [[nodiscard]] Scene build(bool short_run) const;
  [[nodiscard]] int total_frames(bool short_run) const;
  [[nodiscard]] int step_of(std::uint64_t seq, bool short_run) const;
  [[nodiscard]] int step_count() const { return steps_m.empty() ? 1 : int(steps_m.size()); }
  // Nominal distance of transmitter `tx` during step `step` (for labelling results).
  [[nodiscard]] double nominal_distance(std::size_t tx, int step) const;
  // What apply_variant() may change in this scenario.
  [[nodiscard]] VariantOptions variant_options(int code_length) const {
    return {exposure_variants_min_us, exposure_variants_max_us, code_length};
  }
};

struct ScenarioResult {
  Scenario scenario;
  std::vector<std::string> errors, warnings;
  [[nodiscard]] bool ok() const { return errors.empty(); }
};
ScenarioResult load_scenario(const std::string& path);
ScenarioResult parse_scenario(const std::string& text, const std::string& source);

// Reads the scene keys (timing, background, sensor, peak_at_1m, seed, [[transmitter]],
// [[glint]]) of one table into `scenario`; shared with the daemon's [camera.fake].
void read_scene_body(drivers::TomlSection& s, Scenario& scenario);

}  // namespace uvdar::fakes
