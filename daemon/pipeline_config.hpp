#pragma once
// What a camera's pipeline takes from the loaded config: one place, so the daemon and the
// bench (which must run the daemon's own settings) cannot drift apart. The frame size,
// realtime priority and lossless mode are the caller's (the opened camera, the unit's
// settings, replay at speed 0).
#include "daemon/config.hpp"
#include "pipeline/camera_pipeline.hpp"

namespace uvdar::daemon {

pipeline::CameraPipelineConfig pipeline_config_for(const DaemonConfig& cfg, const CameraConfig& cc);

}  // namespace uvdar::daemon
