#pragma once
// The detector, tracker and decoder settings the bench runs: the daemon's own, read by the
// daemon's config loader from the shipped config (config/uvdar-rx.toml, what the systemd
// unit starts the daemon with), so that a change of a shipped default shows in the bench.
#include <string>
#include <vector>

#include "pipeline/camera_pipeline.hpp"
#include "pipeline/code_book.hpp"
#include "pipeline/neighbour_positions.hpp"

namespace uvdar::bench {

struct ShippedConfig {
  std::string source;
  pipeline::CameraPipelineConfig pipeline;  // of the first [[camera]]
  pipeline::CodeBook codes = pipeline::CodeBook::builtin_l12();
  // What the daemon's NeighbourPositions runs ([pose], [[pose.type]]) and the first camera's
  // mount ([camera.extrinsics]); the bench replaces the target types by the scene's own
  // layouts and calibrates the camera from the scene (bench/pose_scoring.hpp).
  pipeline::NeighbourPositionsConfig positions;
  pipeline::CameraMount mount;
  std::vector<std::string> errors;  // "file:line: ..." from the loader; non-empty = unusable
  [[nodiscard]] bool ok() const { return errors.empty(); }
};

// Loads `path` with the daemon's loader and builds the pipeline config of its first camera
// the way the daemon does (daemon/main.cpp). With `require_loader_defaults`, it is also an
// error when the file's settings differ from the loader's built-in defaults (what the daemon
// runs without --config): the shipped file documents those, and the bench must see a
// change to either.
ShippedConfig load_shipped_config(const std::string& path, bool require_loader_defaults);
// The same from TOML text (tests).
ShippedConfig parse_shipped_config(const std::string& text, const std::string& source, bool require_loader_defaults);

// Every setting of `c` that changes what the pipeline decodes, one "key = value" a line
// (detector, adaptive ROIs, tracker, decoder): printed by `uvdar-bench --list`, and compared
// with the loader's defaults.
std::vector<std::string> describe_settings(const pipeline::CameraPipelineConfig& c);

}  // namespace uvdar::bench
