#pragma once
// Where each neighbour is, over every camera: for each frame result, the decoded tracks of
// each target go through that camera's PoseEstimator (for the target's geometry), and the
// estimate updates the target's one TargetFilter, shared by all cameras (fusing them). The
// frame's output is the filtered state of every target with a decoded track in that frame,
// seen from that camera (its optical frame) and in the body frame. docs/pose.md.
//
// Runs where the frame results of all cameras meet (the daemon's network thread), once per
// frame and target, never per pixel. Thread-bound. process() allocates nothing, takes no
// lock and logs nothing: everything is sized at construction.
#include <Eigen/Core>
#include <cstdint>
#include <memory>
#include <span>
#include <string>
#include <vector>

#include "pipeline/camera_pipeline.hpp"
#include "pipeline/pose_estimator.hpp"
#include "pipeline/target_filter.hpp"
#include "pipeline/target_geometry.hpp"

namespace uvdar::pipeline {

struct PositionCamera {
  std::uint16_t camera_id = 0;
  std::shared_ptr<const CameraModel> model;
  CameraMount mount;
  double intensity_at_1m = 0;  // this camera's photometric calibration (PoseEstimatorParams)
  double dark_level = 0;       // subtracted from a track's peak (the peak above background)
};

struct NeighbourPositionsConfig {
  PoseEstimatorParams estimator;  // intensity_at_1m is taken per camera
  TargetFilterParams filter;
  // Target types; a target uses types[type_of_target[target]], or types[default_type] when
  // it is not listed (type_of_target shorter, or -1).
  std::vector<TargetGeometry> types{uvdar_px4_quadrotor()};
  std::vector<int> type_of_target;
  int default_type = 0;
  int max_targets = 64;  // target ids 0..max_targets-1 get a filter; others are ignored
};

struct NeighbourPosition {
  int target = -1;
  Eigen::Vector3d position_camera{0, 0, 0};  // optical frame of the reporting camera, m
  Eigen::Matrix3d covariance_camera = Eigen::Matrix3d::Zero();
  Eigen::Vector3d position_body{0, 0, 0};    // observer body frame (FLU), m
  Eigen::Matrix3d covariance_body = Eigen::Matrix3d::Zero();
  Eigen::Vector3d velocity_body{0, 0, 0};    // m per frame
  bool heading_known = false;
  double heading_rad = 0, heading_sigma_rad = 0;
  bool measured = false;         // this camera's estimate of this frame updated the filter
  bool from_brightness = false;  // that estimate was one LED's (range from brightness only)
  std::uint32_t leds_used = 0;   // bit k: local id k took part in this frame's estimate
  int led_count = 0;
};

struct NeighbourPositionsStats {
  std::uint64_t estimates = 0;   // estimates made (one camera, one frame, one target)
  std::uint64_t no_estimate = 0; // decoded LEDs that gave none
  std::uint64_t refused = 0;     // estimates the filter's gate refused
};

class NeighbourPositions {
 public:
  NeighbourPositions(NeighbourPositionsConfig config, std::vector<PositionCamera> cameras);

  // Empty if every geometry is usable, else why (the config reader checks them first).
  [[nodiscard]] const std::string& error() const { return error_; }

  // Estimates and filters the targets of one frame result; writes the frame's targets to
  // `out` (at most out.size(), ascending target id) and returns how many. A result of a
  // camera not given at construction gives none.
  std::size_t process(const FrameResult& result, std::span<NeighbourPosition> out);

  [[nodiscard]] const NeighbourPositionsStats& stats() const { return stats_; }

 private:
  struct Camera {
    PositionCamera spec;
    Eigen::Matrix3d camera_from_body;
    std::vector<std::unique_ptr<PoseEstimator>> per_type;
  };
  int type_of(int target) const;

  NeighbourPositionsConfig config_;
  std::vector<Camera> cameras_;
  TargetFilterBank bank_;
  std::string error_;
  NeighbourPositionsStats stats_;
  std::vector<LedObservation> observations_;  // kMaxTracks, reused
  std::vector<int> targets_;                  // kMaxTracks, reused
};

}  // namespace uvdar::pipeline
