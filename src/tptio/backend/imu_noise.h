#pragma once
// IMU noise model of the backend, in Kalibr's continuous-time units. The backend does not
// depend on the data module: odometry converts data::ImuCalibration into this struct.
namespace tptio::backend {

struct ImuNoise {
  double accel_noise_density = 2.0e-3;  ///< sigma_a, m/s^2/sqrt(Hz) (white noise)
  double gyro_noise_density = 1.7e-4;   ///< sigma_g, rad/s/sqrt(Hz) (white noise)
  double accel_random_walk = 3.0e-3;    ///< sigma_ba, m/s^3/sqrt(Hz) (bias random walk)
  double gyro_random_walk = 2.0e-5;     ///< sigma_bg, rad/s^2/sqrt(Hz) (bias random walk)
};

}  // namespace tptio::backend
