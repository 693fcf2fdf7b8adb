#pragma once
// Scores the neighbours' positions (issue #12 section 1, docs/pose.md) against the scene's
// truth, per distance step and transmitter: each mode's frame results go through the
// daemon's own NeighbourPositions (estimator and filter, the shipped [pose] settings), and
// what it reports for a transmitter's target is compared with where the scene put it.
//
// - The target types are the layouts the scene renders (fakes::led_geometry of each
//   transmitter, after the variant: a variant's LED board changes the frame size), not the
//   config's: the bench's transmitters carry signals 0 1 2 3 or any other order.
// - The camera is calibrated from the scene as an operator would calibrate it: intensity_at_1m
//   is the scene's peak at 1 m at its exposure, dark_level its sky level.
// - A transmitter is scored when its signals all belong to one target that no other
//   transmitter uses, with a layout validate_geometry() accepts (else pose_targets() says why).
//
// Figures per row (ScoreRow's pose fields), over the frames in which at least two LEDs of the
// target were decoded and seen (predicted tracks are no measurement; they are what the
// daemon estimates from):
// - distance error: | |reported| - |truth| | / |truth| of the target's centre, in %;
// - heading error: |reported - truth| wrapped to [0, 180] deg, over those frames whose
//   reported heading is known;
// - frames with one LED only: their distance error, separately.
#include <Eigen/Core>
#include <array>
#include <cstdint>
#include <map>
#include <string>
#include <vector>

#include "bench/scoring.hpp"
#include "fakes/scene.hpp"
#include "pipeline/neighbour_positions.hpp"

namespace uvdar::bench {

// | |estimate| - |truth| | / |truth| (NaN for a zero truth).
[[nodiscard]] double relative_distance_error(const Eigen::Vector3d& estimate, const Eigen::Vector3d& truth);
// |a - b| wrapped to [0, 180] degrees.
[[nodiscard]] double heading_error_deg(double estimate_rad, double truth_rad);
// The heading the daemon reports for a transmitter of the fake camera at `heading_deg`
// (0: its nose at the camera), seen by a camera with this mount: the yaw of the transmitter's
// nose in the observer's body frame (docs/pose.md: h + 180 deg for the forward mount).
[[nodiscard]] double truth_heading_rad(double heading_deg, const Eigen::Matrix3d& body_from_camera);

struct PoseTargets {
  pipeline::NeighbourPositionsConfig config;  // the shipped settings with the scene's layouts
  std::vector<int> target_of_transmitter;     // -1: the transmitter is not scored
  std::vector<std::string> notes;             // why a transmitter is not scored
};
// `base`: the shipped NeighbourPositionsConfig (estimator, filter, max_targets), regrouped
// for the scenario (below).
[[nodiscard]] PoseTargets pose_targets(const fakes::Scene& scene, const pipeline::NeighbourPositionsConfig& base);

// `base` for a scenario that groups its signals into drones its own way
// (fakes::Scenario::ids_per_target; 0 keeps base): the targets are renumbered, so the
// config's per-target types do not carry over (pose_targets() gives each scored target the
// layout the scene draws).
[[nodiscard]] pipeline::NeighbourPositionsConfig regrouped(pipeline::NeighbourPositionsConfig base, int ids_per_target,
                                                           int code_count);

// The bench's one camera, calibrated from the scene (see above).
[[nodiscard]] pipeline::PositionCamera scene_camera(const fakes::SceneModel& scene, const pipeline::CameraMount& mount,
                                                    std::uint16_t camera_id = 0);

class PoseScorer {
 public:
  // `scene` (the SceneModel the frames are rendered from) must outlive the scorer.
  PoseScorer(const fakes::Scenario& scenario, bool short_run, const fakes::SceneModel& scene, const PoseTargets& targets,
             pipeline::PositionCamera camera);
  // One frame result of the mode, in trigger order (missing frames are simply not added).
  void add(std::uint64_t seq, const pipeline::FrameResult& result);
  // Fills the pose fields of the rows of this scorer's scenario (matched by step and
  // transmitter); rows of transmitters not scored keep their NaN figures.
  void fill(std::vector<ScoreRow>& rows) const;

  [[nodiscard]] const std::vector<std::string>& notes() const { return notes_; }

 private:
  struct Bucket {
    std::uint64_t multi_frames = 0, multi_reported = 0, single_frames = 0;
    std::vector<float> distance_pct, heading_deg, single_distance_pct;
  };
  const fakes::Scenario& scenario_;
  bool short_run_;
  const fakes::SceneModel& scene_;
  std::vector<int> target_of_tx_;
  int ids_per_target_;
  pipeline::NeighbourPositions positions_;
  Eigen::Matrix3d body_from_camera_;
  std::vector<std::string> notes_;
  std::array<pipeline::NeighbourPosition, pipeline::kMaxTracks> out_{};
  std::map<std::pair<int, int>, Bucket> buckets_;  // (step, transmitter)
};

}  // namespace uvdar::bench
