#pragma once
// IMU simulation from the trajectory's analytic derivatives, with Kalibr's noise model:
//   gyro  = omega_b + b_g + n_g,      n_g ~ N(0, sigma_g^2 / dt),   b_g' = w_g, w_g ~ sigma_bg
//   accel = R_w_b^T (a_w - g_w) + b_a + n_a,   n_a ~ N(0, sigma_a^2 / dt), b_a' = w_a ~ sigma_ba
// (continuous densities sigma_* as in Kalibr's imu.yaml; discretized with the actual dt:
// white sigma_d = sigma_c / sqrt(dt), bias step sigma_c * sqrt(dt)). g_w = (0, 0, -gravity).
#include <cstdint>
#include <vector>

#include "tptio/core/types.h"
#include "tptio/sim/trajectory.h"

namespace tptio::sim {

/// Defaults: a tactical-grade MEMS IMU (ADIS16495 / STIM300 class), in Kalibr units.
struct ImuConfig {
  double rate_hz = 200.0;
  double gyro_noise_density = 1.0e-4;   ///< rad/s/sqrt(Hz)   (0.34 deg/sqrt(h))
  double gyro_random_walk = 2.0e-6;     ///< rad/s^2/sqrt(Hz)
  double accel_noise_density = 8.0e-4;  ///< m/s^2/sqrt(Hz)   (0.05 m/s/sqrt(h))
  double accel_random_walk = 4.0e-5;    ///< m/s^3/sqrt(Hz)
  double gyro_bias_sigma = 1.0e-3;      ///< rad/s, std of the initial gyro bias per axis
  double accel_bias_sigma = 2.0e-2;     ///< m/s^2, std of the initial accel bias per axis
  double gravity = 9.81;                ///< m/s^2, g_w = (0, 0, -gravity)
  bool noise = true;                    ///< false: exact measurements, zero biases
};

/// Simulated measurements and the matching ground truth, one NavState per sample.
struct ImuStream {
  std::vector<ImuSample> samples;
  std::vector<NavState> truth;  ///< T_w_b, v_w of the IMU; biases as simulated
};

/// Samples at t_k = epoch_ns + round(k * 1e9 / rate) for trajectory times in
/// [t_begin_s, t_end_s] (trajectory time = (t_k - epoch_ns) * 1e-9).
ImuStream simulateImu(const BodyTrajectory& trajectory, Timestamp epoch_ns, double t_begin_s,
                      double t_end_s, const ImuConfig& config, std::uint64_t seed);

/// Exact (noise-free, bias-free) measurement at trajectory time t.
ImuSample idealImu(const BodyTrajectory& trajectory, double t, double gravity);

}  // namespace tptio::sim
