// Calibration readers/writers: Kalibr camchain.yaml / imu.yaml, EuRoC sensor.yaml.
#include <gtest/gtest.h>

#include <cmath>
#include <limits>
#include <regex>
#include <string>
#include <utility>
#include <vector>

#include "test_util.h"
#include "tptio/core/error.h"
#include "tptio/data/calibration.h"
#include "tptio/data/yaml_util.h"

namespace tptio {
namespace {

using test::TempDir;
using test::writeText;

// Kalibr's camchain for EuRoC cam0 (as distributed with Kalibr's EuRoC example results).
const char* kKalibrRadtan = R"(cam0:
  T_cam_imu:
  - [0.0148655429818, 0.999557249008, -0.0257744366974, 0.0652229095355]
  - [-0.999880929698, 0.0149672133247, 0.00375618835797, -0.0207063854849]
  - [0.00414029679422, 0.025715529948, 0.999660727178, -0.00805460011478]
  - [0.0, 0.0, 0.0, 1.0]
  cam_overlaps: [1]
  camera_model: pinhole
  distortion_coeffs: [-0.28340811, 0.07395907, 0.00019359, 1.76187114e-05]
  distortion_model: radtan
  intrinsics: [458.654, 457.296, 367.215, 248.375]
  resolution: [752, 480]
  rostopic: /cam0/image_raw
  timeshift_cam_imu: 0.0015
cam1:
  camera_model: pinhole
)";

// A fisheye camera (TUM-VI style) with equidistant distortion.
const char* kKalibrEquidistant = R"(cam0:
  T_cam_imu:
  - [-0.9995110484978581, 0.030299116376600627, -0.0077218830287333565, 0.046782042392850626]
  - [0.00750438266713758, -0.007218090826864835, -0.9999457883488571, -0.07152205049346317]
  - [-0.030353265130581926, -0.999514793890484, 0.006987468408078376, -0.04565543863839287]
  - [0.0, 0.0, 0.0, 1.0]
  camera_model: pinhole
  distortion_coeffs: [0.0034823894022493434, 0.0007150348452162257, -0.0020532361418706202, 0.00020293673591811182]
  distortion_model: equidistant
  intrinsics: [190.97847715128717, 190.9733070521226, 254.93170605935475, 256.8974428996504]
  resolution: [512, 512]
  rostopic: /cam0/image_raw
)";

// EuRoC's mav0/cam0/sensor.yaml, verbatim (OpenCV-style %YAML:1.0 first line included).
const char* kEurocCamera = R"(%YAML:1.0
# General sensor definitions.
sensor_type: camera
comment: VI-Sensor cam0 (MT9M034)

# Sensor extrinsics wrt. the body-frame.
T_BS:
  cols: 4
  rows: 4
  data: [0.0148655429818, -0.999880929698, 0.00414029679422, -0.0216401454975,
         0.999557249008, 0.0149672133247, 0.025715529948, -0.064676986768,
        -0.0257744366974, 0.00375618835797, 0.999660727178, 0.00981073058949,
         0.0, 0.0, 0.0, 1.0]

# Camera specific definitions.
rate_hz: 20
resolution: [752, 480]
camera_model: pinhole
intrinsics: [458.654, 457.296, 367.215, 248.375] #fu, fv, cu, cv
distortion_model: radial-tangential
distortion_coefficients: [-0.28340811, 0.07395907, 0.00019359, 1.76187114e-05]
)";

const char* kEurocImu = R"(%YAML:1.0
#Default imu sensor yaml file
sensor_type: imu
comment: VI-Sensor IMU (ADIS16448)

# Sensor extrinsics wrt. the body-frame.
T_BS:
  cols: 4
  rows: 4
  data: [1.0, 0.0, 0.0, 0.0,
         0.0, 1.0, 0.0, 0.0,
         0.0, 0.0, 1.0, 0.0,
         0.0, 0.0, 0.0, 1.0]
rate_hz: 200

# inertial sensor noise model parameters (static)
gyroscope_noise_density: 1.6968e-04     # [ rad / s / sqrt(Hz) ]   ( gyro "white noise" )
gyroscope_random_walk: 1.9393e-05       # [ rad / s^2 / sqrt(Hz) ] ( gyro bias diffusion )
accelerometer_noise_density: 2.0000e-3  # [ m / s^2 / sqrt(Hz) ]   ( accel "white noise" )
accelerometer_random_walk: 3.0000e-3    # [ m / s^3 / sqrt(Hz) ].  ( accel bias diffusion )
)";

