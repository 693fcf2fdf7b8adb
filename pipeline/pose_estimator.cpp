#include "pipeline/pose_estimator.hpp"

#include <Eigen/Cholesky>
#include <Eigen/Geometry>
#include <Eigen/LU>
#include <algorithm>
#include <cmath>
#include <limits>

namespace uvdar::pipeline {
namespace {

constexpr int kParams = 5;  // t (3, body frame), heading, log calibration scale
constexpr int kMaxResiduals = 3 * kMaxLocalIds + 1;
constexpr int kMaxStarts = 72;

double wrap(double a) {
  a = std::remainder(a, 2 * M_PI);
  return a <= -M_PI ? a + 2 * M_PI : a;
}

Eigen::Vector3d yawed(double c, double s, const Eigen::Vector3d& v) {
  return {c * v.x() - s * v.y(), s * v.x() + c * v.y(), v.z()};
}

using Vec5 = Eigen::Matrix<double, kParams, 1>;
using Mat5 = Eigen::Matrix<double, kParams, kParams>;

}  // namespace

struct PoseEstimator::Point {
  int group = 0;
  Eigen::Vector3d b{0, 0, 1}, e1{1, 0, 0}, e2{0, 1, 0};  // camera frame
  Eigen::Matrix2d pixels_per_tangent = Eigen::Matrix2d::Identity();
  Eigen::Matrix2d tangent_per_pixel = Eigen::Matrix2d::Identity();
  double log_peak = 0;
  double peak = 0;
  bool photometric = false;
};

struct PoseEstimator::Solution {
  Vec5 x = Vec5::Zero();
  double cost = 0;
  Eigen::Matrix4d cov = Eigen::Matrix4d::Zero();  // t, heading
};

PoseEstimator::PoseEstimator(const TargetGeometry& geometry, const CameraModel& model, CameraMount mount,
                             PoseEstimatorParams params)
    : model_(model), mount_(mount), camera_from_body_(mount.body_from_camera.transpose()), params_(params) {
  error_ = validate_geometry(geometry, params_.ids_per_target);
  const auto bad = [](double v) { return !std::isfinite(v) || v <= 0; };
  if (error_.empty() && (bad(params_.pixel_sigma) || bad(params_.brightness_log_sigma) ||
                         bad(params_.calibration_log_sigma) || !std::isfinite(params_.intensity_at_1m) ||
                         params_.intensity_at_1m < 0 || bad(params_.min_facing) || bad(params_.min_range_m) ||
                         !(params_.max_range_m > params_.min_range_m) || bad(params_.max_heading_sigma_rad)))
    error_ = "pose estimator: sigmas, ranges and min_facing must be finite and positive";
  if (error_.empty() && !(mount_.body_from_camera.allFinite() && mount_.camera_in_body.allFinite() &&
                          std::abs(mount_.body_from_camera.determinant() - 1) < 1e-6))
    error_ = "pose estimator: body_from_camera must be a finite rotation";
  params_.start_headings = std::clamp(params_.start_headings, 1, kMaxStarts);
  params_.max_iterations = std::clamp(params_.max_iterations, 1, 500);
  if (!error_.empty()) return;
  photometry_ = params_.intensity_at_1m > 0;
  log_intensity_ = photometry_ ? std::log(params_.intensity_at_1m) : 0;

  std::array<int, kMaxLocalIds> members{};
  for (const LedSpec& l : geometry.leds) {
    Group& g = groups_[std::size_t(l.local_id)];
    g.position += l.position;
    g.axes[std::size_t(g.axis_count++)] = emission_axis(l);
    g.present = true;
    ++members[std::size_t(l.local_id)];
  }
  for (int k = 0; k < kMaxLocalIds; ++k) {
    Group& g = groups_[std::size_t(k)];
    if (!g.present) continue;
    g.position /= double(members[std::size_t(k)]);
    // One LED alone: what its brightness and position say about the centre, averaged over
    // the (uniformly likely) headings from which the camera would see it, far away and level.
    constexpr int kSteps = 3600;
    double n = 0, sh = 0, shh = 0, sa = 0, saa = 0, sc = 0, scc = 0;
    for (int i = 0; i < kSteps; ++i) {
      const double a = 2 * M_PI * (i + 0.5) / kSteps;
      const Eigen::Vector3d to_cam(std::cos(a), std::sin(a), 0);
      double f = 0;
      for (int j = 0; j < g.axis_count; ++j) f += std::max(0.0, g.axes[std::size_t(j)].dot(to_cam));
      if (f < params_.min_facing) continue;
      const double h = 0.5 * std::log(f);
      const double along = g.position.dot(to_cam);  // centre is this much beyond the LED
      const double across = g.position.dot(Eigen::Vector3d(-to_cam.y(), to_cam.x(), 0));
      n += 1;
      sh += h, shh += h * h, sa += along, saa += along * along, sc += across, scc += across * across;
    }
    if (n > 0) {
      g.mean_half_log_facing = sh / n;
      g.var_half_log_facing = std::max(0.0, shh / n - g.mean_half_log_facing * g.mean_half_log_facing);
      g.centre_along = sa / n;
      g.var_along = std::max(0.0, saa / n - g.centre_along * g.centre_along);
      g.var_across = std::max(0.0, scc / n - (sc / n) * (sc / n));
    } else {
      g.var_half_log_facing = 1;  // not seen from level: its brightness says little
      g.var_along = g.var_across = g.position.squaredNorm();
    }
    g.var_up = g.position.z() * g.position.z();
  }
}

double PoseEstimator::single_led_log_range_sigma(int local_id) const {
  if (local_id < 0 || local_id >= kMaxLocalIds || !groups_[std::size_t(local_id)].present) return 0;
  const Group& g = groups_[std::size_t(local_id)];
  const double sb = params_.brightness_log_sigma / 2, sk = params_.calibration_log_sigma / 2;
  return std::sqrt(g.var_half_log_facing + sb * sb + sk * sk);
}

double PoseEstimator::facing(int group, const Eigen::Vector3d& centre_body, double heading,
                             Eigen::Vector3d* led_body) const {
  const Group& g = groups_[std::size_t(group)];
  const double c = std::cos(heading), s = std::sin(heading);
  const Eigen::Vector3d led = centre_body + yawed(c, s, g.position);
  if (led_body) *led_body = led;
  const Eigen::Vector3d to_cam = (mount_.camera_in_body - led).normalized();
  double f = 0;
  for (int j = 0; j < g.axis_count; ++j) f += std::max(0.0, yawed(c, s, g.axes[std::size_t(j)]).dot(to_cam));
  return f;
}

// Whitened residuals at x; -1 when a point would lie behind the camera.
int PoseEstimator::residuals(const Point* pts, int n, const double* x, double* r) const {
  const Eigen::Vector3d t(x[0], x[1], x[2]);
  int k = 0;
  for (int i = 0; i < n; ++i) {
    const Point& p = pts[i];
    Eigen::Vector3d led;
    const double f = facing(p.group, t, x[3], &led);
    const Eigen::Vector3d v = camera_from_body_ * (led - mount_.camera_in_body);
    const double depth = p.b.dot(v);
    if (!(depth > 1e-6 * v.norm())) return -1;
    const Eigen::Vector2d g(p.e1.dot(v) / depth, p.e2.dot(v) / depth);
    const Eigen::Vector2d px = p.pixels_per_tangent * g / params_.pixel_sigma;
    r[k++] = px.x();
    r[k++] = px.y();
    if (p.photometric) {
      const double d = v.norm();
      const double predicted = log_intensity_ + x[4] + std::log(std::max(f, params_.min_facing)) - 2 * std::log(d);
      r[k++] = (p.log_peak - predicted) / params_.brightness_log_sigma;
    }
  }
  r[k++] = x[4] / params_.calibration_log_sigma;
  return k;
}

double PoseEstimator::cost(const Point* pts, int n, const double* x, bool* valid) const {
  std::array<double, kMaxResiduals> r{};
  const int m = residuals(pts, n, x, r.data());
  *valid = m > 0;
  if (m <= 0) return std::numeric_limits<double>::infinity();
  double c = 0;
  for (int i = 0; i < m; ++i) c += r[std::size_t(i)] * r[std::size_t(i)];
  return c;
}

bool PoseEstimator::single_led(const Point& p, PoseEstimate& out) const {
  if (!photometry_ || !(p.peak > 0)) return false;
  const Group& g = groups_[std::size_t(p.group)];
  const double sb = params_.brightness_log_sigma / 2, sk = params_.calibration_log_sigma / 2;
  double log_d = 0, var_log_d = 0;
  if (p.photometric) {
    log_d = 0.5 * (log_intensity_ - p.log_peak) + g.mean_half_log_facing;
    var_log_d = g.var_half_log_facing + sb * sb + sk * sk;
  } else {
    // Clipped: the LED is at most this far; anywhere from the minimum range out to it.
    const double far = 0.5 * (log_intensity_ - std::log(params_.saturation_level)) + g.mean_half_log_facing +
                       2 * std::sqrt(g.var_half_log_facing);
    const double near = std::log(params_.min_range_m);
    if (!(far > near)) return false;
    log_d = 0.5 * (far + near);
    var_log_d = (far - near) * (far - near) / 12 + sk * sk;
  }
  log_d = std::clamp(log_d, std::log(params_.min_range_m), std::log(params_.max_range_m));
  const double d = std::exp(log_d);
  const Eigen::Vector3d b = mount_.body_from_camera * p.b;  // line of sight, body frame
  out.position_body = mount_.camera_in_body + (d + g.centre_along) * b;
  Eigen::Vector3d up = Eigen::Vector3d::UnitZ() - b.z() * b;
  if (up.norm() < 1e-6) up = Eigen::Vector3d::UnitX() - b.x() * b;
  up.normalize();
  const Eigen::Vector3d across = b.cross(up);
  Eigen::Matrix<double, 3, 2> e;
  e.col(0) = mount_.body_from_camera * p.e1;
  e.col(1) = mount_.body_from_camera * p.e2;
  const Eigen::Matrix2d tangent_cov = params_.pixel_sigma * params_.pixel_sigma * p.tangent_per_pixel *
                                      p.tangent_per_pixel.transpose();
  out.covariance_body = d * d * e * tangent_cov * e.transpose() +
                        (d * d * var_log_d + g.var_along) * b * b.transpose() + g.var_across * across * across.transpose() +
                        g.var_up * up * up.transpose();
  out.heading_known = false;
  out.heading_rad = 0;
  out.heading_sigma_rad = M_PI;
  out.from_brightness = true;
  out.rms_px = 0;
  return true;
}

void PoseEstimator::finish(PoseEstimate& out) const {
  out.position_camera = camera_from_body_ * (out.position_body - mount_.camera_in_body);
  out.covariance_camera = camera_from_body_ * out.covariance_body * camera_from_body_.transpose();
  out.covariance_body = 0.5 * (out.covariance_body + out.covariance_body.transpose()).eval();
  out.covariance_camera = 0.5 * (out.covariance_camera + out.covariance_camera.transpose()).eval();
}

bool PoseEstimator::estimate(int target, std::span<const LedObservation> observations, PoseEstimate& out) const {
  out = PoseEstimate{};
  out.target = target;
  if (!error_.empty() || target < 0) return false;
  const int ipt = params_.ids_per_target;
  std::array<Point, kMaxLocalIds> pts{};
  std::array<int, kMaxLocalIds> slot{};
  slot.fill(-1);
  int n = 0;
  for (const LedObservation& o : observations) {
    const int local = o.signal % ipt;
    const double norm = o.bearing.norm();
    if (o.signal < 0 || o.signal / ipt != target || !groups_[std::size_t(local)].present || !o.bearing.allFinite() ||
        !o.pixel.allFinite() || !(norm > 0.5 && norm < 2)) {
      ++out.ignored;
      continue;
    }
    const bool has_peak = std::isfinite(o.peak) && o.peak > 0;
    int& s = slot[std::size_t(local)];
    if (s >= 0) {  // two points claim one LED: keep the brighter
      ++out.ignored;
      if (!has_peak || !(o.peak > pts[std::size_t(s)].peak)) continue;
    }
    Point p;
    p.group = local;
    p.b = o.bearing / norm;
    // Tangent basis of the measured ray, and the lens's local pixel <-> tangent Jacobian.
    const Eigen::Vector3d helper = std::abs(p.b.y()) < 0.9 ? Eigen::Vector3d::UnitY() : Eigen::Vector3d::UnitX();
    p.e1 = helper.cross(p.b).normalized();
    p.e2 = p.b.cross(p.e1);
    constexpr double h = 0.5;
    const Eigen::Vector3d du = (model_.pixel_to_ray(o.pixel.x() + h, o.pixel.y()) -
                                model_.pixel_to_ray(o.pixel.x() - h, o.pixel.y())) / (2 * h);
    const Eigen::Vector3d dv = (model_.pixel_to_ray(o.pixel.x(), o.pixel.y() + h) -
                                model_.pixel_to_ray(o.pixel.x(), o.pixel.y() - h)) / (2 * h);
    p.tangent_per_pixel << p.e1.dot(du), p.e1.dot(dv), p.e2.dot(du), p.e2.dot(dv);
    const double det = p.tangent_per_pixel.determinant();
    if (!p.tangent_per_pixel.allFinite() || !(std::abs(det) > 1e-14)) {
      if (s < 0) ++out.ignored;
      continue;
    }
    p.pixels_per_tangent = p.tangent_per_pixel.inverse();
    p.peak = has_peak ? o.peak : 0;
    p.photometric = photometry_ && has_peak && o.peak < params_.saturation_level;
    p.log_peak = p.photometric ? std::log(o.peak) : 0;
    if (s < 0) s = n++;
    pts[std::size_t(s)] = p;
  }
  if (n == 0) return false;
  for (int i = 0; i < n; ++i) out.leds_used |= 1u << pts[std::size_t(i)].group;
  out.led_count = n;
  if (n == 1) {
    if (!single_led(pts[0], out)) return false;
    finish(out);
    return out.position_body.allFinite() && out.covariance_body.allFinite();
  }

  // Several LEDs: a likelihood profile over heading, then the best refined (docs/pose.md).
  using Jac = Eigen::Matrix<double, kMaxResiduals, kParams>;
  std::array<double, kMaxResiduals> r0{}, rp{};
  // Forward-difference Jacobian of the whitened residuals (the heading's column only when it
  // is free); H = J^T J, g = J^T r.
  const auto normal_equations = [&](const Vec5& x, Mat5& H, Vec5& g, bool free_heading) {
    const int m = residuals(pts.data(), n, x.data(), r0.data());
    if (m <= 0) return false;
    Jac J = Jac::Zero();
    for (int j = 0; j < kParams; ++j) {
      if (j == 3 && !free_heading) continue;
      const double step = j < 3 ? 1e-7 * std::max(1.0, x.head<3>().norm()) : 1e-7;
      Vec5 xp = x;
      xp(j) += step;
      if (residuals(pts.data(), n, xp.data(), rp.data()) != m) return false;
      for (int i = 0; i < m; ++i) J(i, j) = (rp[std::size_t(i)] - r0[std::size_t(i)]) / step;
    }
    H.setZero();
    g.setZero();
    for (int i = 0; i < m; ++i) {
      H.noalias() += J.row(i).transpose() * J.row(i);
      g.noalias() += J.row(i).transpose() * r0[std::size_t(i)];
    }
    return H.allFinite() && g.allFinite();
  };

  // Levenberg-Marquardt over the free parameters (the heading held fixed or not).
  const auto refine = [&](Vec5& x, bool free_heading, int iterations, double& cur) {
    bool valid = false;
    cur = cost(pts.data(), n, x.data(), &valid);
    if (!valid) return false;
    double mu = 1e-3;
    Mat5 H;
    Vec5 g;
    for (int it = 0; it < iterations; ++it) {
      if (!normal_equations(x, H, g, free_heading)) break;
      if (!free_heading) {
        H.row(3).setZero();
        H.col(3).setZero();
        H(3, 3) = 1;
        g(3) = 0;
      }
      bool improved = false;
      while (mu < 1e10) {
        Mat5 D = H;
        for (int j = 0; j < kParams; ++j) D(j, j) += mu * (H(j, j) + 1e-9);
        const Vec5 delta = -D.ldlt().solve(g);
        Vec5 xn = x + delta;
        xn(3) = wrap(xn(3));
        const double cn =
            delta.allFinite() ? cost(pts.data(), n, xn.data(), &valid) : std::numeric_limits<double>::infinity();
        if (valid && cn <= cur) {
          const bool converged = cur - cn <= 1e-10 * (1 + cur);
          x = xn;
          cur = cn;
          mu = std::max(1e-9, mu * 0.3);
          improved = !converged;
          break;
        }
        mu *= 5;
      }
      if (!improved) break;
    }
    return true;
  };
  // Every decoded LED must face the camera, and the target lie in range.
  const auto feasible = [&](const Vec5& x) {
    const double range = (x.head<3>() - mount_.camera_in_body).norm();
    if (!(range >= params_.min_range_m && range <= params_.max_range_m)) return false;
    for (int i = 0; i < n; ++i)
      if (!(facing(pts[std::size_t(i)].group, x.head<3>(), x(3), nullptr) > 0)) return false;
    return true;
  };
  // Covariance of (t, heading, log scale) at x, with weak priors (1 km, pi) so that a
  // direction the LEDs do not fix comes out huge instead of singular.
  const auto covariance = [&](const Vec5& x, bool free_heading, Mat5& cov) {
    Mat5 H;
    Vec5 g;
    if (!normal_equations(x, H, g, free_heading)) return false;
    for (int j = 0; j < 3; ++j) H(j, j) += 1e-6;
    H(3, 3) += 1 / (M_PI * M_PI);
    if (!free_heading) {
      H.row(3).setZero();
      H.col(3).setZero();
      H(3, 3) = 1;
    }
    cov = H.ldlt().solve(Mat5::Identity());
    if (!free_heading) cov(3, 3) = 0;
    return cov.allFinite();
  };
  // Closed-form centre for a heading: each arm end on its ray (least squares in metres),
  // and the calibration scale where the brightness then puts it.
  const auto initial = [&](double psi, Vec5& x) {
    const double cs = std::cos(psi), sn = std::sin(psi);
    Eigen::Matrix3d A = Eigen::Matrix3d::Zero();
    Eigen::Vector3d rhs = Eigen::Vector3d::Zero();
    for (int i = 0; i < n; ++i) {
      const Point& p = pts[std::size_t(i)];
      const Eigen::Vector3d bb = mount_.body_from_camera * p.b;
      const Eigen::Matrix3d P = Eigen::Matrix3d::Identity() - bb * bb.transpose();
      A += P;
      rhs += P * (mount_.camera_in_body - yawed(cs, sn, groups_[std::size_t(p.group)].position));
    }
    const Eigen::FullPivLU<Eigen::Matrix3d> lu(A);
    if (lu.rank() < 3) return false;
    x.head<3>() = lu.solve(rhs);
    x(3) = psi;
    x(4) = 0;
    double sum = 0;
    int np = 0;
    for (int i = 0; i < n; ++i) {
      const Point& p = pts[std::size_t(i)];
      if (!p.photometric) continue;
      Eigen::Vector3d led;
      const double f = facing(p.group, x.head<3>(), psi, &led);
      sum += p.log_peak - (log_intensity_ + std::log(std::max(f, params_.min_facing)) -
                           2 * std::log((led - mount_.camera_in_body).norm()));
      ++np;
    }
    if (np > 0) x(4) = std::clamp(sum / np, -3 * params_.calibration_log_sigma, 3 * params_.calibration_log_sigma);
    return x.allFinite();
  };

  // Profile of the likelihood over the heading: the best centre for each heading of an even
  // grid. It finds every minimum, and with two LEDs (range and heading trade against each
  // other when the target flies at the camera's height) it is the posterior over heading.
  std::array<Solution, kMaxStarts> grid{};
  const int steps = params_.start_headings;
  const double step = 2 * M_PI / steps;
  int best_grid = -1;
  for (int k = 0; k < steps; ++k) {
    Solution& s = grid[std::size_t(k)];
    s.cost = std::numeric_limits<double>::infinity();
    Vec5 x;
    if (!initial(wrap(k * step), x)) continue;
    double c = 0;
    if (!refine(x, false, params_.max_iterations, c) || !feasible(x)) continue;
    Mat5 cov;
    if (!covariance(x, false, cov)) continue;
    s.x = x;
    s.cost = c;
    s.cov = cov.topLeftCorner<4, 4>();
    if (best_grid < 0 || c < grid[std::size_t(best_grid)].cost) best_grid = k;
  }
  if (best_grid < 0) return false;
  // The maximum-likelihood pose: from the best heading of the grid, everything free.
  Solution b = grid[std::size_t(best_grid)];
  {
    Vec5 x = b.x;
    double c = 0;
    Mat5 cov;
    if (refine(x, true, params_.max_iterations, c) && feasible(x) && c <= b.cost && covariance(x, true, cov)) {
      b.x = x;
      b.cost = c;
      b.cov = cov.topLeftCorner<4, 4>();
    } else {
      b.cov(3, 3) = step * step / 12;
    }
  }
  // The posterior as a mixture, its second moment about the reported pose. Each mode is a
  // Laplace approximation, weighted by likelihood times volume: the refined pose (if its
  // heading is sharp), and the grid's headings (each standing for one step of heading)
  // away from it. Another pose that explains the points as well (two exact solutions of two
  // LEDs, a mirror) widens the covariance instead of being ignored.
  const bool sharp = std::sqrt(b.cov(3, 3)) < step;
  Eigen::Matrix3d cov = Eigen::Matrix3d::Zero();
  double heading_var = 0, wsum = 0;
  if (sharp) {
    const double w = 4 * M_PI * M_PI * std::sqrt(std::max(0.0, b.cov.determinant()));
    cov += w * b.cov.topLeftCorner<3, 3>();
    heading_var += w * b.cov(3, 3);
    wsum += w;
  }
  for (int k = 0; k < steps; ++k) {
    const Solution& s = grid[std::size_t(k)];
    if (!std::isfinite(s.cost)) continue;
    const double dpsi = wrap(s.x(3) - b.x(3));
    if (sharp && std::abs(dpsi) < 1.5 * step) continue;
    const double w = std::exp(-0.5 * (s.cost - b.cost)) * std::pow(2 * M_PI, 1.5) *
                     std::sqrt(std::max(0.0, s.cov.topLeftCorner<3, 3>().determinant())) * step;
    if (!(w > 0)) continue;
    const Eigen::Vector3d dt = s.x.head<3>() - b.x.head<3>();
    cov += w * (s.cov.topLeftCorner<3, 3>() + dt * dt.transpose());
    heading_var += w * (dpsi * dpsi + step * step / 12);
    wsum += w;
  }
  if (!(wsum > 0)) return false;
  cov /= wsum;
  heading_var /= wsum;
  out.position_body = b.x.head<3>();
  out.covariance_body = cov;
  out.heading_rad = wrap(b.x(3));
  out.heading_sigma_rad = std::sqrt(heading_var);
  out.heading_known = out.heading_sigma_rad <= params_.max_heading_sigma_rad;
  {
    const int m = residuals(pts.data(), n, b.x.data(), r0.data());
    double px2 = 0;
    int k = 0;
    for (int i = 0; i < n; ++i) {
      px2 += r0[std::size_t(k)] * r0[std::size_t(k)] + r0[std::size_t(k + 1)] * r0[std::size_t(k + 1)];
      k += pts[std::size_t(i)].photometric ? 3 : 2;
    }
    (void)m;
    out.rms_px = params_.pixel_sigma * std::sqrt(px2 / (2 * n));
  }
  finish(out);
  return out.position_body.allFinite() && out.covariance_body.allFinite() && std::isfinite(out.heading_sigma_rad);
}

}  // namespace uvdar::pipeline
