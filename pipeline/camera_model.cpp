#include "pipeline/camera_model.hpp"

#include "pipeline/frame_limits.hpp"

#include <cmath>
#include <filesystem>
#include <fstream>
#include <sstream>

namespace uvdar::pipeline {

namespace {

constexpr std::uintmax_t kMaxCalibrationBytes = 1u << 20;

class Pinhole final : public CameraModel {
 public:
  Pinhole(int w, int h, Intrinsics k, std::array<double, 5> d) : CameraModel(w, h), k_(k), d_(d) {}

  Eigen::Vector3d pixel_to_ray(double u, double v) const override {
    const double xd = (u - k_.cx) / k_.fx, yd = (v - k_.cy) / k_.fy;
    // Fixed-point inversion of the distortion, as cv::undistortPoints does.
    double x = xd, y = yd;
    for (int i = 0; i < 20; ++i) {
      const double r2 = x * x + y * y;
      const double radial = 1 + r2 * (d_[0] + r2 * (d_[1] + r2 * d_[4]));
      const double dx = 2 * d_[2] * x * y + d_[3] * (r2 + 2 * x * x);
      const double dy = d_[2] * (r2 + 2 * y * y) + 2 * d_[3] * x * y;
      x = (xd - dx) / radial;
      y = (yd - dy) / radial;
    }
    return Eigen::Vector3d(x, y, 1).normalized();
  }

  std::optional<Eigen::Vector2d> ray_to_pixel(const Eigen::Vector3d& r) const override {
    if (r.z() <= 1e-9) return std::nullopt;
    const double x = r.x() / r.z(), y = r.y() / r.z();
    const double r2 = x * x + y * y;
    const double radial = 1 + r2 * (d_[0] + r2 * (d_[1] + r2 * d_[4]));
    const double xd = x * radial + 2 * d_[2] * x * y + d_[3] * (r2 + 2 * x * x);
    const double yd = y * radial + d_[2] * (r2 + 2 * y * y) + 2 * d_[3] * x * y;
    return Eigen::Vector2d(k_.fx * xd + k_.cx, k_.fy * yd + k_.cy);
  }

  std::string describe() const override { return "pinhole (radial-tangential)"; }

 private:
  Intrinsics k_;
  std::array<double, 5> d_;
};

class Fisheye final : public CameraModel {
 public:
  Fisheye(int w, int h, Intrinsics k, std::array<double, 4> d) : CameraModel(w, h), k_(k), d_(d) {}

  double distort(double t) const {
    const double t2 = t * t;
    return t * (1 + t2 * (d_[0] + t2 * (d_[1] + t2 * (d_[2] + t2 * d_[3]))));
  }

  Eigen::Vector3d pixel_to_ray(double u, double v) const override {
    const double xd = (u - k_.cx) / k_.fx, yd = (v - k_.cy) / k_.fy;
    const double td = std::hypot(xd, yd);
    if (td < 1e-12) return {0, 0, 1};
    double t = td;  // Newton on distort(t) = td
    for (int i = 0; i < 20; ++i) {
      const double t2 = t * t;
      const double deriv = 1 + t2 * (3 * d_[0] + t2 * (5 * d_[1] + t2 * (7 * d_[2] + t2 * 9 * d_[3])));
      const double step = (distort(t) - td) / deriv;
      t -= step;
      if (std::abs(step) < 1e-12) break;
    }
    const double s = std::sin(t) / td;
    return Eigen::Vector3d(xd * s, yd * s, std::cos(t)).normalized();
  }

  std::optional<Eigen::Vector2d> ray_to_pixel(const Eigen::Vector3d& r) const override {
    const double rxy = std::hypot(r.x(), r.y());
    const double theta = std::atan2(rxy, r.z());
    if (theta > 1.7) return std::nullopt;  // past ~97 deg the polynomial is not trusted
    if (rxy < 1e-12) return Eigen::Vector2d(k_.cx, k_.cy);
    const double td = distort(theta);
    return Eigen::Vector2d(k_.fx * td * r.x() / rxy + k_.cx, k_.fy * td * r.y() / rxy + k_.cy);
  }

  std::string describe() const override { return "fisheye (equidistant)"; }

 private:
  Intrinsics k_;
  std::array<double, 4> d_;
};

class Ocam final : public CameraModel {
 public:
  explicit Ocam(OcamCalibration c) : CameraModel(c.width, c.height), c_(std::move(c)) {}

  Eigen::Vector3d pixel_to_ray(double u, double v) const override {
    // OCamCalib works in (row, column); its z points away from the scene.
    const double inv_det = 1.0 / (c_.c - c_.d * c_.e);
    const double dr = v - c_.xc, dc = u - c_.yc;
    const double xp = inv_det * (dr - c_.d * dc);
    const double yp = inv_det * (-c_.e * dr + c_.c * dc);
    const double rho = std::hypot(xp, yp);
    double zp = 0, rp = 1;
    for (double a : c_.pol) { zp += a * rp; rp *= rho; }
    const Eigen::Vector3d ocam = Eigen::Vector3d(xp, yp, zp).normalized();
    return {ocam.y(), ocam.x(), -ocam.z()};  // optical frame: x right, y down, z forward
  }

  std::optional<Eigen::Vector2d> ray_to_pixel(const Eigen::Vector3d& r) const override {
    const double X = r.y(), Y = r.x(), Z = -r.z();  // back to OCamCalib's axes
    const double norm = std::hypot(X, Y);
    if (norm < 1e-12) return Eigen::Vector2d(c_.yc, c_.xc);
    const double theta = std::atan(Z / norm);
    double rho = 0, tp = 1;
    for (double a : c_.invpol) { rho += a * tp; tp *= theta; }
    const double x = X / norm * rho, y = Y / norm * rho;
    const double row = x * c_.c + y * c_.d + c_.xc;
    const double col = x * c_.e + y + c_.yc;
    if (rho < 0) return std::nullopt;
    return Eigen::Vector2d(col, row);
  }