std::string errorOf(const std::function<void()>& f) {
  try {
    f();
  } catch (const InputError& e) {
    return e.what();
  } catch (const std::exception& e) {
    return std::string("NOT AN InputError: ") + e.what();
  }
  return "NO ERROR";
}

TEST(KalibrCamchain, ParsesRadtan) {
  TempDir dir;
  const std::string path = dir.file("camchain.yaml");
  writeText(path, kKalibrRadtan);
  const CameraCalibration c = loadCamchain(path);
  EXPECT_EQ(c.camera.width(), 752);
  EXPECT_EQ(c.camera.height(), 480);
  EXPECT_DOUBLE_EQ(c.camera.fx(), 458.654);
  EXPECT_DOUBLE_EQ(c.camera.fy(), 457.296);
  EXPECT_DOUBLE_EQ(c.camera.cx(), 367.215);
  EXPECT_DOUBLE_EQ(c.camera.cy(), 248.375);
  EXPECT_EQ(c.camera.distortion(), Distortion::RadTan);
  EXPECT_DOUBLE_EQ(c.camera.coeffs()[0], -0.28340811);
  EXPECT_DOUBLE_EQ(c.camera.coeffs()[3], 1.76187114e-05);
  EXPECT_DOUBLE_EQ(c.timeshift_cam_imu, 0.0015);
  EXPECT_EQ(c.rostopic, "/cam0/image_raw");
  // T_cam_imu is T_c_i: its translation column is t_c_i, the IMU origin seen from the camera.
  EXPECT_NEAR(c.T_c_i.t.x(), 0.0652229095355, 1e-12);
  EXPECT_NEAR(c.T_c_i.t.y(), -0.0207063854849, 1e-12);
  EXPECT_NEAR(c.T_c_i.R()(0, 1), 0.999557249008, 1e-6);
  EXPECT_NEAR(c.T_c_i.R()(1, 0), -0.999880929698, 1e-6);
  EXPECT_NEAR(c.T_c_i.R().determinant(), 1.0, 1e-12);
}

TEST(KalibrCamchain, ParsesEquidistantAndDefaults) {
  TempDir dir;
  const std::string path = dir.file("camchain.yaml");
  writeText(path, kKalibrEquidistant);
  const CameraCalibration c = loadCamchain(path);
  EXPECT_EQ(c.camera.distortion(), Distortion::Equidistant);
  EXPECT_EQ(c.camera.width(), 512);
  EXPECT_DOUBLE_EQ(c.camera.fx(), 190.97847715128717);
  EXPECT_DOUBLE_EQ(c.camera.coeffs()[2], -0.0020532361418706202);
  EXPECT_EQ(c.timeshift_cam_imu, 0.0);  // optional field, absent here
  EXPECT_NEAR(c.T_c_i.t.z(), -0.04565543863839287, 1e-15);
  // The camera model works: a point on the optical axis lands on the principal point.
  Vec2 uv;
  ASSERT_TRUE(c.camera.project(Vec3(0, 0, 1), &uv));
  EXPECT_NEAR(uv.x(), 254.93170605935475, 1e-9);
}

TEST(KalibrCamchain, AgreesWithEurocSensorYaml) {
  // Kalibr's T_cam_imu and EuRoC's T_BS describe the same extrinsics (T_c_i = T_BS^-1).
  TempDir dir;
  writeText(dir.file("camchain.yaml"), kKalibrRadtan);
  writeText(dir.file("sensor.yaml"), kEurocCamera);
  const CameraCalibration k = loadCamchain(dir.file("camchain.yaml"));
  const CameraCalibration e = loadEurocCameraYaml(dir.file("sensor.yaml"));
  EXPECT_LT((k.T_c_i.matrix() - e.T_c_i.matrix()).cwiseAbs().maxCoeff(), 1e-6);
}

