#include "pipeline/neighbour_positions.hpp"

#include <algorithm>
#include <cmath>

namespace uvdar::pipeline {

NeighbourPositions::NeighbourPositions(NeighbourPositionsConfig config, std::vector<PositionCamera> cameras)
    : config_(std::move(config)), bank_(config_.max_targets, config_.filter) {
  if (config_.types.empty()) config_.types.push_back(uvdar_px4_quadrotor());
  if (config_.default_type < 0 || config_.default_type >= int(config_.types.size())) config_.default_type = 0;
  for (PositionCamera& pc : cameras) {
    Camera c;
    c.spec = std::move(pc);
    c.camera_from_body = c.spec.mount.body_from_camera.transpose();
    PoseEstimatorParams p = config_.estimator;
    p.intensity_at_1m = c.spec.intensity_at_1m;
    for (const TargetGeometry& g : config_.types) {
      c.per_type.push_back(std::make_unique<PoseEstimator>(g, *c.spec.model, c.spec.mount, p));
      if (!c.per_type.back()->error().empty() && error_.empty())
        error_ = "target type '" + g.name + "': " + c.per_type.back()->error();
    }
    cameras_.push_back(std::move(c));
  }
  observations_.resize(kMaxTracks);
  targets_.resize(kMaxTracks);
}

int NeighbourPositions::type_of(int target) const {
  if (target >= 0 && target < int(config_.type_of_target.size())) {
    const int t = config_.type_of_target[std::size_t(target)];
    if (t >= 0 && t < int(config_.types.size())) return t;
  }
  return config_.default_type;
}

std::size_t NeighbourPositions::process(const FrameResult& r, std::span<NeighbourPosition> out) {
  Camera* cam = nullptr;
  for (Camera& c : cameras_)
    if (c.spec.camera_id == r.meta.camera_id) cam = &c;
  if (!cam || out.empty()) return 0;
  const std::size_t tracks = std::min<std::size_t>(r.count, r.tracks.size());
  // The frame's targets: every target with a decoded track, ascending.
  std::size_t n_targets = 0;
  for (std::size_t i = 0; i < tracks; ++i) {
    const TrackReport& t = r.tracks[i];
    if (t.signal < 0 || t.target < 0 || t.target >= config_.max_targets) continue;
    if (std::find(targets_.begin(), targets_.begin() + std::ptrdiff_t(n_targets), int(t.target)) !=
        targets_.begin() + std::ptrdiff_t(n_targets))
      continue;
    targets_[n_targets++] = t.target;
  }
  std::sort(targets_.begin(), targets_.begin() + std::ptrdiff_t(n_targets));

  const std::uint64_t seq = r.meta.trigger_seq;
  std::size_t written = 0;
  for (std::size_t k = 0; k < n_targets && written < out.size(); ++k) {
    const int target = targets_[k];
    std::size_t n_obs = 0;
    for (std::size_t i = 0; i < tracks; ++i) {
      const TrackReport& t = r.tracks[i];
      if (t.target != target || t.signal < 0 || t.predicted) continue;  // a predicted track was not seen
      LedObservation& o = observations_[n_obs++];
      o.signal = t.signal;
      o.bearing = Eigen::Vector3d(t.bearing_camera[0], t.bearing_camera[1], t.bearing_camera[2]);
      const double norm = o.bearing.norm();
      if (norm > 0) o.bearing /= norm;  // float on the way: the estimator wants a unit vector
      o.pixel = Eigen::Vector2d(t.x, t.y);
      o.peak = std::max(0.0, double(t.peak) - cam->spec.dark_level);
    }
    NeighbourPosition& np = out[written];
    np = NeighbourPosition{};
    np.target = target;
    if (n_obs > 0) {
      PoseEstimate e;
      const PoseEstimator& est = *cam->per_type[std::size_t(type_of(target))];
      if (est.estimate(target, std::span<const LedObservation>(observations_.data(), n_obs), e)) {
        ++stats_.estimates;
        np.measured = bank_.update(seq, e);
        if (!np.measured) ++stats_.refused;
        np.from_brightness = e.from_brightness;
        np.leds_used = e.leds_used;
        np.led_count = e.led_count;
      } else {
        ++stats_.no_estimate;
      }
    }
    TargetState s;
    if (!bank_.state(target, seq, s)) continue;
    np.position_body = s.position;
    np.covariance_body = s.position_covariance;
    np.velocity_body = s.velocity;
    const Eigen::Matrix3d& c = cam->camera_from_body;
    np.position_camera = c * (s.position - cam->spec.mount.camera_in_body);
    np.covariance_camera = c * s.position_covariance * c.transpose();
    np.heading_known = s.heading_known;
    np.heading_rad = s.heading_rad;
    np.heading_sigma_rad = s.heading_sigma_rad;
    ++written;
  }
  return written;
}

}  // namespace uvdar::pipeline
