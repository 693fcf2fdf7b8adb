#pragma once
// The fake camera: renders a SceneModel into pool buffers on each trigger (software or
// hardware mode: both come from the clock edge) or at its own rate (free-run), through the
// same Camera seam and frame path as a real camera.
#include <memory>
#include <string>

#include "drivers/backend_registry.hpp"
#include "drivers/camera.hpp"
#include "fakes/scene.hpp"

namespace uvdar::fakes {

struct FakeCameraOptions {
  std::shared_ptr<const SceneModel> scene;
};

std::unique_ptr<drivers::Camera> make_fake_camera(const drivers::CameraSpec& spec, std::string& error);

// Registers camera "fake" and clock "fake".
void register_fake_backends(drivers::BackendRegistry& registry);

}  // namespace uvdar::fakes