TEST(KalibrCamchain, SelectsOtherCameraAndReportsMissingBlock) {
  TempDir dir;
  const std::string path = dir.file("camchain.yaml");
  writeText(path, kKalibrRadtan);
  // cam1 exists but is incomplete: the message names the field inside cam1.
  const std::string e1 = errorOf([&] { loadCamchain(path, "cam1"); });
  EXPECT_NE(e1.find("cam1.resolution: missing"), std::string::npos) << e1;
  const std::string e2 = errorOf([&] { loadCamchain(path, "cam7"); });
  EXPECT_NE(e2.find("cam7: missing"), std::string::npos) << e2;
  EXPECT_NE(e2.find("cam0, cam1"), std::string::npos) << e2;
}

// The camchain fields, one per entry, so that a test can drop any one of them.
std::vector<std::pair<std::string, std::string>> camchainFields() {
  return {
      {"T_cam_imu",
       "  T_cam_imu:\n  - [1.0, 0.0, 0.0, 0.1]\n  - [0.0, 1.0, 0.0, 0.2]\n  - [0.0, 0.0, 1.0, 0.3]\n"
       "  - [0.0, 0.0, 0.0, 1.0]\n"},
      {"camera_model", "  camera_model: pinhole\n"},
      {"distortion_coeffs", "  distortion_coeffs: [0.01, -0.002, 0.0003, 0.0004]\n"},
      {"distortion_model", "  distortion_model: radtan\n"},
      {"intrinsics", "  intrinsics: [400.0, 401.0, 320.0, 256.0]\n"},
      {"resolution", "  resolution: [640, 512]\n"},
      {"rostopic", "  rostopic: /thermal/image_raw\n"},
      {"timeshift_cam_imu", "  timeshift_cam_imu: -0.004\n"},
  };
}

std::string camchainWithout(const std::string& skip, const std::string& replaceKey = "",
                            const std::string& replacement = "") {
  std::string s = "cam0:\n";
  for (const auto& [key, text] : camchainFields()) {
    if (key == skip) continue;
    s += key == replaceKey ? replacement : text;
  }
  return s;
}

TEST(KalibrCamchain, EachRequiredFieldMissingIsNamed) {
  TempDir dir;
  const std::string path = dir.file("my_camchain.yaml");
  writeText(path, camchainWithout(""));
  EXPECT_NO_THROW(loadCamchain(path));
  for (const std::string field :
       {"T_cam_imu", "camera_model", "distortion_coeffs", "distortion_model", "intrinsics", "resolution"}) {
    writeText(path, camchainWithout(field));
    const std::string e = errorOf([&] { loadCamchain(path); });
    EXPECT_NE(e.find(path), std::string::npos) << e;
    EXPECT_NE(e.find("cam0." + field + ": missing"), std::string::npos) << e;
  }
  // Optional ones: defaults.
  writeText(path, camchainWithout("timeshift_cam_imu"));
  EXPECT_EQ(loadCamchain(path).timeshift_cam_imu, 0.0);
  writeText(path, camchainWithout("rostopic"));
  EXPECT_EQ(loadCamchain(path).rostopic, "");
}

