// Kalibr camchain.yaml / imu.yaml and EuRoC sensor.yaml readers and writers.
//
// Kalibr camchain.yaml (one block per camera):
//   cam0:
//     T_cam_imu: [[r r r t], [r r r t], [r r r t], [0 0 0 1]]   # T_c_i, IMU -> camera
//     camera_model: pinhole          intrinsics: [fu, fv, pu, pv]
//     distortion_model: radtan|equidistant|none   distortion_coeffs: [k1 k2 p1 p2] | [k1..k4] | []
//     resolution: [w, h]   timeshift_cam_imu: s (optional, 0)   rostopic: /topic (optional)
// Kalibr imu.yaml: the noise fields + update_rate (+ rostopic) either at top level (Kalibr's
// input format, which the writer produces) or inside an imu0 block (Kalibr's imu-camchain output).
// EuRoC sensor.yaml: T_BS {cols, rows, data} = T_body_sensor, body = IMU frame.
#include "tptio/data/calibration.h"

#include <cmath>
#include <fstream>
#include <sstream>

#include "tptio/core/error.h"
#include "tptio/data/yaml_util.h"

namespace tptio {
namespace {

using yaml::formatDouble;
using yaml::Section;

double positive(const Section& s, const std::string& key) {
  const double v = s.number(key);
  if (!(v > 0)) s.fail(key, "must be > 0, got " + formatDouble(v));
  return v;
}

void checkSensorType(const Section& s, const std::string& expected) {
  if (!s.has("sensor_type")) return;
  const std::string type = s.string("sensor_type");
  if (type != expected)
    s.fail("sensor_type", "expected '" + expected + "', got '" + type + "' (wrong sensor.yaml?)");
}

// Builds the camera model, attributing CameraModel's own checks to the fields they concern.
CameraModel makeCamera(const Section& s, const std::string& resolutionKey,
                       const std::string& intrinsicsKey, const std::string& modelKey,
                       const std::string& coeffsKey) {
  const std::vector<long> res = s.integers(resolutionKey, 2);
  if (res[0] <= 0 || res[1] <= 0 || res[0] > 100000 || res[1] > 100000)
    s.fail(resolutionKey, "expected [width, height] > 0, got [" + std::to_string(res[0]) + ", " +
                              std::to_string(res[1]) + "]");
  const std::vector<double> k = s.numbers(intrinsicsKey, 4);
  if (!(k[0] > 0) || !(k[1] > 0))
    s.fail(intrinsicsKey, "focal lengths fu, fv must be > 0 (expected [fu, fv, pu, pv])");

  const std::string modelName = s.string(modelKey);
  Distortion model = Distortion::None;
  try {
    model = parseDistortion(modelName);
  } catch (const InputError& e) {
    s.fail(modelKey, e.what());
  }
  std::vector<double> coeffs;
  if (model == Distortion::None) {
    if (s.has(coeffsKey)) coeffs = s.numbers(coeffsKey);
    if (!coeffs.empty() && coeffs.size() != 4)
      s.fail(coeffsKey, "expected no coefficients (or 4 zeros) for distortion model none, got " +
                            std::to_string(coeffs.size()));
  } else {
    coeffs = s.numbers(coeffsKey, 4);
  }
  try {
    return CameraModel(static_cast<int>(res[0]), static_cast<int>(res[1]), k[0], k[1], k[2], k[3],
                       model, coeffs);
  } catch (const InputError& e) {
    throw InputError(s.file() + ": " + s.path() + ": " + e.what());
  }
}

std::ofstream openForWrite(const std::string& path) {
  std::ofstream out(path, std::ios::trunc);
  if (!out) throw InputError(path + ": cannot open for writing");
  return out;
}

void finishWrite(std::ofstream& out, const std::string& path) {
  out.flush();
  if (!out) throw InputError(path + ": write error");
}

std::string list(const std::vector<double>& v) {
  std::string s = "[";
  for (std::size_t i = 0; i < v.size(); ++i) s += (i ? ", " : "") + formatDouble(v[i]);
  return s + "]";
}

}  // namespace

CameraCalibration loadCamchain(const std::string& path, const std::string& camera) {
  const Section root(yaml::loadFile(path), path);
  if (!root.has(camera)) {
    std::string found;
    for (const auto& kv : root.node())
      found += (found.empty() ? "" : ", ") + kv.first.as<std::string>("?");
    throw InputError(path + ": " + camera + ": missing (required camera block; the file has: " +
                     (found.empty() ? "nothing" : found) + ")");
  }
  const Section cam = root.section(camera);

  const std::string model = cam.string("camera_model");
  if (model != "pinhole")
    cam.fail("camera_model", "only 'pinhole' is supported, got '" + model + "'");

  CameraCalibration calib;
  calib.camera = makeCamera(cam, "resolution", "intrinsics", "distortion_model", "distortion_coeffs");
  const Eigen::Matrix4d T =
      yaml::checkedTransform(cam.matrix4Nested("T_cam_imu"), path, cam.field("T_cam_imu"));
  calib.T_c_i = SE3::fromMatrix(T);
  calib.timeshift_cam_imu = cam.number("timeshift_cam_imu", 0.0);
  if (std::fabs(calib.timeshift_cam_imu) > 10.0)
    cam.fail("timeshift_cam_imu", "implausible time shift " + formatDouble(calib.timeshift_cam_imu) +
                                      " s (expected seconds, |shift| <= 10)");
  calib.rostopic = cam.string("rostopic", "");
  return calib;
}

ImuCalibration loadImuYaml(const std::string& path, const std::string& imu) {
  const Section root(yaml::loadFile(path), path);
  // Kalibr's imu-camchain output nests the fields under imu0; its input format is flat.
  const bool nested = root.has(imu);
  if (!nested && !root.has("accelerometer_noise_density") && !root.has("gyroscope_noise_density"))
    throw InputError(path + ": " + imu +
                     ": missing (neither an '" + imu + "' block nor top-level IMU noise fields)");
  const Section s = nested ? root.section(imu) : root;

  ImuCalibration calib;
  calib.accelerometer_noise_density = positive(s, "accelerometer_noise_density");
  calib.accelerometer_random_walk = positive(s, "accelerometer_random_walk");
  calib.gyroscope_noise_density = positive(s, "gyroscope_noise_density");
  calib.gyroscope_random_walk = positive(s, "gyroscope_random_walk");
  calib.update_rate = positive(s, "update_rate");
  calib.rostopic = s.string("rostopic", "");
  return calib;
}

CameraCalibration loadEurocCameraYaml(const std::string& path) {
  const Section s(yaml::loadFile(path), path);
  checkSensorType(s, "camera");
  if (s.has("camera_model")) {
    const std::string model = s.string("camera_model");
    if (model != "pinhole") s.fail("camera_model", "only 'pinhole' is supported, got '" + model + "'");
  }
  CameraCalibration calib;
  calib.camera =
      makeCamera(s, "resolution", "intrinsics", "distortion_model", "distortion_coefficients");

  const Section tbs = s.section("T_BS");
  const long rows = tbs.integer("rows"), cols = tbs.integer("cols");
  if (rows != 4) tbs.fail("rows", "expected 4, got " + std::to_string(rows));
  if (cols != 4) tbs.fail("cols", "expected 4, got " + std::to_string(cols));
  const std::vector<double> d = tbs.numbers("data", 16);
  Eigen::Matrix4d T_b_s;
  for (int r = 0; r < 4; ++r)
    for (int c = 0; c < 4; ++c) T_b_s(r, c) = d[static_cast<std::size_t>(4 * r + c)];
  // T_BS maps sensor (camera) coordinates into the body (= IMU) frame: T_i_c.
  const SE3 T_i_c = SE3::fromMatrix(yaml::checkedTransform(T_b_s, path, tbs.field("data")));
  calib.T_c_i = T_i_c.inverse();
  calib.timeshift_cam_imu = 0.0;  // EuRoC timestamps are hardware-synchronized
  calib.rate_hz = s.number("rate_hz", 0.0);
  if (calib.rate_hz < 0) s.fail("rate_hz", "must be >= 0");
  return calib;
}

ImuCalibration loadEurocImuYaml(const std::string& path) {
  const Section s(yaml::loadFile(path), path);
  checkSensorType(s, "imu");
  ImuCalibration calib;
  calib.gyroscope_noise_density = positive(s, "gyroscope_noise_density");
  calib.gyroscope_random_walk = positive(s, "gyroscope_random_walk");
  calib.accelerometer_noise_density = positive(s, "accelerometer_noise_density");
  calib.accelerometer_random_walk = positive(s, "accelerometer_random_walk");
  calib.update_rate = positive(s, "rate_hz");
  return calib;
}

void writeCamchain(const std::string& path, const CameraCalibration& calib) {
  const CameraModel& cam = calib.camera;
  const Eigen::Matrix4d T = calib.T_c_i.matrix();
  std::ostringstream os;
  os << "# Kalibr camchain (written by tptio). T_cam_imu = T_c_i maps IMU-frame points into the\n"
        "# camera frame; timeshift_cam_imu in s with t_imu = t_cam + timeshift.\n";
  os << "cam0:\n  T_cam_imu:\n";
  for (int r = 0; r < 4; ++r)
    os << "  - " << list({T(r, 0), T(r, 1), T(r, 2), T(r, 3)}) << "\n";
  os << "  cam_overlaps: []\n";
  os << "  camera_model: pinhole\n";
  const auto& k = cam.coeffs();
  if (cam.distortion() == Distortion::None)
    os << "  distortion_coeffs: []\n";
  else
    os << "  distortion_coeffs: " << list({k[0], k[1], k[2], k[3]}) << "\n";
  os << "  distortion_model: " << distortionName(cam.distortion()) << "\n";
  os << "  intrinsics: " << list({cam.fx(), cam.fy(), cam.cx(), cam.cy()}) << "\n";
  os << "  resolution: [" << cam.width() << ", " << cam.height() << "]\n";
  os << "  rostopic: " << yaml::quoteString(calib.rostopic) << "\n";
  os << "  timeshift_cam_imu: " << formatDouble(calib.timeshift_cam_imu) << "\n";
  std::ofstream out = openForWrite(path);
  out << os.str();
  finishWrite(out, path);
}

void writeImuYaml(const std::string& path, const ImuCalibration& calib) {
  std::ostringstream os;
  os << "# Kalibr imu.yaml (written by tptio): continuous-time noise densities and random walks.\n";
  os << "accelerometer_noise_density: " << formatDouble(calib.accelerometer_noise_density)
     << "  # m/s^2/sqrt(Hz)\n";
  os << "accelerometer_random_walk: " << formatDouble(calib.accelerometer_random_walk)
     << "  # m/s^3/sqrt(Hz)\n";
  os << "gyroscope_noise_density: " << formatDouble(calib.gyroscope_noise_density)
     << "  # rad/s/sqrt(Hz)\n";
  os << "gyroscope_random_walk: " << formatDouble(calib.gyroscope_random_walk)
     << "  # rad/s^2/sqrt(Hz)\n";
  os << "rostopic: " << yaml::quoteString(calib.rostopic) << "\n";
  os << "update_rate: " << formatDouble(calib.update_rate) << "  # Hz\n";
  std::ofstream out = openForWrite(path);
  out << os.str();
  finishWrite(out, path);
}

}  // namespace tptio
