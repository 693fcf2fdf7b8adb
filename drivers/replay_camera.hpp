#pragma once
// The "replay" camera: plays a recording directory through the same frame path as a real
// camera, at the recorded pace, at a multiple of it, or as fast as the pipeline takes
// frames (speed = 0, lossless: a frame is produced only when a buffer is free). Recorded
// sequence numbers are kept, so recorded gaps stay gaps. At the end it reports
// end-of-stream once.
#include <memory>
#include <string>

#include "drivers/camera.hpp"

namespace uvdar::drivers {

struct ReplayOptions {
  std::string path;    // the recording directory
  double speed = 1.0;  // 1 = recorded pace, 2 = twice as fast, 0 = as fast as possible
};

std::unique_ptr<Camera> make_replay_camera(const CameraSpec& spec, std::string& error);

}  // namespace uvdar::drivers