TEST(KalibrCamchain, MalformedFieldsAreNamed) {
  TempDir dir;
  const std::string path = dir.file("camchain.yaml");
  struct Case {
    std::string key, replacement, expected;
  };
  const std::vector<Case> cases = {
      {"intrinsics", "  intrinsics: [400.0, 401.0, 320.0]\n", "cam0.intrinsics: expected 4 numbers, got 3"},
      {"intrinsics", "  intrinsics: [400.0, .nan, 320.0, 256.0]\n", "cam0.intrinsics[1]: expected a finite number"},
      {"intrinsics", "  intrinsics: [400.0, abc, 320.0, 256.0]\n", "cam0.intrinsics[1]: expected a number, got 'abc'"},
      {"intrinsics", "  intrinsics: 400\n", "cam0.intrinsics: expected a list of numbers"},
      {"intrinsics", "  intrinsics: [-400.0, 401.0, 320.0, 256.0]\n", "cam0.intrinsics: focal lengths"},
      {"resolution", "  resolution: [640.5, 512]\n", "cam0.resolution[0]: expected an integer"},
      {"resolution", "  resolution: [640, 0]\n", "cam0.resolution: expected [width, height] > 0"},
      {"distortion_coeffs", "  distortion_coeffs: [0.01, 0.02]\n", "cam0.distortion_coeffs: expected 4 numbers, got 2"},
      {"distortion_model", "  distortion_model: fov\n", "cam0.distortion_model: unknown distortion model 'fov'"},
      {"camera_model", "  camera_model: omni\n", "cam0.camera_model: only 'pinhole' is supported"},
      {"timeshift_cam_imu", "  timeshift_cam_imu: .inf\n", "cam0.timeshift_cam_imu: expected a finite number"},
      {"T_cam_imu", "  T_cam_imu:\n  - [1.0, 0.0, 0.0, 0.1]\n  - [0.0, 1.0, 0.0, 0.2]\n  - [0.0, 0.0, 1.0, 0.3]\n",
       "cam0.T_cam_imu: expected a 4x4 matrix as a list of 4 rows, got 3 rows"},
      {"T_cam_imu",
       "  T_cam_imu:\n  - [1.0, 0.0, 0.0, 0.1]\n  - [0.0, 1.0, 0.0, 0.2]\n  - [0.0, 0.0, 1.0]\n  - [0.0, 0.0, 0.0, 1.0]\n",
       "cam0.T_cam_imu[2]: expected a row of 4 numbers, got 3 numbers"},
      {"T_cam_imu",
       "  T_cam_imu:\n  - [1.0, 0.1, 0.0, 0.1]\n  - [0.0, 1.0, 0.0, 0.2]\n  - [0.0, 0.0, 1.0, 0.3]\n  - [0.0, 0.0, 0.0, 1.0]\n",
       "cam0.T_cam_imu: rotation part is not orthonormal"},
      {"T_cam_imu",
       "  T_cam_imu:\n  - [1.0, 0.0, 0.0, 0.1]\n  - [0.0, 1.0, 0.0, 0.2]\n  - [0.0, 0.0, -1.0, 0.3]\n  - [0.0, 0.0, 0.0, 1.0]\n",
       "cam0.T_cam_imu: rotation part has determinant <= 0"},
      {"T_cam_imu",
       "  T_cam_imu:\n  - [1.0, 0.0, 0.0, 0.1]\n  - [0.0, 1.0, 0.0, 0.2]\n  - [0.0, 0.0, 1.0, 0.3]\n  - [0.0, 0.0, 1.0, 1.0]\n",
       "cam0.T_cam_imu: last row"},
  };
  for (const auto& c : cases) {
    writeText(path, camchainWithout("", c.key, c.replacement));
    const std::string e = errorOf([&] { loadCamchain(path); });
    EXPECT_NE(e.find(c.expected), std::string::npos) << "got: " << e << "\nexpected: " << c.expected;
    EXPECT_EQ(e.rfind(path, 0), 0u) << e;  // message starts with the file
  }
}

TEST(KalibrCamchain, SlightlyNonOrthonormalRotationIsRepaired) {
  TempDir dir;
  const std::string path = dir.file("camchain.yaml");
  writeText(path, camchainWithout("", "T_cam_imu",
                                  "  T_cam_imu:\n  - [1.0, 1e-5, 0.0, 0.1]\n  - [0.0, 1.0, 0.0, 0.2]\n"
                                  "  - [0.0, 0.0, 1.00002, 0.3]\n  - [0.0, 0.0, 0.0, 1.0]\n"));
  const CameraCalibration c = loadCamchain(path);
  const Mat3 R = c.T_c_i.R();
  EXPECT_LT((R.transpose() * R - Mat3::Identity()).cwiseAbs().maxCoeff(), 1e-12);
  EXPECT_NEAR(R(0, 1), 5e-6, 1e-6);  // nearest rotation splits the shear
}

TEST(KalibrCamchain, SyntaxErrorAndMissingFileNameTheFile) {
  TempDir dir;
  const std::string path = dir.file("camchain.yaml");
  writeText(path, "cam0:\n  intrinsics: [1, 2\n  resolution: [3, 4]\n");
  const std::string e = errorOf([&] { loadCamchain(path); });
  EXPECT_EQ(e.rfind(path + ":", 0), 0u) << e;
  EXPECT_NE(e.find("YAML syntax error"), std::string::npos) << e;
  const std::string missing = dir.file("nope.yaml");
  const std::string e2 = errorOf([&] { loadCamchain(missing); });
  EXPECT_NE(e2.find(missing + ": cannot open file"), std::string::npos) << e2;
  writeText(path, "- just\n- a list\n");
  const std::string e3 = errorOf([&] { loadCamchain(path); });
  EXPECT_NE(e3.find("expected a map"), std::string::npos) << e3;
}

