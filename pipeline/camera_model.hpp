#pragma once
// Lens models: pixel <-> unit ray in the camera's optical frame (x right, y down, z forward).
// Three models: pinhole with radial-tangential distortion (OpenCV's convention), OpenCV's
// fisheye (equidistant with k1..k4), and Scaramuzza's OCamCalib, read directly from UVDAR's
// calib_results_*.txt files.
//
// Reentrant: all methods are const and allocation-free.
#include <Eigen/Core>
#include <array>
#include <memory>
#include <optional>
#include <string>
#include <string_view>
#include <vector>

namespace uvdar::pipeline {

class CameraModel {
 public:
  virtual ~CameraModel() = default;
  // Unit ray through the pixel position (x = column, y = row, sub-pixel, origin top-left).
  [[nodiscard]] virtual Eigen::Vector3d pixel_to_ray(double x, double y) const = 0;
  // Pixel where a ray lands, or nothing if it is outside the model's field of view.
  [[nodiscard]] virtual std::optional<Eigen::Vector2d> ray_to_pixel(const Eigen::Vector3d& ray) const = 0;
  [[nodiscard]] virtual std::string describe() const = 0;
  [[nodiscard]] int width() const { return width_; }
  [[nodiscard]] int height() const { return height_; }

 protected:
  CameraModel(int w, int h) : width_(w), height_(h) {}
  int width_, height_;
};

struct Intrinsics {
  double fx = 0, fy = 0, cx = 0, cy = 0;
};

// k1, k2, p1, p2, k3 as OpenCV orders them.
std::unique_ptr<CameraModel> make_pinhole(int width, int height, Intrinsics k,
                                          std::array<double, 5> distortion);
// k1..k4 of cv::fisheye.
std::unique_ptr<CameraModel> make_fisheye(int width, int height, Intrinsics k,
                                          std::array<double, 4> distortion);

struct OcamCalibration {
  std::vector<double> pol;     // direct polynomial a0..aN-1 (cam2world)
  std::vector<double> invpol;  // inverse polynomial (world2cam)
  double xc = 0, yc = 0;       // centre: row, column
  double c = 1, d = 0, e = 0;  // affine
  int height = 0, width = 0;

  struct ParseResult;
  static ParseResult parse(std::string_view text, const std::string& source);
  static ParseResult load(const std::string& path);
};
struct OcamCalibration::ParseResult {
  OcamCalibration calib;
  std::string error;  // "source:line: what"; empty on success
  [[nodiscard]] bool ok() const { return error.empty(); }
};
std::unique_ptr<CameraModel> make_ocam(OcamCalibration calib);

// UVDAR's public UV fisheye calibration (752x480), used by the built-in demo.
std::string_view builtin_uvdar_fisheye_calibration();

}  // namespace uvdar::pipeline
