#pragma once
// Configuration of the whole odometry (tptio.yaml): one section per module.
//
//   frontend:   { name: radiometric, max_features: 160, ... }   FrontendConfig (frontend/frontend.h)
//   estimator:  { window_size: 10, pixel_sigma: 1.5, ... }      backend::EstimatorConfig
//   pipeline:   { realtime: false, queue_size: 4, ... }          PipelineConfig
//
// Every field is optional (missing: the documented default); an unknown field or a malformed
// value throws InputError "FILE:LINE: section.field: what". toYaml() writes the resolved
// configuration in the same format (`tptio run --print-config`), so it round-trips.
#include <string>

#include "tptio/backend/estimator.h"
#include "tptio/data/calibration.h"
#include "tptio/frontend/frontend.h"

namespace tptio::odometry {

struct PipelineConfig {
  /// false: deterministic single-threaded replay (default, for evaluation). true: frontend and
  /// backend on two threads with a bounded queue between them, frames paced at their timestamps.
  bool realtime = false;
  /// Real-time mode: frames (with their features) waiting for the backend. When the queue is
  /// full the OLDEST waiting frame is dropped; its IMU samples are kept and travel with the
  /// next frame, so no inertial data is lost (only that frame's visual update and pose).
  int queue_size = 4;
  /// Real-time mode: playback speed (1 = the recording's rate; 0 = as fast as possible).
  double realtime_speed = 1.0;
  /// Stop after this many frames (0: all).
  int max_frames = 0;
  /// Replay only. false: one frame at a time on one thread. true: frame k+1 is tracked on a second
  /// thread while the estimator solves frame k (2 cores: throughput max(frontend, backend) instead
  /// of their sum). Still deterministic: frame k+1's tracker always gets the gyro bias estimated
  /// after frame k-1 (one frame older than in the sequential replay, so the trajectory differs
  /// slightly from it, but is the same in every overlapped run).
  bool replay_overlap = false;
};

struct OdometryConfig {
  std::string frontend_name = "radiometric";  ///< see frontendNames()
  FrontendConfig frontend;
  backend::EstimatorConfig estimator = defaultEstimator();
  PipelineConfig pipeline;

  /// The backend's defaults, except the camera-IMU time offset, which the odometry estimates
  /// online by default: a microbolometer lags the scene by its thermal time constant (~10 ms),
  /// 5 px at 1 rad/s on a 460 px lens (demo: ATE 2.4% -> 1.3% of the path).
  static backend::EstimatorConfig defaultEstimator() {
    backend::EstimatorConfig e;
    e.estimate_time_offset = true;
    return e;
  }
};

/// Reads tptio.yaml over the defaults. Throws InputError naming file, line and field.
OdometryConfig loadOdometryConfig(const std::string& path);
/// Parses YAML text (`name` stands for the file in messages).
OdometryConfig parseOdometryConfig(const std::string& text, const std::string& name);
/// The resolved configuration as tptio.yaml text, every field with a comment.
std::string toYaml(const OdometryConfig& config);

/// Kalibr IMU noise -> the backend's noise model (same units).
backend::ImuNoise toImuNoise(const ImuCalibration& imu);

}  // namespace tptio::odometry