  std::string describe() const override { return "OCamCalib (Scaramuzza)"; }

 private:
  OcamCalibration c_;
};

}  // namespace

std::unique_ptr<CameraModel> make_pinhole(int w, int h, Intrinsics k, std::array<double, 5> d) {
  return std::make_unique<Pinhole>(w, h, k, d);
}
std::unique_ptr<CameraModel> make_fisheye(int w, int h, Intrinsics k, std::array<double, 4> d) {
  return std::make_unique<Fisheye>(w, h, k, d);
}
std::unique_ptr<CameraModel> make_ocam(OcamCalibration c) { return std::make_unique<Ocam>(std::move(c)); }

OcamCalibration::ParseResult OcamCalibration::parse(std::string_view text, const std::string& source) {
  // Five blocks of numbers, in order, each on one non-comment line: "N a0..aN-1",
  // "M b0..bM-1", "row col", "c d e", "height width".
  ParseResult r;
  int line_no = 0, block = 0;
  while (!text.empty() && block < 5) {
    const std::size_t nl = text.find('\n');
    std::string line(text.substr(0, nl));
    text = nl == std::string_view::npos ? std::string_view{} : text.substr(nl + 1);
    ++line_no;
    if (const std::size_t hash = line.find('#'); hash != std::string::npos) line.resize(hash);
    std::istringstream in(line);
    std::vector<double> nums;
    double v;
    while (in >> v) nums.push_back(v);
    if (!in.eof()) {
      r.error = source + ":" + std::to_string(line_no) + ": expected numbers, found '" + line + "'";
      return r;
    }
    if (nums.empty()) continue;
    const auto fail = [&](const std::string& what) {
      r.error = source + ":" + std::to_string(line_no) + ": " + what;
      return r;
    };
    // A NaN or infinite coefficient would put NaN bearings on the wire for every LED.
    for (const double x : nums)
      if (!std::isfinite(x)) return fail("non-finite number in the calibration (nan or inf): re-export it");
    switch (block) {
      case 0:
      case 1: {
        const double count = nums[0];
        if (!(count >= 1 && count <= double(nums.size() - 1)) || count != std::floor(count) ||
            std::size_t(count) != nums.size() - 1)
          return fail("polynomial block: the first number must count the coefficients that follow");
        (block == 0 ? r.calib.pol : r.calib.invpol).assign(nums.begin() + 1, nums.end());
        break;
      }
      case 2:
        if (nums.size() != 2) return fail("centre block needs two numbers: row column");
        r.calib.xc = nums[0];
        r.calib.yc = nums[1];
        break;
      case 3:
        if (nums.size() != 3) return fail("affine block needs three numbers: c d e");
        // pixel_to_ray divides by the affine matrix's determinant.
        if (!(std::abs(nums[0] - nums[1] * nums[2]) > 1e-9))
          return fail("affine block: c - d*e must not be zero (c is 1 for an undistorted sensor)");
        r.calib.c = nums[0];
        r.calib.d = nums[1];
        r.calib.e = nums[2];
        break;
      case 4:
        if (nums.size() != 2 || nums[0] != std::floor(nums[0]) || nums[1] != std::floor(nums[1]))
          return fail("size block needs: height width (whole numbers)");
        // Range-checked as doubles first: an int cast of 1e300 is undefined behaviour.
        if (!(nums[0] >= 1 && nums[0] <= kMaxFrameSide && nums[1] >= 1 && nums[1] <= kMaxFrameSide))
          return fail("size block: height and width must be 1 to " + std::to_string(kMaxFrameSide));
        if (std::string err = frame_size_error(std::int64_t(nums[1]), std::int64_t(nums[0])); !err.empty())
          return fail("size block: " + err);
        r.calib.height = int(nums[0]);
        r.calib.width = int(nums[1]);
        break;
    }
    ++block;
  }
  if (block < 5)
    r.error = source + ": incomplete OCamCalib file (found " + std::to_string(block) +
              " of 5 blocks: direct polynomial, inverse polynomial, centre, affine, size)";
  return r;
}

OcamCalibration::ParseResult OcamCalibration::load(const std::string& path) {
  std::ifstream in(path);
  if (!in) {
    ParseResult r;
    r.error = path + ": cannot open the calibration file";
    return r;
  }
  std::error_code ec;
  if (!std::filesystem::is_regular_file(path, ec) || std::filesystem::file_size(path, ec) > kMaxCalibrationBytes || ec) {
    ParseResult r;
    r.error = path + ": not a regular file of at most " + std::to_string(kMaxCalibrationBytes >> 10) +
              " KiB (an OCamCalib calib_results.txt is a few lines)";
    return r;
  }
  std::stringstream ss;
  ss << in.rdbuf();
  return parse(ss.str(), path);
}

std::string_view builtin_uvdar_fisheye_calibration() {
  return R"(#polynomial coefficients for the DIRECT mapping function
5 -2.595400e+02 0.000000e+00 1.627000e-03 -2.328000e-06 6.600000e-09
#polynomial coefficients for the inverse mapping function
12 388.573293 220.936660 -10.145601 31.462533 17.793196 -0.000614 14.857990 2.501507 -29.042429 -29.455833 -11.306849 -1.590603
#center: "row" and "column", starting from 0 (C convention)
229.580000 364.430000
#affine parameters "c", "d", "e"
1.000314 -0.000012 -0.000158
#image size: "height" and "width"
480 752
)";
}

}  // namespace uvdar::pipeline
