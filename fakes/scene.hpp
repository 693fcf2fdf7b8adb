#pragma once
// A scene for the fake camera: drones carrying UVDAR's LED layout, each arm end blinking
// its signal's code one bit per trigger. This is the simple model the receiver issue needs
// (inverse-square brightness, a Gaussian spot, read noise); the physically faithful model
// (exposure integration, bloom, sun and glints, clock drift) plugs in behind the same
// SceneModel interface.
#include <Eigen/Core>
#include <cstdint>
#include <memory>
#include <vector>

#include "pipeline/camera_model.hpp"
#include "pipeline/code_book.hpp"

namespace uvdar::fakes {

struct FakeDrone {
  Eigen::Vector3d position{0, 0, 10};  // camera optical frame, metres (z forward)
  Eigen::Vector3d velocity{0, 0, 0};   // m/s
  double yaw_deg = 0;                  // 0: the drone's nose points at the camera
  double yaw_rate_deg_s = 0;
  int first_signal = 0;                // arms carry first_signal .. first_signal+3
  int phase = 0;                       // code phase offset, frames
  double brightness = 1.0;             // relative LED power
};

struct Scene {
  std::vector<FakeDrone> drones;
  double background = 6;           // dark UV-filtered sky level
  double noise_sigma = 1.5;        // read noise (grey levels)
  double spot_sigma_px = 0.9;      // Gaussian point-spread function
  double peak_at_1m = 23'500;      // peak level of a LED facing the camera at 1 m
  double frame_rate_hz = 60;       // for motion over time
  std::uint32_t seed = 1;
};

// The default demo scene: two drones at different distances (about 6 m and 14 m).
Scene builtin_scene();

// UVDAR's quadrotor LED layout: 8 LEDs at (+-0.1732, +-0.1732) m in the body plane, two per
// arm end with normals along the two body axes, one signal per arm.
inline constexpr double kArmHalfSpan = 0.1732;

struct LedTruth {
  int signal = -1;
  int drone = -1;
  bool on = false;                  // code bit of this frame
  double facing = 0;                // sum of cos(angle) of the arm's LEDs towards the camera
  double peak = 0;                  // expected peak level when on (before saturation)
  Eigen::Vector3d position{0, 0, 0};  // camera frame
  Eigen::Vector3d bearing{0, 0, 1};   // unit vector
  Eigen::Vector2d pixel{0, 0};
  bool in_image = false;
};

class SceneModel {
 public:
  SceneModel(Scene scene, pipeline::CodeBook codes, std::shared_ptr<const pipeline::CameraModel> model);
  // Every arm end of every drone at trigger `seq` (visible or not); `out` is reused.
  void leds(std::uint64_t seq, std::vector<LedTruth>& out) const;
  [[nodiscard]] const Scene& scene() const { return scene_; }
  [[nodiscard]] const pipeline::CameraModel& model() const { return *model_; }
  [[nodiscard]] const pipeline::CodeBook& codes() const { return codes_; }

 private:
  Scene scene_;
  pipeline::CodeBook codes_;
  std::shared_ptr<const pipeline::CameraModel> model_;
};

}  // namespace uvdar::fakes
