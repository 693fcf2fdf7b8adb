#include "bench/pose_scoring.hpp"

#include <algorithm>
#include <bit>
#include <cmath>

namespace uvdar::bench {

namespace {

// The same percentile as the rest of the scores (scoring.cpp): the element at floor(p n).
double percentile(std::vector<float> v, double p) {
  if (v.empty()) return ScoreRow::kNone;
  const std::size_t k = std::min(v.size() - 1, std::size_t(p * double(v.size())));
  std::nth_element(v.begin(), v.begin() + long(k), v.end());
  return v[k];
}

}  // namespace

double relative_distance_error(const Eigen::Vector3d& estimate, const Eigen::Vector3d& truth) {
  const double t = truth.norm();
  if (!(t > 0)) return ScoreRow::kNone;
  return std::abs(estimate.norm() - t) / t;
}

double heading_error_deg(double estimate_rad, double truth_rad) {
  const double d = std::remainder(estimate_rad - truth_rad, 2 * M_PI);
  return std::abs(d) * 180.0 / M_PI;
}

double truth_heading_rad(double heading_deg, const Eigen::Matrix3d& body_from_camera) {
  // The fake camera's transmitter nose in the optical frame (fakes/scene.cpp): heading 0
  // points it at the camera (-z), positive turns it towards +x.
  const double yaw = heading_deg * M_PI / 180.0;
  const Eigen::Vector3d nose = body_from_camera * Eigen::Vector3d(std::sin(yaw), 0, -std::cos(yaw));
  return std::atan2(nose.y(), nose.x());
}

pipeline::NeighbourPositionsConfig regrouped(pipeline::NeighbourPositionsConfig base, int ids_per_target,
                                             int code_count) {
  if (ids_per_target <= 0 || ids_per_target == base.estimator.ids_per_target) return base;
  base.estimator.ids_per_target = ids_per_target;
  base.max_targets = std::max(1, (code_count + ids_per_target - 1) / ids_per_target);
  base.type_of_target.assign(std::size_t(base.max_targets), -1);
  return base;
}

PoseTargets pose_targets(const fakes::Scene& scene, const pipeline::NeighbourPositionsConfig& base) {
  PoseTargets out;
  out.config = base;
  const int per = std::max(1, base.estimator.ids_per_target);
  const std::size_t n = scene.transmitters.size();
  // Which targets each transmitter's signals belong to, and who else uses them.
  std::vector<std::vector<int>> targets(n);
  std::map<int, int> users;
  for (std::size_t i = 0; i < n; ++i) {
    for (int s : scene.transmitters[i].arm_signals)
      if (s >= 0 && std::find(targets[i].begin(), targets[i].end(), s / per) == targets[i].end())
        targets[i].push_back(s / per);
    for (int t : targets[i]) ++users[t];
  }
  out.target_of_transmitter.assign(n, -1);
  if (int(out.config.type_of_target.size()) < out.config.max_targets)
    out.config.type_of_target.resize(std::size_t(out.config.max_targets), -1);
  for (std::size_t i = 0; i < n; ++i) {
    const std::string who = "transmitter " + std::to_string(i) + ": ";
    if (targets[i].size() != 1) {
      out.notes.push_back(who + (targets[i].empty() ? "no LEDs" : "its signals belong to " + std::to_string(targets[i].size()) +
                                                                      " targets (ids_per_target " + std::to_string(per) + ")") +
                          ": positions not scored");
      continue;
    }
    const int t = targets[i].front();
    if (users[t] > 1) {
      out.notes.push_back(who + "another transmitter also blinks signals of target " + std::to_string(t) +
                          ": positions not scored");
      continue;
    }
    if (t >= out.config.max_targets) {
      out.notes.push_back(who + "target " + std::to_string(t) + " is beyond the code book's targets: positions not scored");
      continue;
    }
    pipeline::TargetGeometry g = fakes::led_geometry(scene.transmitters[i], per);
    g.name = "scene transmitter " + std::to_string(i);
    if (const std::string err = pipeline::validate_geometry(g, per); !err.empty()) {
      out.notes.push_back(who + "its layout is not one a pose can use (" + err + "): positions not scored");
      continue;
    }
    out.config.type_of_target[std::size_t(t)] = int(out.config.types.size());
    out.config.types.push_back(std::move(g));
    out.target_of_transmitter[i] = t;
  }
  return out;
}

pipeline::PositionCamera scene_camera(const fakes::SceneModel& scene, const pipeline::CameraMount& mount,
                                      std::uint16_t camera_id) {
  const fakes::Scene& s = scene.scene();
  pipeline::PositionCamera c;
  c.camera_id = camera_id;
  c.model = scene.model_ptr();
  c.mount = mount;
  // peak_at_1m is one LED on its axis at 1 m and 1000 us (fakes/scene.hpp); LEDs scale with
  // the exposure. The sky level is what a spot's peak stands on.
  c.intensity_at_1m = s.peak_at_1m * s.timing.exposure_us / 1000.0;
  c.dark_level = s.background.level;
  return c;
}

PoseScorer::PoseScorer(const fakes::Scenario& scenario, bool short_run, const fakes::SceneModel& scene,
                       const PoseTargets& targets, pipeline::PositionCamera camera)
    : scenario_(scenario),
      short_run_(short_run),
      scene_(scene),
      target_of_tx_(targets.target_of_transmitter),
      ids_per_target_(std::max(1, targets.config.estimator.ids_per_target)),
      positions_(targets.config, {camera}),
      body_from_camera_(camera.mount.body_from_camera),
      notes_(targets.notes) {
  if (!positions_.error().empty()) notes_.push_back("positions: " + positions_.error());
}

void PoseScorer::add(std::uint64_t seq, const pipeline::FrameResult& r) {
  const std::size_t n_out = positions_.process(r, out_);
  const int step = scenario_.step_of(seq, short_run_);
  const double t = scene_.trigger_time(seq);
  const auto& txs = scene_.scene().transmitters;
  const std::size_t tracks = std::min<std::size_t>(r.count, r.tracks.size());
  for (std::size_t tx = 0; tx < target_of_tx_.size() && tx < txs.size(); ++tx) {
    const int target = target_of_tx_[tx];
    if (target < 0) continue;
    // The target's LEDs decoded and seen in this frame (distinct local ids).
    std::uint32_t ids = 0;
    for (std::size_t i = 0; i < tracks; ++i) {
      const pipeline::TrackReport& k = r.tracks[i];
      if (k.signal >= 0 && k.target == target && !k.predicted) ids |= 1u << unsigned(k.signal % ids_per_target_);
    }
    const int leds = std::popcount(ids);
    if (leds == 0) continue;
    const pipeline::NeighbourPosition* p = nullptr;
    for (std::size_t i = 0; i < n_out; ++i)
      if (out_[i].target == target) p = &out_[i];
    Bucket& b = buckets_[{step, int(tx)}];
    const fakes::Pose truth = scene_.pose(txs[tx], t);
    if (leds == 1) {
      ++b.single_frames;
      if (p) b.single_distance_pct.push_back(float(100 * relative_distance_error(p->position_camera, truth.position)));
      continue;
    }
    ++b.multi_frames;
    if (!p) continue;
    ++b.multi_reported;
    b.distance_pct.push_back(float(100 * relative_distance_error(p->position_camera, truth.position)));
    if (p->heading_known)
      b.heading_deg.push_back(float(heading_error_deg(p->heading_rad, truth_heading_rad(truth.heading_deg, body_from_camera_))));
  }
}

void PoseScorer::fill(std::vector<ScoreRow>& rows) const {
  for (ScoreRow& row : rows) {
    if (row.scenario != scenario_.name) continue;
    const auto it = buckets_.find({row.step, row.transmitter});
    if (it == buckets_.end()) continue;
    const Bucket& b = it->second;
    row.pose_frames = b.multi_frames;
    row.pose_reported = b.multi_reported;
    row.heading_frames = b.heading_deg.size();
    row.single_led_frames = b.single_frames;
    row.distance_error_median_pct = percentile(b.distance_pct, 0.5);
    row.distance_error_p95_pct = percentile(b.distance_pct, 0.95);
    row.heading_error_median_deg = percentile(b.heading_deg, 0.5);
    row.heading_error_p95_deg = percentile(b.heading_deg, 0.95);
    row.single_led_distance_error_median_pct = percentile(b.single_distance_pct, 0.5);
    row.single_led_distance_error_p95_pct = percentile(b.single_distance_pct, 0.95);
  }
}

}  // namespace uvdar::bench
