#include "pipeline/target_filter.hpp"

#include <Eigen/Cholesky>
#include <cmath>

namespace uvdar::pipeline {
namespace {

double wrap(double a) {
  a = std::remainder(a, 2 * M_PI);
  return a <= -M_PI ? a + 2 * M_PI : a;
}

// Constant-velocity transition and white-acceleration noise over dt frames (one axis).
void cv_model(double dt, double q, Eigen::Matrix2d& F, Eigen::Matrix2d& Q) {
  F << 1, dt, 0, 1;
  Q << dt * dt * dt * dt / 4, dt * dt * dt / 2, dt * dt * dt / 2, dt * dt;
  Q *= q;
}

bool usable(const PoseEstimate& m) {
  return m.target >= 0 && m.position_body.allFinite() && m.covariance_body.allFinite() &&
         (!m.heading_known || (std::isfinite(m.heading_rad) && std::isfinite(m.heading_sigma_rad)));
}

}  // namespace

void TargetFilter::predict_to(std::uint64_t seq) {
  if (seq <= seq_) return;
  const double dt = double(seq - seq_);
  Eigen::Matrix2d F, Q;
  cv_model(dt, params_.accel_sigma * params_.accel_sigma, F, Q);
  Eigen::Matrix<double, 6, 6> F6 = Eigen::Matrix<double, 6, 6>::Identity(), Q6 = Eigen::Matrix<double, 6, 6>::Zero();
  for (int a = 0; a < 3; ++a) {
    F6(a, a + 3) = dt;
    Q6(a, a) = Q(0, 0), Q6(a, a + 3) = Q(0, 1), Q6(a + 3, a) = Q(1, 0), Q6(a + 3, a + 3) = Q(1, 1);
  }
  x_ = F6 * x_;
  P_ = F6 * P_ * F6.transpose() + Q6;
  if (heading_active_) {
    cv_model(dt, params_.heading_accel_sigma * params_.heading_accel_sigma, F, Q);
    h_ = F * h_;
    h_(0) = wrap(h_(0));
    Ph_ = F * Ph_ * F.transpose() + Q;
  }
  seq_ = seq;
}

bool TargetFilter::update(std::uint64_t seq, const PoseEstimate& m) {
  if (!usable(m)) return false;
  if (active_ && seq > last_update_seq_ && seq - last_update_seq_ > std::uint64_t(params_.max_coast_frames)) reset();
  if (!active_) {
    target_ = m.target;
    seq_ = last_update_seq_ = seq;
    x_.setZero();
    x_.head<3>() = m.position_body;
    P_.setZero();
    P_.topLeftCorner<3, 3>() = m.covariance_body;
    P_.bottomRightCorner<3, 3>() =
        Eigen::Matrix3d::Identity() * params_.initial_velocity_sigma * params_.initial_velocity_sigma;
    active_ = true;
    heading_active_ = false;
    refusals_ = 0;
    updates_ = 1;
  } else {
    predict_to(seq);
    const Eigen::Vector3d innovation = m.position_body - x_.head<3>();
    const Eigen::Matrix3d S = P_.topLeftCorner<3, 3>() + m.covariance_body;
    const Eigen::LDLT<Eigen::Matrix3d> ldlt(S);
    const double d2 = innovation.dot(ldlt.solve(innovation));
    if (!(ldlt.info() == Eigen::Success) || !std::isfinite(d2) || d2 > params_.gate_chi2) {
      ++refused_total_;
      const double trace = m.covariance_body.trace();
      refused_trace_ = refusals_ == 0 ? trace : std::min(refused_trace_, trace);
      if (++refusals_ >= params_.reinit_after_refusals) reset();
      return false;
    }
    // Only a measurement as sharp as the ones refused clears them. A one-LED estimate, wide
    // enough to pass any gate, says nothing against the two-LED ones that disagree with the
    // state: after a jump it would otherwise keep the filter on its stale state for good.
    if (m.covariance_body.trace() <= refused_trace_) refusals_ = 0;
    const Eigen::Matrix<double, 6, 3> K = (ldlt.solve(P_.topRows<3>())).transpose();
    x_ += K * innovation;
    const Eigen::Matrix<double, 6, 6> I_KH =
        Eigen::Matrix<double, 6, 6>::Identity() - K * Eigen::Matrix<double, 3, 6>::Identity();
    // Joseph form: stays symmetric positive definite with very unequal covariances.
    P_ = I_KH * P_ * I_KH.transpose() + K * m.covariance_body * K.transpose();
    if (seq > last_update_seq_) last_update_seq_ = seq;
    ++updates_;
  }
  if (m.heading_known) {
    const double r = m.heading_sigma_rad * m.heading_sigma_rad;
    if (!heading_active_) {
      h_ << wrap(m.heading_rad), 0;
      Ph_ << r, 0, 0, params_.initial_heading_rate_sigma * params_.initial_heading_rate_sigma;
      heading_active_ = true;
    } else {
      const double innovation = wrap(m.heading_rad - h_(0));
      const double s = Ph_(0, 0) + r;
      if (innovation * innovation / s <= 10.83) {  // 1 dof, 99.9 %
        const Eigen::Vector2d K = Ph_.col(0) / s;
        h_ += K * innovation;
        h_(0) = wrap(h_(0));
        const Eigen::Matrix2d I_KH = Eigen::Matrix2d::Identity() - K * Eigen::RowVector2d(1, 0);
        Ph_ = I_KH * Ph_ * I_KH.transpose() + r * K * K.transpose();
      } else {
        // A heading far from the filter's: most likely a flipped solution; restart it.
        h_ << wrap(m.heading_rad), 0;
        Ph_ << r, 0, 0, params_.initial_heading_rate_sigma * params_.initial_heading_rate_sigma;
      }
    }
  }
  return true;
}

bool TargetFilter::state(std::uint64_t seq, TargetState& out) const {
  if (!active_) return false;
  if (seq > last_update_seq_ && seq - last_update_seq_ > std::uint64_t(params_.max_coast_frames)) return false;
  TargetFilter copy = *this;  // a few hundred bytes on the stack, no heap
  copy.predict_to(seq);
  out.target = target_;
  out.position = copy.x_.head<3>();
  out.velocity = copy.x_.tail<3>();
  out.position_covariance = copy.P_.topLeftCorner<3, 3>();
  out.heading_known = copy.heading_active_;
  out.heading_rad = copy.heading_active_ ? copy.h_(0) : 0;
  out.heading_sigma_rad = copy.heading_active_ ? std::sqrt(copy.Ph_(0, 0)) : 0;
  out.last_update_seq = last_update_seq_;
  out.updates = updates_;
  return true;
}

TargetFilterBank::TargetFilterBank(int max_targets, TargetFilterParams params)
    : filters_(std::size_t(max_targets > 0 ? max_targets : 0), TargetFilter(params)) {}

bool TargetFilterBank::update(std::uint64_t seq, const PoseEstimate& m) {
  if (m.target < 0 || m.target >= size()) return false;
  return filters_[std::size_t(m.target)].update(seq, m);
}

bool TargetFilterBank::state(int target, std::uint64_t seq, TargetState& out) const {
  if (target < 0 || target >= size()) return false;
  return filters_[std::size_t(target)].state(seq, out);
}

}  // namespace uvdar::pipeline
