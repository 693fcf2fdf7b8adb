#pragma once
// One constant-velocity Kalman filter per target, in the observer's body frame. Time is the
// trigger sequence (frames), as in the tracker, never wall-clock: velocity is metres per
// frame and the process noise is a white acceleration in metres per frame^2. Every camera's
// PoseEstimate of a target (already in the body frame, through its mount) updates the same
// filter, so a target seen by two cameras fuses both.
//
// - Position: state (p, v), discrete white-noise acceleration Q = q [dt^4/4, dt^3/2; dt^3/2, dt^2]
//   per axis, q = accel_sigma^2.
// - Heading: state (psi, psi rate), the same model with heading_accel_sigma; updated only by
//   estimates whose heading is known, with the innovation wrapped to (-pi, pi].
// - A measurement whose Mahalanobis distance exceeds the gate is refused; after
//   reinit_after_refusals refusals in a row the filter restarts from the next measurement;
//   an accepted measurement breaks the row only if it is as sharp as the refused ones.
//   A target without a measurement for max_coast_frames is dropped.
// - A measurement older than the newest one (another camera's earlier frame) is applied at
//   the newest time: the filter never runs backwards.
//
// Thread-bound. update() and state() allocate nothing, take no lock and log nothing.
#include <Eigen/Core>
#include <cstdint>
#include <vector>

#include "pipeline/pose_estimator.hpp"

namespace uvdar::pipeline {

struct TargetFilterParams {
  // 0.0008 m/frame^2 = about 3 m/s^2 at 60 Hz (a drone manoeuvring briskly).
  double accel_sigma = 8e-4;
  double heading_accel_sigma = 2e-4;      // rad/frame^2 (about 0.7 rad/s^2 at 60 Hz)
  double initial_velocity_sigma = 0.1;    // m/frame (6 m/s at 60 Hz)
  double initial_heading_rate_sigma = 0.02;  // rad/frame
  double gate_chi2 = 16.27;               // 3 dof, 99.9 %
  int reinit_after_refusals = 5;
  int max_coast_frames = 120;
};

struct TargetState {
  int target = -1;
  Eigen::Vector3d position{0, 0, 0};   // body frame, m
  Eigen::Vector3d velocity{0, 0, 0};   // m per frame
  Eigen::Matrix3d position_covariance = Eigen::Matrix3d::Zero();
  bool heading_known = false;
  double heading_rad = 0, heading_sigma_rad = 0;
  std::uint64_t last_update_seq = 0;
  int updates = 0;
};

class TargetFilter {
 public:
  explicit TargetFilter(TargetFilterParams params = {}) : params_(params) {}
  // True if the measurement was used (started the filter or passed the gate).
  bool update(std::uint64_t seq, const PoseEstimate& m);
  // The state predicted to `seq`; false if there is none (never seen, or coasted too long).
  bool state(std::uint64_t seq, TargetState& out) const;
  [[nodiscard]] bool active() const { return active_; }
  [[nodiscard]] int refused() const { return refused_total_; }
  void reset() { active_ = false, heading_active_ = false, refusals_ = 0; }

 private:
  void predict_to(std::uint64_t seq);
  TargetFilterParams params_;
  bool active_ = false, heading_active_ = false;
  int target_ = -1;
  std::uint64_t seq_ = 0, last_update_seq_ = 0;
  Eigen::Matrix<double, 6, 1> x_ = Eigen::Matrix<double, 6, 1>::Zero();
  Eigen::Matrix<double, 6, 6> P_ = Eigen::Matrix<double, 6, 6>::Zero();
  Eigen::Vector2d h_ = Eigen::Vector2d::Zero();
  Eigen::Matrix2d Ph_ = Eigen::Matrix2d::Zero();
  int refusals_ = 0, refused_total_ = 0, updates_ = 0;
  double refused_trace_ = 0;  // the sharpest refused measurement's covariance trace, this streak
};

// One filter per target id 0..max_targets-1, allocated at construction.
class TargetFilterBank {
 public:
  TargetFilterBank(int max_targets, TargetFilterParams params);
  bool update(std::uint64_t seq, const PoseEstimate& m);
  bool state(int target, std::uint64_t seq, TargetState& out) const;
  [[nodiscard]] int size() const { return int(filters_.size()); }

 private:
  std::vector<TargetFilter> filters_;
};

}  // namespace uvdar::pipeline
