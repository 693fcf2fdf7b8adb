#include "pipeline/target_geometry.hpp"

#include <cmath>
#include <string>

namespace uvdar::pipeline {

Eigen::Vector3d emission_axis(const LedSpec& led) {
  const double cp = std::cos(led.pitch_rad);
  return {std::cos(led.yaw_rad) * cp, std::sin(led.yaw_rad) * cp, -std::sin(led.pitch_rad)};
}

std::string validate_geometry(const TargetGeometry& g, int ids_per_target) {
  const std::string who = g.name.empty() ? std::string("target geometry") : "target geometry '" + g.name + "'";
  if (ids_per_target < 1 || ids_per_target > kMaxLocalIds)
    return who + ": ids_per_target " + std::to_string(ids_per_target) + " is outside 1.." +
           std::to_string(kMaxLocalIds);
  if (g.leds.empty()) return who + ": no LEDs; give at least one LED (position, pitch, yaw, local id)";
  if (g.leds.size() > std::size_t(kMaxGeometryLeds))
    return who + ": " + std::to_string(g.leds.size()) + " LEDs, at most " + std::to_string(kMaxGeometryLeds);
  for (std::size_t i = 0; i < g.leds.size(); ++i) {
    const LedSpec& l = g.leds[i];
    const std::string at = who + ": LED " + std::to_string(i) + ": ";
    if (!l.position.allFinite()) return at + "position is not finite; give x, y, z in metres";
    if (l.position.norm() > 10) return at + "position is more than 10 m from the target's centre; give metres";
    if (!std::isfinite(l.pitch_rad) || !std::isfinite(l.yaw_rad)) return at + "pitch or yaw is not finite";
    if (l.local_id < 0 || l.local_id >= ids_per_target)
      return at + "local id " + std::to_string(l.local_id) + " is outside 0.." + std::to_string(ids_per_target - 1) +
             " (ids_per_target " + std::to_string(ids_per_target) + ")";
    for (std::size_t j = 0; j < i; ++j) {
      if (g.leds[j].local_id != l.local_id) continue;
      const double d = (g.leds[j].position - l.position).norm();
      if (d > kMaxGroupSpreadM)
        return at + "shares local id " + std::to_string(l.local_id) + " with LED " + std::to_string(j) + " but is " +
               std::to_string(d) + " m from it; LEDs of one id must be one image point (within 0.03 m): give them distinct ids";
    }
  }
  return {};
}

TargetGeometry uvdar_px4_quadrotor() {
  constexpr double a = 0.173241;  // 0.245 m arm at 45 deg
  TargetGeometry g;
  g.name = "uvdar_px4_quadrotor";
  struct Arm {
    double sx, sy;
    int id;
  };
  // Arm order as UVDAR's file: +x+y, +x-y, -x-y, -x+y.
  for (const Arm arm : {Arm{1, 1, 2}, Arm{1, -1, 0}, Arm{-1, -1, 3}, Arm{-1, 1, 1}}) {
    const Eigen::Vector3d p(arm.sx * a, arm.sy * a, 0);
    // One LED along the outward x axis, one along the outward y axis.
    g.leds.push_back({p, 0, arm.sx > 0 ? 0.0 : M_PI, arm.id});
    g.leds.push_back({p, 0, arm.sy > 0 ? M_PI / 2 : -M_PI / 2, arm.id});
  }
  return g;
}

}  // namespace uvdar::pipeline
