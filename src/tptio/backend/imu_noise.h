#pragma once
// IMU noise model of the backend, in Kalibr's continuous-time units. The backend does not
// depend on the data module: odometry converts data::ImuCalibration into this struct.
namespace tptio::backend {

struct ImuNoise {
  double accel_noise_density = 2.0e-3;  ///< sigma_a, m/s^2/sqrt(Hz) (white noise)
  double gyro_noise_density = 1.7e-4;   ///< sigma_g, rad/s/sqrt(Hz) (white noise)
  double accel_random_walk = 3.0e-3;    ///< sigma_ba, m/s^3/sqrt(Hz) (bias random walk)
  double gyro_random_walk = 2.0e-5;     ///< sigma_bg, rad/s^2/sqrt(Hz) (bias random walk)
  // Gaps in the IMU stream (dropouts): over a sample interval longer than gap_dt the readings
  // at its ends (held or interpolated) say little about the motion in between, so the interval's
  // mean measurement gets this extra error (a std, not a density) on top of the white noise.
  // Without it the factor across a dropout is confidently wrong and drags the estimate.
  double gap_dt = 0.02;           ///< s; longer sample intervals are gaps (IMUs run at >= 100 Hz)
  double gap_accel_sigma = 2.0;   ///< m/s^2, unknown acceleration during a gap
  double gap_gyro_sigma = 0.5;    ///< rad/s, unknown body rate during a gap
};

}  // namespace tptio::backend
