#include "tptio/sim/scenario.h"

#include <cmath>
#include <fstream>

#include <yaml-cpp/yaml.h>

#include "tptio/core/error.h"
#include "tptio/sim/worlds.h"

namespace tptio::sim {

namespace {
constexpr double kPi = 3.14159265358979323846;
}

SE3 SimCameraConfig::defaultTci() {
  // Body (IMU): x forward, y left, z up. Camera: z forward, x right, y down.
  Mat3 R_c_i;
  R_c_i << 0, -1, 0,  //
      0, 0, -1,       //
      1, 0, 0;
  R_c_i = so3::exp(Vec3(0.012, -0.02, 0.008)) * R_c_i;  // mounting misalignment (~1.4 deg)
  const Vec3 t_i_c(0.04, -0.015, 0.03);                 // camera center in the IMU frame
  return SE3(R_c_i, -(R_c_i * t_i_c));
}

CameraModel buildCamera(const SimCameraConfig& c) {
  if (c.width < 16 || c.height < 16 || c.width > 8192 || c.height > 8192)
    throw InputError("--resolution: must be between 16x16 and 8192x8192");
  if (!(c.rate_hz > 0 && c.rate_hz <= 1000)) throw InputError("--rate: must be in (0, 1000] Hz");
  if (!(c.hfov_deg > 10 && c.hfov_deg < 120)) throw InputError("camera hfov_deg: must be in (10, 120)");
  const double fx = 0.5 * c.width / std::tan(0.5 * c.hfov_deg * kPi / 180.0);
  std::vector<double> k = c.coeffs;
  if (k.empty()) {
    if (c.distortion == Distortion::RadTan) k = {-0.12, 0.03, 2e-4, -3e-4};
    if (c.distortion == Distortion::Equidistant) k = {0.02, -0.006, 0.001, -0.0002};
  }
  // Principal point slightly off center, as a real lens; scales with the resolution.
  const double cx = 0.5 * (c.width - 1) + 0.005 * c.width, cy = 0.5 * (c.height - 1) - 0.004 * c.height;
  return CameraModel(c.width, c.height, fx, fx, cx, cy, c.distortion, k);
}

std::vector<ScenarioInfo> listScenarios() {
  return {
      {"demo", "20 s in a furnished lab: 2 s static, walk with sidesteps and turns, one NUC (README demo)"},
      {"demo_moving_start", "the demo already walking at t = 0 (no static segment)"},
      {"lab_loop", "paper Table I: 85 m walk along a lab hall and back, with a look-around (120 s)"},
      {"lab_loop_moving_start", "lab_loop started while walking"},
      {"corridor_smoke_light", "room -> 0.67 m door -> 30 m corridor -> door -> smoke room and back, light smoke"},
      {"corridor_smoke_heavy", "the corridor walk in dense smoke (visible light fails, LWIR attenuated)"},
      {"mine_tunnel", "rough rock tunnel with arches, duct and dust; walk in and out (110 s)"},
      {"low_contrast_hall", "nearly isothermal 40 m hall: scarce thermal gradients (60 s)"},
      {"nuc_storm", "lab walk with a NUC freeze every 3-5 s (60 s)"},
      {"fpn_heavy", "lab walk with strong column/pixel FPN and fast drift (60 s)"},
      {"fast_rotation", "fast handheld pans and tilts up to ~4 rad/s, pure-rotation segments (40 s)"},
      {"drone_aggressive", "drone flying fast figure-eights through the lab (40 s)"},
  };
}

SimConfig scenarioConfig(const std::string& name) {
  SimConfig c;
  c.scenario = name;
  bool found = false;
  for (const auto& s : listScenarios())
    if (s.name == name) {
      c.description = s.summary;
      found = true;
    }
  if (!found) {
    std::string names;
    for (const auto& s : listScenarios()) names += (names.empty() ? "" : ", ") + s.name;
    throw InputError("--scenario: unknown scenario '" + name + "' (known: " + names + ")");
  }
  auto& S = c.sensor;
  if (name == "demo" || name == "demo_moving_start") {
    c.duration_s = 20;
    c.world = "lab_room";
    c.motion = "room_walk";
    S.nuc_first_after_s = 9;
    S.nuc_interval_min_s = 10;
    S.nuc_interval_max_s = 14;
    S.nuc_freeze_min_s = 0.25;
    S.nuc_freeze_max_s = 0.35;
    S.gain_event_rate_per_min = 0;
    if (name == "demo_moving_start") c.start_offset_s = 4.0;
  } else if (name == "lab_loop" || name == "lab_loop_moving_start") {
    c.duration_s = 120;
    c.world = "lab_hall";
    c.motion = "hall_out_and_back";
    if (name == "lab_loop_moving_start") c.start_offset_s = 6.0;
  } else if (name == "corridor_smoke_light" || name == "corridor_smoke_heavy") {
    c.duration_s = 90;
    c.world = "corridor";
    c.motion = "corridor_walk";
    const bool heavy = name == "corridor_smoke_heavy";
    c.smoke.lwir_extinction_per_m = heavy ? 0.15 : 0.03;
    c.smoke.visible_extinction_per_m = heavy ? 3.0 : 0.4;
    c.smoke.smoke_dK = heavy ? 3.0 : 1.0;
    c.cam1 = false;
  } else if (name == "mine_tunnel") {
    c.duration_s = 110;
    c.world = "mine";
    c.motion = "mine_walk";
    c.smoke.lwir_extinction_per_m = 0.02;
    c.smoke.visible_extinction_per_m = 0.3;
    c.smoke.smoke_dK = 0.0;
  } else if (name == "low_contrast_hall") {
    c.duration_s = 60;
    c.world = "hall";
    c.motion = "hall_loop";
  } else if (name == "nuc_storm") {
    c.duration_s = 60;
    c.world = "lab_room";
    c.motion = "room_walk";
    S.nuc_first_after_s = 3;
    S.nuc_interval_min_s = 3;
    S.nuc_interval_max_s = 5;
    S.nuc_level_jump_K = 0.8;
  } else if (name == "fpn_heavy") {
    c.duration_s = 60;
    c.world = "lab_room";
    c.motion = "room_walk";
    S.fpn_column_K = 0.15;
    S.fpn_pixel_K = 0.10;
    S.fpn_lowfreq_K = 0.30;
    S.fpn_gain_sigma = 0.03;
    S.fpn_drift_K_per_min = 0.4;
    S.global_drift_K_per_min = 1.5;
    S.nuc_interval_min_s = 40;
    S.nuc_interval_max_s = 55;
  } else if (name == "fast_rotation") {
    c.duration_s = 40;
    c.world = "lab_room";
    c.motion = "fast_rotation";
  } else if (name == "drone_aggressive") {
    c.duration_s = 40;
    c.world = "lab_room";
    c.motion = "drone";
  }
  return c;
}

Scene buildWorld(const SimConfig& c, const Eigen::AlignedBox3d* bounds) {
  Scene s;
  if (!c.trajectory_file.empty() && bounds) {
    // A furnished room around the given trajectory: 2.5 m beyond it on every side (furniture
    // reaches 0.8 m from the walls), at least 6 m x 6 m x 3 m.
    Vec3f lo = bounds->min().cast<float>() - Vec3f(2.5f, 2.5f, 0.0f);
    Vec3f hi = bounds->max().cast<float>() + Vec3f(2.5f, 2.5f, 0.0f);
    lo.z() = static_cast<float>(bounds->min().z()) - 1.5f;
    hi.z() = std::max(static_cast<float>(bounds->max().z()) + 1.2f, lo.z() + 3.0f);
    for (int a = 0; a < 2; ++a)
      if (hi[a] - lo[a] < 6.0f) {
        const float m = 0.5f * (hi[a] + lo[a]);
        lo[a] = m - 3.0f;
        hi[a] = m + 3.0f;
      }
    s = buildLabRoom(lo, hi);
    s.name = "room fitted around " + c.trajectory_file;
  } else if (c.world == "lab_room") {
    s = buildLabRoom(Vec3f(-6, -4.5f, 0), Vec3f(6, 4.5f, 3.4f), {{4.3, -2.7}, {-4.4, 2.9}});
  } else if (c.world == "lab_hall") {
    s = buildLabHall();
  } else if (c.world == "corridor") {
    s = buildCorridor();
  } else if (c.world == "mine") {
    s = buildMine();
  } else if (c.world == "hall") {
    s = buildLowContrastHall();
  } else {
    throw InputError("world: unknown world '" + c.world + "' (lab_room, lab_hall, corridor, mine, hall)");
  }
  if (!c.textures_dir.empty()) {
    s.textures = loadThermalTextures(c.textures_dir);
    // Real thermal image content on walls, floors and large furniture: 1 image = 5 m x 4 m.
    for (size_t i = 0; i < s.materials.size(); ++i) {
      Material& m = s.materials[i];
      if (m.low_scale_m < 1.0f) continue;  // small objects keep their procedural texture
      m.texture = static_cast<int>(i % s.textures.size());
      m.texture_m_per_px = 5.0f / 640.0f;
      m.texture_amp_K = 0.35f;
      m.low_amp_K *= 0.5f;
    }
  }
  s.reseed(c.seed);
  return s;
}

BodyTrajectory buildMotion(const SimConfig& c) {
  const double need = c.duration_s + c.start_offset_s + 3.0;
  BodyTrajectory traj;
  if (c.motion == "room_walk") {
    PathBuilder p(Vec3(-3.0, 0.0, 1.45), 0.0, 0.08, 0.4);
    p.hold(2.2);
    while (p.time() < need) {
      p.walkTo(-0.5, -1.4, 0.8);
      p.moveTo(1.8, -1.6, 0.6, -1.1);  // sidestep, looking at the -y wall: parallax
      p.turnBy(0.9, 1.3);
      p.walkTo(3.0, 1.2, 0.8);
      p.turnBy(0.8, 1.2);
      p.walkTo(0.5, 2.1, 0.8);
      p.moveTo(-1.8, 2.0, 0.6, 1.4);  // sidestep along the +y wall (windows, radiators)
      p.walkTo(-3.2, 0.6, 0.8);
      p.walkTo(-3.0, 0.0, 0.5);
      p.turnBy(0.0, 0.5);
    }
    traj = p.buildHandheld();
  } else if (c.motion == "hall_out_and_back") {
    PathBuilder p(Vec3(0.0, 0.0, 1.45), 0.0, 0.06, 0.4);
    p.hold(2.0);
    while (p.time() < need) {
      p.walkTo(42.0, 0.0, 1.6);
      p.turnBy(1.1, 1.8);  // look around: pure rotation
      p.turnBy(-2.2, 3.0);
      p.turnBy(1.1, 1.8);
      p.walkTo(85.0, 0.0, 1.6);
      p.turnBy(kPi, 3.5);
      p.walkTo(0.0, 0.0, 1.6);
      p.turnBy(kPi, 3.5);
    }
    traj = p.buildHandheld();
  } else if (c.motion == "corridor_walk") {
    PathBuilder p(Vec3(-4.5, 0.0, 1.45), 0.0, 0.06, 0.4);
    p.hold(2.0);
    while (p.time() < need) {
      p.walkTo(-1.2, 0.0, 1.0);
      p.walkTo(1.5, 0.0, 0.6);  // door 1 (0.67 m) at x = -0.2 .. 0
      p.walkTo(28.3, 0.0, 1.3);
      p.walkTo(31.5, 0.0, 0.6);  // door 2 at x = 30 .. 30.2
      p.walkTo(34.0, 2.2, 0.9);
      p.walkTo(36.3, 1.2, 0.9);
      p.walkTo(36.5, -1.5, 0.9);
      p.walkTo(35.0, 0.0, 0.9);
      p.walkTo(31.2, 0.0, 1.0);
      p.walkTo(28.8, 0.0, 0.6);
      p.walkTo(1.5, 0.0, 1.3);
      p.walkTo(-1.2, 0.0, 0.6);
      p.walkTo(-4.5, 0.0, 1.0);
      p.turnBy(kPi, 3.0);
    }
    traj = p.buildHandheld();
  } else if (c.motion == "mine_walk") {
    PathBuilder p(Vec3(0.0, 0.0, 1.5), 0.0, 0.1, 0.4);
    p.hold(2.0);
    while (p.time() < need) {
      p.walkTo(18.0, 0.3, 1.1);
      p.turnBy(1.2, 2.0);  // look at the wall
      p.turnBy(-1.2, 2.0);
      p.walkTo(36.0, -0.2, 1.1);
      p.walkTo(52.0, 0.3, 1.1);
      p.turnBy(kPi, 3.5);
      p.walkTo(0.0, 0.0, 1.1);
      p.turnBy(kPi, 3.5);
    }
    traj = p.buildHandheld(1.7, 0.02);
  } else if (c.motion == "hall_loop") {
    PathBuilder p(Vec3(-12.0, -9.5, 1.5), 0.0, 0.05, 0.4);
    p.hold(2.0);
    while (p.time() < need) {
      p.walkTo(12.0, -9.5, 1.3);
      p.walkTo(12.0, 9.0, 1.3);
      p.walkTo(-12.0, 9.0, 1.3);
      p.walkTo(-12.0, -9.5, 1.3);
    }
    traj = p.buildHandheld();
  } else if (c.motion == "fast_rotation") {
    PathBuilder p(Vec3(-3.0, 0.0, 1.45), 0.0, 0.08, 0.2);
    p.hold(2.0);
    while (p.time() < need) {
      p.turnBy(1.6, 0.7);  // fast pans in place
      p.turnBy(-3.2, 1.2);
      p.turnBy(1.6, 0.7);
      p.hold(0.4);
      p.walkTo(1.5, 1.0, 1.0);
      p.tilt(-0.3, 0.15, 0.45);  // fast tilts
      p.tilt(0.4, -0.15, 0.6);
      p.tilt(0.08, 0.0, 0.45);
      p.turnBy(2.0, 0.9);
      p.hold(0.3);
      p.walkTo(-2.5, -1.0, 1.0);
      p.turnBy(-1.5, 0.6);
      p.turnBy(1.5, 0.6);
      p.walkTo(-3.0, 0.0, 0.8);
    }
    traj = p.buildHandheld();
  } else if (c.motion == "drone") {
    PathBuilder p(Vec3(-3.5, 0.0, 1.2), 0.0, 0.0, 0.3);
    p.hold(2.0);
    while (p.time() < need) {
      p.flyTo(Vec3(-1.0, -2.0, 1.6), 2.5, -0.6);
      p.flyTo(Vec3(2.0, -1.8, 2.1), 2.8, 0.3);
      p.flyTo(Vec3(3.5, 0.0, 1.5), 2.5, 1.4);
      p.flyTo(Vec3(2.0, 2.0, 1.1), 2.8, 2.6);
      p.flyTo(Vec3(-1.0, 2.0, 1.8), 2.5, 3.6);
      p.flyTo(Vec3(-3.5, 0.0, 1.2), 2.5, 4.8);
      p.flyTo(Vec3(-3.5, 0.0, 1.2), 1.0, 2.0 * kPi);  // yaw back in a hover
    }
    traj = p.buildDrone(c.imu.gravity);
  } else {
    throw InputError("motion: unknown motion program '" + c.motion + "'");
  }
  return c.start_offset_s > 0 ? traj.shifted(c.start_offset_s) : traj;
}

// ---------------------------------------------------------------------------------------------
void writeScenarioYaml(const std::string& path, const SimConfig& c) {
  YAML::Emitter y;
  y.SetDoublePrecision(12);
  y << YAML::Comment("tptio simulate: every parameter of this sequence (same seed => same bytes)");
  y << YAML::BeginMap;
  y << YAML::Key << "scenario" << YAML::Value << c.scenario;
  y << YAML::Key << "description" << YAML::Value << c.description;
  y << YAML::Key << "seed" << YAML::Value << c.seed;
  y << YAML::Key << "duration_s" << YAML::Value << c.duration_s;
  y << YAML::Key << "world" << YAML::Value << c.world;
  y << YAML::Key << "motion" << YAML::Value << c.motion;
  y << YAML::Key << "start_offset_s" << YAML::Value << c.start_offset_s;
  y << YAML::Key << "epoch_ns" << YAML::Value << c.epoch_ns;
  y << YAML::Key << "trajectory_file" << YAML::Value << c.trajectory_file;
  y << YAML::Key << "imu_file" << YAML::Value << c.imu_file;
  y << YAML::Key << "textures_dir" << YAML::Value << c.textures_dir;
  y << YAML::Key << "depth" << YAML::Value << c.depth;
  y << YAML::Key << "cam1" << YAML::Value << c.cam1;
  const CameraModel cam = buildCamera(c.camera);
  y << YAML::Key << "camera" << YAML::Value << YAML::BeginMap;
  y << YAML::Key << "resolution" << YAML::Value << YAML::Flow << std::vector<int>{c.camera.width, c.camera.height};
  y << YAML::Key << "rate_hz" << YAML::Value << c.camera.rate_hz;
  y << YAML::Key << "hfov_deg" << YAML::Value << c.camera.hfov_deg;
  y << YAML::Key << "intrinsics" << YAML::Value << YAML::Flow
    << std::vector<double>{cam.fx(), cam.fy(), cam.cx(), cam.cy()};
  y << YAML::Key << "distortion_model" << YAML::Value << distortionName(cam.distortion());
  y << YAML::Key << "distortion_coeffs" << YAML::Value << YAML::Flow
    << std::vector<double>(cam.coeffs().begin(), cam.coeffs().end());
  const Eigen::Matrix4d T = c.camera.T_c_i.matrix();
  y << YAML::Key << "T_cam_imu" << YAML::Value << YAML::BeginSeq;
  for (int r = 0; r < 4; ++r) y << YAML::Flow << std::vector<double>{T(r, 0), T(r, 1), T(r, 2), T(r, 3)};
  y << YAML::EndSeq;
  y << YAML::Key << "timeshift_cam_imu" << YAML::Value << c.camera.timeshift_cam_imu;
  y << YAML::Key << "vignetting" << YAML::Value << c.vignetting;
  y << YAML::Key << "housing_K" << YAML::Value << c.housing_K;
  y << YAML::EndMap;
  const auto& s = c.sensor;
  y << YAML::Key << "sensor" << YAML::Value << YAML::BeginMap;
  y << YAML::Key << "bits" << YAML::Value << s.bits;
  y << YAML::Key << "counts_per_kelvin" << YAML::Value << s.counts_per_kelvin;
  y << YAML::Key << "counts_at_reference" << YAML::Value << s.counts_at_reference;
  y << YAML::Key << "reference_K" << YAML::Value << s.reference_K;
  y << YAML::Key << "netd_K" << YAML::Value << s.netd_K;
  y << YAML::Key << "fpn_column_K" << YAML::Value << s.fpn_column_K;
  y << YAML::Key << "fpn_pixel_K" << YAML::Value << s.fpn_pixel_K;
  y << YAML::Key << "fpn_lowfreq_K" << YAML::Value << s.fpn_lowfreq_K;
  y << YAML::Key << "fpn_gain_sigma" << YAML::Value << s.fpn_gain_sigma;
  y << YAML::Key << "fpn_drift_K_per_min" << YAML::Value << s.fpn_drift_K_per_min;
  y << YAML::Key << "global_drift_K_per_min" << YAML::Value << s.global_drift_K_per_min;
  y << YAML::Key << "nuc_interval_s" << YAML::Value << YAML::Flow << std::vector<double>{s.nuc_interval_min_s, s.nuc_interval_max_s};
  y << YAML::Key << "nuc_first_after_s" << YAML::Value << s.nuc_first_after_s;
  y << YAML::Key << "nuc_freeze_s" << YAML::Value << YAML::Flow << std::vector<double>{s.nuc_freeze_min_s, s.nuc_freeze_max_s};
  y << YAML::Key << "nuc_level_jump_K" << YAML::Value << s.nuc_level_jump_K;
  y << YAML::Key << "gain_event_rate_per_min" << YAML::Value << s.gain_event_rate_per_min;
  y << YAML::Key << "gain_event_sigma" << YAML::Value << s.gain_event_sigma;
  y << YAML::Key << "offset_event_sigma_K" << YAML::Value << s.offset_event_sigma_K;
  y << YAML::Key << "time_constant_s" << YAML::Value << s.time_constant_s;
  y << YAML::Key << "lag_max_samples" << YAML::Value << s.lag_max_samples;
  y << YAML::Key << "blur_sigma_px" << YAML::Value << s.blur_sigma_px;
  y << YAML::Key << "noise" << YAML::Value << s.noise;
  y << YAML::Key << "fpn" << YAML::Value << s.fpn;
  y << YAML::EndMap;
  y << YAML::Key << "smoke" << YAML::Value << YAML::BeginMap;
  y << YAML::Key << "lwir_extinction_per_m" << YAML::Value << c.smoke.lwir_extinction_per_m;
  y << YAML::Key << "visible_extinction_per_m" << YAML::Value << c.smoke.visible_extinction_per_m;
  y << YAML::Key << "smoke_dK" << YAML::Value << c.smoke.smoke_dK;
  y << YAML::Key << "plume_amp" << YAML::Value << c.smoke.plume_amp;
  y << YAML::EndMap;
  const auto& m = c.imu;
  y << YAML::Key << "imu" << YAML::Value << YAML::BeginMap;
  y << YAML::Key << "rate_hz" << YAML::Value << m.rate_hz;
  y << YAML::Key << "gyroscope_noise_density" << YAML::Value << m.gyro_noise_density;
  y << YAML::Key << "gyroscope_random_walk" << YAML::Value << m.gyro_random_walk;
  y << YAML::Key << "accelerometer_noise_density" << YAML::Value << m.accel_noise_density;
  y << YAML::Key << "accelerometer_random_walk" << YAML::Value << m.accel_random_walk;
  y << YAML::Key << "gyro_bias_sigma" << YAML::Value << m.gyro_bias_sigma;
  y << YAML::Key << "accel_bias_sigma" << YAML::Value << m.accel_bias_sigma;
  y << YAML::Key << "gravity" << YAML::Value << m.gravity;
  y << YAML::Key << "noise" << YAML::Value << m.noise;
  y << YAML::EndMap;
  y << YAML::EndMap;
  std::ofstream out(path);
  if (!out) throw InputError(where(path, 0, "cannot write"));
  out << y.c_str() << "\n";
}

}  // namespace tptio::sim