TEST(KalibrCamchain, WriteReadRoundTripIsExact) {
  TempDir dir;
  const std::string path = dir.file("out/camchain.yaml");
  std::filesystem::create_directories(dir.path() / "out");
  for (const Distortion d : {Distortion::RadTan, Distortion::Equidistant, Distortion::None}) {
    CameraCalibration c;
    const std::vector<double> coeffs =
        d == Distortion::None ? std::vector<double>{} : std::vector<double>{-0.1 / 3, 1e-5, -2.5e-7, 1.0 / 7};
    c.camera = CameraModel(640, 512, 401.123456789012345, 399.87654321, 319.5 + 1e-9, 255.25, d, coeffs);
    c.T_c_i = SE3(so3::expQuat(Vec3(0.3, -1.2, 2.9)), Vec3(0.1 / 3, -0.05, 1e-4 / 7));
    c.timeshift_cam_imu = -0.0123456789;
    c.rostopic = "/thermal/image \"raw\"";
    writeCamchain(path, c);
    const CameraCalibration r = loadCamchain(path);
    EXPECT_EQ(r.camera.width(), 640);
    EXPECT_EQ(r.camera.height(), 512);
    EXPECT_EQ(r.camera.fx(), c.camera.fx());
    EXPECT_EQ(r.camera.fy(), c.camera.fy());
    EXPECT_EQ(r.camera.cx(), c.camera.cx());
    EXPECT_EQ(r.camera.cy(), c.camera.cy());
    EXPECT_EQ(r.camera.distortion(), d);
    for (int i = 0; i < 4; ++i) EXPECT_EQ(r.camera.coeffs()[i], c.camera.coeffs()[i]);
    EXPECT_EQ(r.timeshift_cam_imu, c.timeshift_cam_imu);
    EXPECT_EQ(r.rostopic, c.rostopic);
    EXPECT_LT((r.T_c_i.matrix() - c.T_c_i.matrix()).cwiseAbs().maxCoeff(), 1e-12);
  }
}

TEST(KalibrImu, ParsesNestedAndTopLevel) {
  TempDir dir;
  const std::string nested = dir.file("imu-camchain.yaml");
  writeText(nested, R"(imu0:
  T_i_b:
  - [1.0, 0.0, 0.0, 0.0]
  - [0.0, 1.0, 0.0, 0.0]
  - [0.0, 0.0, 1.0, 0.0]
  - [0.0, 0.0, 0.0, 1.0]
  accelerometer_noise_density: 0.0028
  accelerometer_random_walk: 0.00086
  gyroscope_noise_density: 0.00016
  gyroscope_random_walk: 2.2e-05
  model: calibrated
  rostopic: /imu0
  time_offset: 0.0
  update_rate: 200.0
)");
  const ImuCalibration a = loadImuYaml(nested);
  EXPECT_DOUBLE_EQ(a.accelerometer_noise_density, 0.0028);
  EXPECT_DOUBLE_EQ(a.accelerometer_random_walk, 0.00086);
  EXPECT_DOUBLE_EQ(a.gyroscope_noise_density, 0.00016);
  EXPECT_DOUBLE_EQ(a.gyroscope_random_walk, 2.2e-05);
  EXPECT_DOUBLE_EQ(a.update_rate, 200.0);
  EXPECT_EQ(a.rostopic, "/imu0");

  const std::string flat = dir.file("imu.yaml");
  writeText(flat, R"(#Accelerometers
accelerometer_noise_density: 1.86e-03   #Noise density (continuous-time)
accelerometer_random_walk:   4.33e-04   #Bias random walk
#Gyroscopes
gyroscope_noise_density:     1.87e-04   #Noise density (continuous-time)
gyroscope_random_walk:       2.66e-05   #Bias random walk
rostopic:                    /imu0      #the IMU ROS topic
update_rate:                 400.0      #Hz (for discretization of the values above)
)");
  const ImuCalibration b = loadImuYaml(flat);
  EXPECT_DOUBLE_EQ(b.accelerometer_noise_density, 1.86e-03);
  EXPECT_DOUBLE_EQ(b.gyroscope_random_walk, 2.66e-05);
  EXPECT_DOUBLE_EQ(b.update_rate, 400.0);
}

