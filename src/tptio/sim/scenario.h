#pragma once
// Simulator configuration (one struct for the module) and the named scenario suite.
#include <cstdint>
#include <string>
#include <vector>

#include "tptio/camera/camera.h"
#include "tptio/core/lie.h"
#include "tptio/core/time.h"
#include "tptio/sim/imu.h"
#include "tptio/sim/scene.h"
#include "tptio/sim/sensor.h"
#include "tptio/sim/trajectory.h"

namespace tptio::sim {

struct SimCameraConfig {
  int width = 640, height = 512;  ///< the paper's resolution
  double rate_hz = 30.0;
  double hfov_deg = 57.0;  ///< horizontal field of view of the pinhole part
  Distortion distortion = Distortion::RadTan;
  std::vector<double> coeffs;  ///< empty: defaults for the model (radtan: -0.12 0.03 2e-4 -3e-4)
  /// Kalibr T_cam_imu (IMU frame -> camera frame). Default: camera looking along the IMU's x
  /// axis, 4 cm ahead, 1.5 cm right and 3 cm above the IMU, misaligned by about 1-2 degrees.
  SE3 T_c_i = defaultTci();
  double timeshift_cam_imu = 0.0;  ///< s; t_imu = t_cam + timeshift (Kalibr)
  static SE3 defaultTci();
};

struct SmokeConfig {
  double lwir_extinction_per_m = 0.0;     ///< at smoke density 1 (LWIR sees through)
  double visible_extinction_per_m = 0.0;  ///< at density 1 (cam1: opaque)
  double smoke_dK = 1.5;                  ///< smoke emission temperature above ambient
  double plume_amp = 0.3;                 ///< relative density modulation
};

struct SimConfig {
  std::string scenario = "demo";
  std::string description;
  std::uint64_t seed = 1;
  double duration_s = 20.0;
  std::string world = "lab_room";  ///< lab_room, lab_hall, corridor, mine, hall
  std::string motion = "room_walk";
  double start_offset_s = 0.0;  ///< > 0: start the motion program this far in (moving start)
  SimCameraConfig camera;
  ImuConfig imu;
  ThermalSensorConfig sensor;
  SmokeConfig smoke;
  double vignetting = 0.08;
  double housing_K = 303.15;
  bool depth = false;  ///< write ground-truth depth maps
  bool cam1 = false;   ///< write the co-registered 8-bit visible camera
  std::string trajectory_file;  ///< render along this trajectory (TUM / EuRoC csv) instead
  std::string imu_file;         ///< copy this real IMU csv instead of simulating one
  std::string textures_dir;     ///< real 16-bit thermal images used as wall textures
  int threads = 0;              ///< 0: all hardware threads (output does not depend on it)
  Timestamp epoch_ns = 1600000000000000000LL;  ///< camera/IMU time of sequence time 0
};

struct ScenarioInfo {
  std::string name, summary;
};
/// The suite, in display order.
std::vector<ScenarioInfo> listScenarios();
/// Default configuration of a named scenario. Throws InputError for an unknown name.
SimConfig scenarioConfig(const std::string& name);

/// The world of a configuration (textures loaded, seed mixed in). With a given trajectory
/// (config.trajectory_file), a furnished room is fitted around `trajectory_bounds` instead.
Scene buildWorld(const SimConfig& config, const Eigen::AlignedBox3d* trajectory_bounds = nullptr);
/// The motion of a configuration (for the program's worlds; not for --trajectory).
BodyTrajectory buildMotion(const SimConfig& config);
/// The camera model of a configuration.
CameraModel buildCamera(const SimCameraConfig& config);

/// Writes every parameter (and the seed) as YAML.
void writeScenarioYaml(const std::string& path, const SimConfig& config);

}  // namespace tptio::sim
