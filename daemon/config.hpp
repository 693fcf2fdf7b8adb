#pragma once
// The daemon's configuration: one TOML file (config/uvdar-rx.toml documents every key with
// its default), or the embedded default when none is given. Loading parses, validates and
// builds what the config names (code book, camera models, scenes), so every mistake is
// reported up front as "file:line: what is wrong and what to do".
#include <Eigen/Core>
#include <memory>
#include <string>
#include <vector>

#include <optional>

#include "drivers/backend_registry.hpp"
#include "drivers/camera.hpp"
#include "drivers/gpio/trigger_output.hpp"
#include "drivers/replay_camera.hpp"
#include "drivers/trigger_clock.hpp"
#include "fakes/scene.hpp"
#include "pipeline/adaptive_detector.hpp"
#include "pipeline/blink_decoder.hpp"
#include "pipeline/camera_model.hpp"
#include "pipeline/code_book.hpp"
#include "pipeline/com_receiver.hpp"
#include "pipeline/neighbour_positions.hpp"
#include "pipeline/static_detector.hpp"
#include "pipeline/tracker.hpp"
#include "protocol/auth.hpp"

namespace uvdar::daemon {

struct Destination {
  std::string address;  // numeric IPv4 (unicast or multicast)
  std::uint16_t port = 0;
};

struct NetworkConfig {
  std::string bind = "0.0.0.0";
  std::uint16_t port = 24900;
  std::size_t max_subscribers = 8;
  std::uint32_t max_lease_ms = 30'000;
  std::uint32_t default_lease_ms = 10'000;
  std::uint32_t status_interval_ms = 1000;
  std::vector<Destination> static_destinations;
  int multicast_ttl = 1;
  // [auth] key_file: with a key every datagram is sealed and every request must be
  // (docs/protocol.md "Authentication"); without one the daemon speaks 1.1's unsealed.
  std::string auth_key_file;
  std::optional<protocol::AuthKey> auth_key;
};

// The live view (docs/deployment.md): a web page of every camera, off by default and, when
// on, reachable from this machine only unless bound elsewhere.
struct WebConfig {
  bool enabled = false;
  std::string bind = "127.0.0.1";
  std::uint16_t port = 24980;
  double max_fps = 5;  // frames encoded per camera and second, at most (and only while watched)
};

struct CameraConfig {
  drivers::CameraSpec spec;
  drivers::ClockSpec clock;
  pipeline::StaticDetectorParams detector;
  pipeline::DetectorMode detector_mode = pipeline::DetectorMode::kLocal;
  pipeline::AdaptiveParams adaptive;
  std::vector<std::uint8_t> mask;            // loaded from `mask`, empty = none
  std::string record_dir;                    // record frames here while running
  std::optional<drivers::gpio::TriggerOutputOptions> trigger_output;  // trigger = "output"
  std::shared_ptr<const pipeline::CameraModel> model;
  Eigen::Matrix3d body_from_camera = Eigen::Matrix3d::Identity();
  Eigen::Vector3d camera_in_body = Eigen::Vector3d::Zero();  // [camera.extrinsics] position_m
  // [camera.pose]: the photometric calibration of this camera (docs/pose.md).
  double intensity_at_1m = 0;  // 0 = uncalibrated: one LED alone gives no position
  double dark_level = 0;       // subtracted from a spot's peak to get its peak above background
};

// [pose] and [[pose.type]]: each neighbour's relative position (docs/pose.md).
struct PoseConfig {
  bool enabled = true;
  pipeline::NeighbourPositionsConfig positions;  // max_targets: from the code book
};

struct DaemonConfig {
  std::string source = "<embedded default>";
  std::string log_level = "info";
  bool wait_for_subscriber = false;
  int realtime_priority = 0;
  NetworkConfig network;
  WebConfig web;
  pipeline::CodeBook codes = pipeline::CodeBook::builtin_l12();
  std::string codes_source = "<builtin L12>";
  int ids_per_target = 4;
  pipeline::DecoderParams decoder;
  pipeline::TrackerParams tracker;
  PoseConfig pose;
  // [com]: the message receiver (docs/com.md); its ids_per_target is codes.ids_per_target.
  pipeline::ComParams com;
  std::vector<CameraConfig> cameras;
};

struct ConfigResult {
  DaemonConfig config;
  std::vector<std::string> errors;    // "file:line: ..." ; non-empty = unusable
  std::vector<std::string> warnings;  // unknown keys and the like
  [[nodiscard]] bool ok() const { return errors.empty(); }
};

// Loads `path`; an empty path loads the embedded default (fake camera and clock, two drones).
// With `backends`, every camera and clock backend named must be registered there (the
// daemon passes its registry, so --check-config and start-up reject the same configs).
ConfigResult load_config(const std::string& path, const drivers::BackendRegistry* backends = nullptr);
// Parses TOML text as if read from `source` (tests, the embedded default).
ConfigResult parse_config(const std::string& text, const std::string& source,
                          const drivers::BackendRegistry* backends = nullptr);
// The embedded default config text.
const std::string& embedded_default_config();

}  // namespace uvdar::daemon
