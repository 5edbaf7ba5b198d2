#pragma once
// Calibration input/output in Kalibr's formats (camchain.yaml, imu.yaml) and EuRoC's
// sensor.yaml. Every missing or malformed field throws InputError naming file and field.
#include <string>

#include "tptio/camera/camera.h"
#include "tptio/core/lie.h"

namespace tptio {

/// One camera of a Kalibr camchain (only pinhole cameras are supported).
struct CameraCalibration {
  CameraModel camera;
  SE3 T_c_i;                       ///< Kalibr T_cam_imu: IMU frame -> camera frame
  double timeshift_cam_imu = 0.0;  ///< seconds, Kalibr convention: t_imu = t_cam + timeshift
  std::string rostopic;            ///< image topic (may be empty)
  double rate_hz = 0.0;            ///< nominal frame rate if known (0: unknown)
};

/// Kalibr imu.yaml: continuous-time noise densities and random walks.
struct ImuCalibration {
  double accelerometer_noise_density = 2.0e-3;  ///< m/s^2/sqrt(Hz)
  double accelerometer_random_walk = 3.0e-3;    ///< m/s^3/sqrt(Hz)
  double gyroscope_noise_density = 1.7e-4;      ///< rad/s/sqrt(Hz)
  double gyroscope_random_walk = 2.0e-5;        ///< rad/s^2/sqrt(Hz)
  double update_rate = 200.0;                   ///< Hz
  std::string rostopic;
};

/// Reads `camera` (default cam0) from a Kalibr camchain.yaml.
CameraCalibration loadCamchain(const std::string& path, const std::string& camera = "cam0");
/// Reads `imu` (default imu0) from a Kalibr imu.yaml (a top-level layout without imu0 is
/// accepted too, as older Kalibr versions write it).
ImuCalibration loadImuYaml(const std::string& path, const std::string& imu = "imu0");
/// Reads an EuRoC camera sensor.yaml (T_BS is body<-sensor, i.e. T_i_c; inverted here).
CameraCalibration loadEurocCameraYaml(const std::string& path);
/// Reads an EuRoC IMU sensor.yaml (the noise fields use Kalibr's names and units).
ImuCalibration loadEurocImuYaml(const std::string& path);

/// Writers that Kalibr and the readers above accept (round-trip exact to 1e-12).
void writeCamchain(const std::string& path, const CameraCalibration& calib);
void writeImuYaml(const std::string& path, const ImuCalibration& calib);

}  // namespace tptio
