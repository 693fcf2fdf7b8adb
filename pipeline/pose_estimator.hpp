#pragma once
// Relative position (and heading) of one neighbour from its decoded LEDs, seen by one camera.
//
// Model (docs/pose.md): the target is level with the observer (both fly with small roll and
// pitch), so its pose is its position t in the observer's body frame and its heading psi,
// the yaw of its nose about the common up axis relative to the observer's nose. Each local id
// of the geometry is one image point (an arm end). The estimate is the maximum-likelihood
// pose under
// - reprojection: each decoded LED's pixel is the projection of its arm end plus isotropic
//   Gaussian pixel noise (pixel_sigma); the residual is taken in the tangent plane of the
//   measured bearing and mapped to pixels through the camera model's local Jacobian;
// - photometry (thesis eq. 3.4): peak = I1 * s * sum(max(0, cos theta)) / d^2 with
//   log-normal noise (brightness_log_sigma); s is the calibration's unknown scale, log s
//   ~ N(0, calibration_log_sigma^2). Saturated peaks say nothing and are left out;
// - emission cones: every decoded LED must face the camera (a pose where it faces away is
//   not a solution).
// Levenberg-Marquardt gives the best centre for each heading of an even grid (the likelihood's
// profile over heading, which finds every minimum), then refines the best with all free. The
// covariance is the inverse of J^T J of the whitened residuals; where the heading is not sharp
// (two LEDs at the camera's height: range and heading trade) it is the grid's moment-matched
// mixture, weighted by likelihood. One decoded LED gives the bearing and a range
// from its brightness alone, with the spread over the headings that would show that LED.
//
// Reentrant: estimate() is const, allocates nothing, takes no lock and logs nothing.
#include <Eigen/Core>
#include <array>
#include <cstdint>
#include <span>

#include "pipeline/camera_model.hpp"
#include "pipeline/target_geometry.hpp"

namespace uvdar::pipeline {

// One decoded LED of a target, as the tracker reports it.
struct LedObservation {
  int signal = -1;                  // global signal id
  Eigen::Vector3d bearing{0, 0, 1}; // unit ray, camera optical frame (pixel_to_ray of the pixel)
  Eigen::Vector2d pixel{0, 0};      // sub-pixel centroid
  double peak = 0;                  // peak above background, grey levels; <= 0 or NaN: unknown
};

// Where the camera sits on the observer: body = body_from_camera * optical + camera_in_body.
struct CameraMount {
  Eigen::Matrix3d body_from_camera = Eigen::Matrix3d::Identity();
  Eigen::Vector3d camera_in_body{0, 0, 0};
};

struct PoseEstimatorParams {
  int ids_per_target = 4;
  double pixel_sigma = 0.2;            // px, centroid noise (docs/pose.md)
  // Calibration: peak above background of one LED on its axis at 1 m, at this camera's
  // exposure and gain (grey levels * m^2). 0 = uncalibrated: no photometry, and one LED
  // alone gives no estimate.
  double intensity_at_1m = 0;
  double brightness_log_sigma = 0.25;  // per-LED peak noise (sub-pixel phase of the spot, on fraction)
  double calibration_log_sigma = 0.3;  // how far the calibration may be off
  double saturation_level = 250;       // peaks at or above this are clipped: no photometry
  double min_facing = 0.05;            // sum of cos(theta) below this: the LED is not seen
  int start_headings = 36;             // headings of the likelihood profile (10 deg), at most 72
  int max_iterations = 40;
  double max_heading_sigma_rad = 0.26; // 15 deg: above this the heading is "unknown"
  double min_range_m = 0.5, max_range_m = 200;
};

struct PoseEstimate {
  int target = -1;
  Eigen::Vector3d position_camera{0, 0, 0};  // target centre, camera optical frame, m
  Eigen::Matrix3d covariance_camera = Eigen::Matrix3d::Zero();
  Eigen::Vector3d position_body{0, 0, 0};    // observer body frame (FLU), m
  Eigen::Matrix3d covariance_body = Eigen::Matrix3d::Zero();
  bool heading_known = false;
  double heading_rad = 0;        // target nose relative to the observer's, about up, (-pi, pi]
  double heading_sigma_rad = 0;  // 1 sigma; meaningful when heading_known
  std::uint32_t leds_used = 0;   // bit k: local id k took part
  int led_count = 0;             // image points used
  bool from_brightness = false;  // one LED: range from its brightness only
  double rms_px = 0;             // reprojection error of the chosen solution
  int ignored = 0;               // observations left out (other target, unknown id, NaN, duplicate)
};

class PoseEstimator {
 public:
  // The geometry must pass validate_geometry(geometry, params.ids_per_target); an invalid one
  // gives an estimator that never estimates (error() says why). `model` must outlive it.
  PoseEstimator(const TargetGeometry& geometry, const CameraModel& model, CameraMount mount,
                PoseEstimatorParams params);

  [[nodiscard]] const std::string& error() const { return error_; }
  [[nodiscard]] const PoseEstimatorParams& params() const { return params_; }

  // Estimates target `target` from the observations (any order; signals of other targets,
  // unknown local ids, non-finite values and duplicates are ignored). False: no estimate
  // (nothing usable, or no pose explains the points); `out` is then left unspecified.
  bool estimate(int target, std::span<const LedObservation> observations, PoseEstimate& out) const;

  // The relative range sigma (of log range) a single LED's estimate states, for local id k.
  [[nodiscard]] double single_led_log_range_sigma(int local_id) const;

  struct Group {
    Eigen::Vector3d position{0, 0, 0};  // body frame of the target
    std::array<Eigen::Vector3d, kMaxGeometryLeds> axes{};
    int axis_count = 0;
    bool present = false;
    // Single-LED statistics over the headings that show this group (far field, level).
    double mean_half_log_facing = 0, var_half_log_facing = 0;
    double centre_along = 0, var_along = 0, var_across = 0, var_up = 0;
  };

 private:
  struct Point;
  struct Solution;
  bool single_led(const Point& p, PoseEstimate& out) const;
  double cost(const Point* pts, int n, const double* x, bool* valid) const;
  int residuals(const Point* pts, int n, const double* x, double* r) const;
  double facing(int group, const Eigen::Vector3d& centre_body, double heading, Eigen::Vector3d* led_body) const;
  void finish(PoseEstimate& out) const;

  std::string error_;
  const CameraModel& model_;
  CameraMount mount_;
  Eigen::Matrix3d camera_from_body_;
  PoseEstimatorParams params_;
  std::array<Group, kMaxLocalIds> groups_{};
  double log_intensity_ = 0;
  bool photometry_ = false;
};

}  // namespace uvdar::pipeline
