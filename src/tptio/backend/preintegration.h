#pragma once
// IMU preintegration between two frames i and j (Forster et al. / VINS-Mono), midpoint rule on
// the manifold.
//
// Deltas, expressed in the body (IMU) frame b_i at time t_i, with the biases held at the
// linearization point (ba0, bg0):
//   alpha = Δp, beta = Δv, gamma = Δq  with  R_w_bi^T (p_j - p_i - v_i Δt + ½ g Δt²) = Δp, ...
// Error state (15): [δp(0..2), δθ(3..5), δv(6..8), δba(9..11), δbg(12..14)], rotation error on the
// right: γ_true = γ_est · Exp(δθ).
//
// Noise: continuous-time densities (Kalibr) discretized with the actual sample interval dt:
// white noise of the interval's (midpoint) measurement has variance σ²/dt, a bias random walk
// adds σ_w² dt per interval.
#include <Eigen/Core>
#include <vector>

#include "tptio/backend/imu_noise.h"
#include "tptio/core/types.h"

namespace tptio::backend {

using Mat15 = Eigen::Matrix<double, 15, 15>;
using Vec15 = Eigen::Matrix<double, 15, 1>;

enum StateIndex : int { kP = 0, kR = 3, kV = 6, kBa = 9, kBg = 12 };

class Preintegration {
 public:
  /// Starts at sample `first` (its time is t_i) with the biases of frame i.
  Preintegration(const ImuSample& first, const Vec3& ba, const Vec3& bg, const ImuNoise& noise);

  /// Integrates from the last sample to `s` (s.t must not be earlier than the last sample).
  void push(const ImuSample& s);
  /// Re-integrates all samples with new linearization biases.
  void repropagate(const Vec3& ba, const Vec3& bg);

  /// First-order bias-corrected deltas for biases (ba, bg).
  Vec3 correctedAlpha(const Vec3& ba, const Vec3& bg) const;
  Vec3 correctedBeta(const Vec3& ba, const Vec3& bg) const;
  Quat correctedGamma(const Vec3& bg) const;

  /// Residual (unweighted, 15) of the states at i and j, gravity g_w in the world (z up:
  /// (0, 0, -9.81)). Order as the error state.
  Vec15 residual(const Vec3& Pi, const Quat& Qi, const Vec3& Vi, const Vec3& Bai, const Vec3& Bgi,
                 const Vec3& Pj, const Quat& Qj, const Vec3& Vj, const Vec3& Baj, const Vec3& Bgj,
                 const Vec3& g_w) const;

  /// Predicts the state at j from the state at i (bias-corrected).
  void predict(const Vec3& Pi, const Quat& Qi, const Vec3& Vi, const Vec3& ba, const Vec3& bg,
               const Vec3& g_w, Vec3* Pj, Quat* Qj, Vec3* Vj) const;

  double dt() const { return sum_dt_; }   ///< t_j - t_i, seconds
  Timestamp startTime() const { return samples_.front().t; }
  Timestamp endTime() const { return samples_.back().t; }
  const Vec3& alpha() const { return alpha_; }
  const Vec3& beta() const { return beta_; }
  const Quat& gamma() const { return gamma_; }
  const Mat15& jacobian() const { return jacobian_; }   ///< d(state_j)/d(state_i), bias blocks used
  const Mat15& covariance() const { return covariance_; }
  const Vec3& linearizedBa() const { return ba0_; }
  const Vec3& linearizedBg() const { return bg0_; }
  const std::vector<ImuSample>& samples() const { return samples_; }
  const ImuNoise& noise() const { return noise_; }
  /// An extra accelerometer-bias change allowed over this interval (std, m/s^2; 0: none), on top
  /// of the random walk: where the estimator found the interval inconsistent with a steady bias
  /// (a bias jump). Kept by repropagate(); ImuFactor adds its variance to the bias block.
  double accelBiasJumpSigma() const { return accel_bias_jump_sigma_; }
  void setAccelBiasJumpSigma(double sigma) { accel_bias_jump_sigma_ = sigma; }

 private:
  void reset();
  void integrate(const ImuSample& s0, const ImuSample& s1);

  ImuNoise noise_;
  Vec3 ba0_, bg0_;
  std::vector<ImuSample> samples_;
  double sum_dt_ = 0.0;
  Vec3 alpha_, beta_;
  Quat gamma_;
  Mat15 jacobian_, covariance_;
  double accel_bias_jump_sigma_ = 0.0;
};

/// Interpolates an IMU sample linearly at time t between a and b (a.t <= t <= b.t).
ImuSample interpolateImu(const ImuSample& a, const ImuSample& b, Timestamp t);

}  // namespace tptio::backend
