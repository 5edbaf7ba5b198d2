#include "tptio/backend/preintegration.h"

#include <stdexcept>

namespace tptio::backend {

ImuSample interpolateImu(const ImuSample& a, const ImuSample& b, Timestamp t) {
  ImuSample s;
  s.t = t;
  const double span = static_cast<double>(b.t - a.t);
  const double w = span > 0.0 ? static_cast<double>(t - a.t) / span : 0.0;
  s.gyro = (1.0 - w) * a.gyro + w * b.gyro;
  s.accel = (1.0 - w) * a.accel + w * b.accel;
  return s;
}

Preintegration::Preintegration(const ImuSample& first, const Vec3& ba, const Vec3& bg,
                               const ImuNoise& noise)
    : noise_(noise), ba0_(ba), bg0_(bg) {
  samples_.push_back(first);
  reset();
}

void Preintegration::reset() {
  sum_dt_ = 0.0;
  alpha_.setZero();
  beta_.setZero();
  gamma_.setIdentity();
  jacobian_.setIdentity();
  covariance_.setZero();
}

void Preintegration::push(const ImuSample& s) {
  if (s.t < samples_.back().t) throw std::invalid_argument("Preintegration::push: time goes back");
  if (s.t == samples_.back().t) {  // duplicate time: keep the newer reading, nothing to integrate
    if (samples_.size() > 1) {
      samples_.back() = s;
      repropagate(ba0_, bg0_);
    } else {
      samples_.back() = s;
    }
    return;
  }
  const ImuSample prev = samples_.back();
  samples_.push_back(s);
  integrate(prev, s);
}

void Preintegration::repropagate(const Vec3& ba, const Vec3& bg) {
  ba0_ = ba;
  bg0_ = bg;
  reset();
  for (size_t k = 1; k < samples_.size(); ++k) integrate(samples_[k - 1], samples_[k]);
}

void Preintegration::integrate(const ImuSample& s0, const ImuSample& s1) {
  const double dt = toSeconds(s1.t - s0.t);
  const Vec3 w = 0.5 * (s0.gyro + s1.gyro) - bg0_;
  const Vec3 a0 = s0.accel - ba0_;
  const Vec3 a1 = s1.accel - ba0_;
  const Mat3 R0 = gamma_.toRotationMatrix();
  const Quat dq = so3::expQuat(w * dt);
  const Quat gamma1 = (gamma_ * dq).normalized();
  const Mat3 R1 = gamma1.toRotationMatrix();
  const Vec3 acc = 0.5 * (R0 * a0 + R1 * a1);

  const Mat3 Ra0 = hat(a0), Ra1 = hat(a1);
  const Mat3 dRt = dq.toRotationMatrix().transpose();  // Exp(-w dt)
  const Mat3 Jr = so3::rightJacobian(w * dt);
  const Mat3 I = Mat3::Identity();
  const double dt2 = dt * dt;

  Mat15 F = Mat15::Identity();
  F.block<3, 3>(kP, kR) = -0.25 * R0 * Ra0 * dt2 - 0.25 * R1 * Ra1 * dRt * dt2;
  F.block<3, 3>(kP, kV) = I * dt;
  F.block<3, 3>(kP, kBa) = -0.25 * (R0 + R1) * dt2;
  F.block<3, 3>(kP, kBg) = 0.25 * R1 * Ra1 * Jr * dt2 * dt;
  F.block<3, 3>(kR, kR) = dRt;
  F.block<3, 3>(kR, kBg) = -Jr * dt;
  F.block<3, 3>(kV, kR) = -0.5 * R0 * Ra0 * dt - 0.5 * R1 * Ra1 * dRt * dt;
  F.block<3, 3>(kV, kBa) = -0.5 * (R0 + R1) * dt;
  F.block<3, 3>(kV, kBg) = 0.5 * R1 * Ra1 * Jr * dt2;

  // Noise inputs: [n_a, n_g] on the interval's midpoint measurement, [w_a, w_g] bias walks.
  Eigen::Matrix<double, 15, 12> G = Eigen::Matrix<double, 15, 12>::Zero();
  G.block<3, 3>(kP, 0) = 0.25 * (R0 + R1) * dt2;
  G.block<3, 3>(kP, 3) = -0.25 * R1 * Ra1 * Jr * dt2 * dt;
  G.block<3, 3>(kR, 3) = Jr * dt;
  G.block<3, 3>(kV, 0) = 0.5 * (R0 + R1) * dt;
  G.block<3, 3>(kV, 3) = -0.5 * R1 * Ra1 * Jr * dt2;
  G.block<3, 3>(kBa, 6) = I * dt;
  G.block<3, 3>(kBg, 9) = I * dt;
  Eigen::Matrix<double, 12, 1> q;
  const double na = noise_.accel_noise_density, ng = noise_.gyro_noise_density;
  const double wa = noise_.accel_random_walk, wg = noise_.gyro_random_walk;
  const bool gap = noise_.gap_dt > 0.0 && dt > noise_.gap_dt;
  const double qa = na * na / dt + (gap ? noise_.gap_accel_sigma * noise_.gap_accel_sigma : 0.0);
  const double qg = ng * ng / dt + (gap ? noise_.gap_gyro_sigma * noise_.gap_gyro_sigma : 0.0);
  q << Vec3::Constant(qa), Vec3::Constant(qg), Vec3::Constant(wa * wa / dt), Vec3::Constant(wg * wg / dt);

  alpha_ += beta_ * dt + 0.5 * acc * dt2;
  beta_ += acc * dt;
  gamma_ = gamma1;
  sum_dt_ += dt;
  jacobian_ = F * jacobian_;
  covariance_ = F * covariance_ * F.transpose() + G * q.asDiagonal() * G.transpose();
}

Vec3 Preintegration::correctedAlpha(const Vec3& ba, const Vec3& bg) const {
  return alpha_ + jacobian_.block<3, 3>(kP, kBa) * (ba - ba0_) +
         jacobian_.block<3, 3>(kP, kBg) * (bg - bg0_);
}
Vec3 Preintegration::correctedBeta(const Vec3& ba, const Vec3& bg) const {
  return beta_ + jacobian_.block<3, 3>(kV, kBa) * (ba - ba0_) +
         jacobian_.block<3, 3>(kV, kBg) * (bg - bg0_);
}
Quat Preintegration::correctedGamma(const Vec3& bg) const {
  return (gamma_ * so3::expQuat(jacobian_.block<3, 3>(kR, kBg) * (bg - bg0_))).normalized();
}

Vec15 Preintegration::residual(const Vec3& Pi, const Quat& Qi, const Vec3& Vi, const Vec3& Bai,
                               const Vec3& Bgi, const Vec3& Pj, const Quat& Qj, const Vec3& Vj,
                               const Vec3& Baj, const Vec3& Bgj, const Vec3& g_w) const {
  const double T = sum_dt_;
  const Quat Qit = Qi.conjugate();
  Vec15 r;
  r.segment<3>(kP) = Qit * (Pj - Pi - Vi * T - 0.5 * g_w * T * T) - correctedAlpha(Bai, Bgi);
  r.segment<3>(kR) = so3::log(correctedGamma(Bgi).conjugate() * Qit * Qj);
  r.segment<3>(kV) = Qit * (Vj - Vi - g_w * T) - correctedBeta(Bai, Bgi);
  r.segment<3>(kBa) = Baj - Bai;
  r.segment<3>(kBg) = Bgj - Bgi;
  return r;
}

void Preintegration::predict(const Vec3& Pi, const Quat& Qi, const Vec3& Vi, const Vec3& ba,
                             const Vec3& bg, const Vec3& g_w, Vec3* Pj, Quat* Qj, Vec3* Vj) const {
  const double T = sum_dt_;
  *Pj = Pi + Vi * T + 0.5 * g_w * T * T + Qi * correctedAlpha(ba, bg);
  *Vj = Vi + g_w * T + Qi * correctedBeta(ba, bg);
  *Qj = (Qi * correctedGamma(bg)).normalized();
}

}  // namespace tptio::backend