TEST(KalibrImu, MissingAndMalformedFieldsAreNamed) {
  TempDir dir;
  const std::string path = dir.file("imu.yaml");
  const std::vector<std::pair<std::string, std::string>> fields = {
      {"accelerometer_noise_density", "0.002"}, {"accelerometer_random_walk", "0.003"},
      {"gyroscope_noise_density", "0.00017"},   {"gyroscope_random_walk", "2e-5"},
      {"update_rate", "200"}};
  auto text = [&](const std::string& skip, const std::string& bad = "") {
    std::string s = "imu0:\n  rostopic: /imu0\n";
    for (const auto& [k, v] : fields)
      if (k != skip) s += "  " + k + ": " + (k == bad ? std::string("-1.0") : v) + "\n";
    return s;
  };
  for (const auto& [field, value] : fields) {
    writeText(path, text(field));
    const std::string e = errorOf([&] { loadImuYaml(path); });
    EXPECT_NE(e.find(path + ": imu0." + field + ": missing"), std::string::npos) << e;
    writeText(path, text("", field));
    const std::string e2 = errorOf([&] { loadImuYaml(path); });
    EXPECT_NE(e2.find("imu0." + field + ": must be > 0"), std::string::npos) << e2;
  }
  writeText(path, "something_else: 1\n");
  const std::string e3 = errorOf([&] { loadImuYaml(path); });
  EXPECT_NE(e3.find("imu0: missing"), std::string::npos) << e3;
}

TEST(KalibrImu, WriteReadRoundTripIsExact) {
  TempDir dir;
  const std::string path = dir.file("imu.yaml");
  ImuCalibration c;
  c.accelerometer_noise_density = 1.0 / 3 * 1e-2;
  c.accelerometer_random_walk = 4.33e-04;
  c.gyroscope_noise_density = 1.6968e-04;
  c.gyroscope_random_walk = 1e-5;
  c.update_rate = 199.99999999999997;
  c.rostopic = "/imu0";
  writeImuYaml(path, c);
  const ImuCalibration r = loadImuYaml(path);
  EXPECT_EQ(r.accelerometer_noise_density, c.accelerometer_noise_density);
  EXPECT_EQ(r.accelerometer_random_walk, c.accelerometer_random_walk);
  EXPECT_EQ(r.gyroscope_noise_density, c.gyroscope_noise_density);
  EXPECT_EQ(r.gyroscope_random_walk, c.gyroscope_random_walk);
  EXPECT_EQ(r.update_rate, c.update_rate);
  EXPECT_EQ(r.rostopic, c.rostopic);
}

TEST(EurocSensorYaml, ParsesCameraWithOpenCvDirective) {
  TempDir dir;
  const std::string path = dir.file("cam0/sensor.yaml");
  writeText(path, kEurocCamera);
  const CameraCalibration c = loadEurocCameraYaml(path);
  EXPECT_EQ(c.camera.width(), 752);
  EXPECT_EQ(c.camera.height(), 480);
  EXPECT_DOUBLE_EQ(c.camera.fx(), 458.654);
  EXPECT_DOUBLE_EQ(c.camera.cy(), 248.375);
  EXPECT_EQ(c.camera.distortion(), Distortion::RadTan);
  EXPECT_DOUBLE_EQ(c.camera.coeffs()[1], 0.07395907);
  EXPECT_DOUBLE_EQ(c.rate_hz, 20.0);
  // T_BS is T_i_c: the camera origin in the IMU frame is its translation column.
  const SE3 T_i_c = c.T_c_i.inverse();
  EXPECT_NEAR(T_i_c.t.x(), -0.0216401454975, 1e-12);
  EXPECT_NEAR(T_i_c.t.y(), -0.064676986768, 1e-12);
  EXPECT_NEAR(T_i_c.t.z(), 0.00981073058949, 1e-12);
  EXPECT_NEAR(T_i_c.R()(0, 1), -0.999880929698, 1e-6);
}

