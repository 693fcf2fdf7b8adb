#pragma once
// Synthetic targets for the pose tests: UVDAR's LED layout at a known pose, projected with
// the project's camera model (UVDAR's fisheye), with Gaussian pixel noise on each centroid,
// log-normal noise on each peak, a calibration that is off by a drawn factor, and clipping
// at the sensor's 8 bits; two arm ends within 2 px are one spot. Nothing here is shared with the estimator but the geometry.
#include <Eigen/Geometry>
#include <algorithm>
#include <cmath>
#include <memory>
#include <random>
#include <vector>

#include "pipeline/camera_model.hpp"
#include "pipeline/pose_estimator.hpp"

namespace uvdar::test {

inline std::shared_ptr<const pipeline::CameraModel> uvdar_fisheye() {
  auto r = pipeline::OcamCalibration::parse(pipeline::builtin_uvdar_fisheye_calibration(), "builtin");
  return pipeline::make_ocam(r.calib);
}

// The daemon's default mount (daemon/config.cpp): optical z -> body x, x -> -y, y -> -z,
// turned by yaw_deg about body z, at `offset` (UVDAR's left camera by default).
inline pipeline::CameraMount mount(double yaw_deg = 0, Eigen::Vector3d offset = {0.03, 0.10, 0.06}) {
  Eigen::Matrix3d base;
  base << 0, 0, 1, -1, 0, 0, 0, -1, 0;
  pipeline::CameraMount m;
  m.body_from_camera = Eigen::AngleAxisd(yaw_deg * M_PI / 180, Eigen::Vector3d::UnitZ()).toRotationMatrix() * base;
  m.camera_in_body = offset;
  return m;
}

struct Truth {
  Eigen::Vector3d position_body{10, 0, 0};
  double heading = 0;  // rad, relative to the observer's nose
};

struct Noise {
  double pixel_sigma = 0.2;
  double intensity_at_1m = 24'000;  // what the fake camera renders (fakes/scene.hpp)
  double brightness_log_sigma = 0.25;
  double calibration_log_sigma = 0.3;
  double saturation = 255;
};

// The decoded LEDs of target `target` at `truth`, seen by a camera at `m`.
inline std::vector<pipeline::LedObservation> observe(const pipeline::TargetGeometry& g, const pipeline::CameraModel& cam,
                                                     const pipeline::CameraMount& m, const Truth& truth, int target,
                                                     const Noise& noise, std::mt19937& rng, double calibration_scale = 1,
                                                     int ids_per_target = 4) {
  std::normal_distribution<double> gauss(0, 1);
  std::vector<pipeline::LedObservation> out;
  const Eigen::Matrix3d yaw = Eigen::AngleAxisd(truth.heading, Eigen::Vector3d::UnitZ()).toRotationMatrix();
  for (int id = 0; id < ids_per_target; ++id) {
    Eigen::Vector3d pos = Eigen::Vector3d::Zero();
    int count = 0;
    for (const auto& l : g.leds)
      if (l.local_id == id) pos += l.position, ++count;
    if (count == 0) continue;
    pos = truth.position_body + yaw * (pos / count);
    const Eigen::Vector3d to_cam = (m.camera_in_body - pos).normalized();
    double facing = 0;
    for (const auto& l : g.leds)
      if (l.local_id == id) facing += std::max(0.0, (yaw * pipeline::emission_axis(l)).dot(to_cam));
    if (facing < 0.05) continue;
    const Eigen::Vector3d in_cam = m.body_from_camera.transpose() * (pos - m.camera_in_body);
    const auto px = cam.ray_to_pixel(in_cam.normalized());
    if (!px || px->x() < 0 || px->y() < 0 || px->x() >= cam.width() || px->y() >= cam.height()) continue;
    pipeline::LedObservation o;
    o.signal = target * ids_per_target + id;
    o.pixel = *px + noise.pixel_sigma * Eigen::Vector2d(gauss(rng), gauss(rng));
    o.bearing = cam.pixel_to_ray(o.pixel.x(), o.pixel.y());
    const double d2 = (pos - m.camera_in_body).squaredNorm();
    o.peak = std::min(noise.saturation, noise.intensity_at_1m * calibration_scale * facing / d2 *
                                            std::exp(noise.brightness_log_sigma * gauss(rng)));
    out.push_back(o);
  }
  // Two arm ends closer than 2 px on the image are one spot (the tracker merges tracks
  // closer than merge_px): only the brighter is decoded.
  std::vector<pipeline::LedObservation> merged;
  for (const auto& o : out) {
    bool hidden = false;
    for (const auto& q : out)
      hidden = hidden || (&q != &o && (q.pixel - o.pixel).norm() < 2 && q.peak > o.peak);
    if (!hidden) merged.push_back(o);
  }
  return merged;
}

inline pipeline::PoseEstimatorParams params_for(const Noise& n) {
  pipeline::PoseEstimatorParams p;
  p.pixel_sigma = n.pixel_sigma;
  p.intensity_at_1m = n.intensity_at_1m;
  p.brightness_log_sigma = n.brightness_log_sigma;
  p.calibration_log_sigma = n.calibration_log_sigma;
  p.saturation_level = n.saturation - 5;
  return p;
}

// A pose ahead of a forward camera: range r from the camera, within +-50 deg azimuth and
// +-10 deg elevation, any heading.
inline Truth draw_truth(double range, std::mt19937& rng, const pipeline::CameraMount& m) {
  std::uniform_real_distribution<double> az(-50, 50), el(-10, 10), hd(-M_PI, M_PI);
  const double a = az(rng) * M_PI / 180, e = el(rng) * M_PI / 180;
  const Eigen::Vector3d dir_cam(std::sin(a) * std::cos(e), -std::sin(e), std::cos(a) * std::cos(e));
  Truth t;
  t.position_body = m.camera_in_body + range * (m.body_from_camera * dir_cam);
  t.heading = hd(rng);
  return t;
}

inline double angle_error(double a, double b) { return std::abs(std::remainder(a - b, 2 * M_PI)); }

inline double quantile(std::vector<double> v, double q) {
  if (v.empty()) return NAN;
  std::sort(v.begin(), v.end());
  return v[std::min(v.size() - 1, std::size_t(q * double(v.size())))];
}

}  // namespace uvdar::test
