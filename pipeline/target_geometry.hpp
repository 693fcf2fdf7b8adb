#pragma once
// The LED layout of one target type (a drone model): where its LEDs are, where they point and
// which local signal id each one blinks. A target's signals are ids_per_target consecutive
// global ids: signal s belongs to target s / ids_per_target and is its LED(s) with local id
// s % ids_per_target.
//
// Frame: the target's body, x forward (nose), y left, z up (FLU), metres. An LED emits along
// its own +x axis turned by pitch then yaw (roll 0), so the axis is
// (cos yaw cos pitch, sin yaw cos pitch, -sin pitch): positive pitch points it down.
//
// LEDs that share a local id are seen as one image point, so they must sit together (one arm
// end, within kMaxGroupSpreadM): the image cannot tell which of them it is.
#include <Eigen/Core>
#include <string>
#include <vector>

namespace uvdar::pipeline {

inline constexpr int kMaxGeometryLeds = 16;     // LEDs per target type
inline constexpr int kMaxLocalIds = 16;         // local ids 0..15 (groups)
inline constexpr double kMaxGroupSpreadM = 0.03;  // UVDAR groups LEDs closer than 3 cm too

struct LedSpec {
  Eigen::Vector3d position{0, 0, 0};  // m, target body frame
  double pitch_rad = 0;
  double yaw_rad = 0;
  int local_id = 0;
};

struct TargetGeometry {
  std::string name;
  std::vector<LedSpec> leds;
};

// Unit emission axis of an LED in the target body frame.
[[nodiscard]] Eigen::Vector3d emission_axis(const LedSpec& led);

// Empty if the geometry is usable with this many signals per target, else what is wrong and
// what to give instead (for the config reader to prefix with file and line).
[[nodiscard]] std::string validate_geometry(const TargetGeometry& geometry, int ids_per_target);

// UVDAR's default layout (quadrotor_foursided_px4_motor_aligned.txt): arm ends at
// (+-0.173241, +-0.173241, 0) (0.245 m arms), two directional LEDs per arm end yawed 90 deg
// apart along the outward body axes, local ids 2 0 3 1 for the arms +x+y, +x-y, -x-y, -x+y.
[[nodiscard]] TargetGeometry uvdar_px4_quadrotor();

}  // namespace uvdar::pipeline