TEST(EurocSensorYaml, ParsesImu) {
  TempDir dir;
  const std::string path = dir.file("imu0/sensor.yaml");
  writeText(path, kEurocImu);
  const ImuCalibration c = loadEurocImuYaml(path);
  EXPECT_DOUBLE_EQ(c.gyroscope_noise_density, 1.6968e-04);
  EXPECT_DOUBLE_EQ(c.gyroscope_random_walk, 1.9393e-05);
  EXPECT_DOUBLE_EQ(c.accelerometer_noise_density, 2.0e-3);
  EXPECT_DOUBLE_EQ(c.accelerometer_random_walk, 3.0e-3);
  EXPECT_DOUBLE_EQ(c.update_rate, 200.0);
}

TEST(EurocSensorYaml, ErrorsNameFileLineAndField) {
  TempDir dir;
  const std::string path = dir.file("sensor.yaml");
  std::string text = kEurocCamera;
  // 15 numbers instead of 16 in T_BS.data
  text.replace(text.find("0.0, 0.0, 0.0, 1.0]"), 19, "0.0, 0.0, 1.0]");
  writeText(path, text);
  std::string e = errorOf([&] { loadEurocCameraYaml(path); });
  EXPECT_NE(e.find(path + ":10: T_BS.data: expected 16 numbers, got 15"), std::string::npos) << e;

  writeText(path, std::string(kEurocCamera).replace(std::string(kEurocCamera).find("rows: 4"), 7, "rows: 3"));
  e = errorOf([&] { loadEurocCameraYaml(path); });
  EXPECT_NE(e.find("T_BS.rows: expected 4, got 3"), std::string::npos) << e;

  writeText(path, kEurocImu);  // an IMU file where a camera file is expected
  e = errorOf([&] { loadEurocCameraYaml(path); });
  EXPECT_NE(e.find("sensor_type: expected 'camera', got 'imu'"), std::string::npos) << e;

  std::string noT = kEurocCamera;
  noT.replace(noT.find("T_BS:"), 5, "T_XX:");
  writeText(path, noT);
  e = errorOf([&] { loadEurocCameraYaml(path); });
  EXPECT_NE(e.find(path + ": T_BS: missing"), std::string::npos) << e;
}

TEST(YamlUtil, FormatDoubleIsShortExactAndYaml11Float) {
  // PyYAML's (YAML 1.1) float pattern, which Kalibr's reader uses: a '.' is required and the
  // exponent needs a sign.
  const std::regex yaml11Float(R"(^[-+]?([0-9][0-9_]*)?\.[0-9_]*([eE][-+][0-9]+)?$)");
  const std::vector<std::pair<double, std::string>> known = {
      {0.1, "0.1"}, {2.0, "2.0"}, {1e-5, "1.0e-05"}, {-0.0, "-0.0"}, {458.654, "458.654"}, {1.5e20, "1.5e+20"},
      {200.0, "200.0"}, {1e-4, "0.0001"}, {2.0e-3, "0.002"}, {1234567.0, "1234567.0"}, {-1.76187114e-05, "-1.76187114e-05"}};
  for (const auto& [v, s] : known) EXPECT_EQ(yaml::formatDouble(v), s);
  const double values[] = {1.0 / 3, -2.0 / 7, 1.76187114e-05, 6.02214076e23, 123456789.0, 5e-324,
                           std::numeric_limits<double>::max(), 0.1 + 0.2};
  for (const double v : values) {
    const std::string s = yaml::formatDouble(v);
    EXPECT_EQ(std::strtod(s.c_str(), nullptr), v) << s;
    EXPECT_TRUE(std::regex_match(s, yaml11Float)) << s;
    EXPECT_LE(s.size(), 25u) << s;
  }
  EXPECT_THROW(yaml::formatDouble(std::nan("")), std::invalid_argument);
}

TEST(YamlUtil, OpenCvDirectoryLineIsIgnoredAndLinesStayRight) {
  const YAML::Node n = yaml::loadString("%YAML:1.0\na: 1\nb: [1, x]\n", "mem.yaml");
  const yaml::Section s(n, "mem.yaml");
  EXPECT_EQ(s.integer("a"), 1);
  const std::string e = errorOf([&] { s.numbers("b"); });
  EXPECT_EQ(e, "mem.yaml:3: b[1]: expected a number, got 'x'");
}

}  // namespace
}  // namespace tptio
