#include "fakes/scene.hpp"

#include <Eigen/Geometry>
#include <cmath>

namespace uvdar::fakes {

Scene builtin_scene() {
  Scene s;
  // Both face the camera (yaw 0): their two front arms are visible and far enough apart
  // for the static detector. Seen from the side, a rear arm's LED would sit within a pixel
  // or two of a front one and the blinks would mix: that is the adaptive issue's problem.
  FakeDrone near;
  near.position = {0.0, 0.3, 6.0};
  near.velocity = {0, -0.02, 0};  // climbs slowly
  near.first_signal = 0;
  FakeDrone far;
  far.position = {1.2, -0.3, 14.0};
  far.velocity = {-0.03, 0, 0};   // drifts slowly to the left
  far.first_signal = 4;
  far.phase = 5;
  s.drones = {near, far};
  return s;
}

SceneModel::SceneModel(Scene scene, pipeline::CodeBook codes, std::shared_ptr<const pipeline::CameraModel> model)
    : scene_(std::move(scene)), codes_(std::move(codes)), model_(std::move(model)) {}

void SceneModel::leds(std::uint64_t seq, std::vector<LedTruth>& out) const {
  out.clear();
  const double t = double(seq) / scene_.frame_rate_hz;
  const int L = codes_.length();
  for (std::size_t d = 0; d < scene_.drones.size(); ++d) {
    const FakeDrone& dr = scene_.drones[d];
    const Eigen::Vector3d centre = dr.position + dr.velocity * t;
    const double yaw = (dr.yaw_deg + dr.yaw_rate_deg_s * t) * M_PI / 180.0;
    // Body axes in the camera frame: x = nose, z = up (camera -y), y = z cross x (left).
    const Eigen::Vector3d bx(std::sin(yaw), 0, -std::cos(yaw));
    const Eigen::Vector3d bz(0, -1, 0);
    const Eigen::Vector3d by = bz.cross(bx);
    static constexpr int kArmSigns[4][2] = {{1, 1}, {1, -1}, {-1, -1}, {-1, 1}};
    for (int arm = 0; arm < 4; ++arm) {
      const double sx = kArmSigns[arm][0], sy = kArmSigns[arm][1];
      LedTruth led;
      led.drone = int(d);
      led.signal = dr.first_signal + arm;
      led.position = centre + kArmHalfSpan * (sx * bx + sy * by);
      const double dist = led.position.norm();
      led.bearing = led.position / dist;
      const Eigen::Vector3d to_camera = -led.bearing;
      led.facing = std::max(0.0, (sx * bx).dot(to_camera)) + std::max(0.0, (sy * by).dot(to_camera));
      led.peak = scene_.peak_at_1m * dr.brightness * led.facing / (dist * dist);
      if (led.signal >= 0 && led.signal < codes_.size()) {
        const std::uint64_t bit = (seq + std::uint64_t(dr.phase)) % std::uint64_t(L);
        led.on = codes_.code(led.signal)[bit] != 0;
      }
      if (const auto px = model_->ray_to_pixel(led.bearing)) {
        led.pixel = *px;
        led.in_image = px->x() >= 0 && px->y() >= 0 && px->x() < model_->width() && px->y() < model_->height();
      }
      out.push_back(led);
    }
  }
}

}  // namespace uvdar::fakes
