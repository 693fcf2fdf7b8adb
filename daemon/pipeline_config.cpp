#include "daemon/pipeline_config.hpp"

namespace uvdar::daemon {

pipeline::CameraPipelineConfig pipeline_config_for(const DaemonConfig& cfg, const CameraConfig& cc) {
  pipeline::CameraPipelineConfig pc;
  pc.camera_id = cc.spec.id;
  pc.detector = cc.detector;
  pc.detector_mode = cc.detector_mode;
  pc.adaptive = cc.adaptive;
  pc.mask = cc.mask;
  pc.tracker = cfg.tracker;
  pc.decoder = cfg.decoder;
  pc.ids_per_target = cfg.ids_per_target;
  pc.com = cfg.com;
  pc.body_from_camera = cc.body_from_camera;
  return pc;
}

}  // namespace uvdar::daemon
