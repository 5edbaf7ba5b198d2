// Dataset and scenario tests: every scenario is valid (any seed, 5 s, camera clear of surfaces
// and always seeing one), the writer produces the EuRoC/Kalibr files, the same seed gives the same
// bytes and a different seed different noise.
#include <gtest/gtest.h>

#include <unistd.h>

#include <filesystem>
#include <map>
#include <set>
#include <fstream>
#include <sstream>

#include <opencv2/imgcodecs.hpp>

#include "tptio/core/error.h"
#include "tptio/data/calibration.h"
#include "tptio/sim/simulator.h"

using namespace tptio;
using namespace tptio::sim;
namespace fs = std::filesystem;

namespace {

std::string slurp(const fs::path& p) {
  std::ifstream in(p, std::ios::binary);
  std::stringstream ss;
  ss << in.rdbuf();
  return ss.str();
}

/// All regular files under dir, relative path -> bytes.
std::map<std::string, std::string> readTree(const fs::path& dir) {
  std::map<std::string, std::string> out;
  for (const auto& e : fs::recursive_directory_iterator(dir))
    if (e.is_regular_file()) out[fs::relative(e.path(), dir).string()] = slurp(e.path());
  return out;
}

fs::path tempDir(const std::string& name) {
  const fs::path p = fs::temp_directory_path() / ("tptio_test_sim_" + name + "_" + std::to_string(::getpid()));
  fs::remove_all(p);
  return p;
}

SimConfig small(const std::string& scenario, std::uint64_t seed, double duration) {
  SimConfig c = scenarioConfig(scenario);
  c.seed = seed;
  c.duration_s = duration;
  c.camera.width = 64;
  c.camera.height = 48;
  return c;
}

}  // namespace

TEST(Scenarios, SuiteHasTheRequiredNames) {
  std::set<std::string> names;
  for (const auto& s : listScenarios()) names.insert(s.name);
  for (const char* n : {"lab_loop", "corridor_smoke_light", "corridor_smoke_heavy", "mine_tunnel", "low_contrast_hall",
                        "nuc_storm", "fpn_heavy", "fast_rotation", "demo"})
    EXPECT_TRUE(names.count(n)) << n;
  EXPECT_LE(scenarioConfig("demo").duration_s, 30.0);
  EXPECT_THROW(scenarioConfig("no_such_scenario"), InputError);
}

TEST(Scenarios, CameraStaysClearOfSurfacesAndAlwaysSeesTheScene) {
  for (const auto& info : listScenarios()) {
    SimConfig cfg = scenarioConfig(info.name);
    cfg.camera.width = 40;
    cfg.camera.height = 32;
    cfg.duration_s = std::max(cfg.duration_s, 130.0);  // also past the default length (loops)
    Simulator sim(cfg);
    float closest = 1e9f;
    double t_closest = 0;
    for (double t = 0; t <= cfg.duration_s; t += 0.05) {
      const SE3 T_w_c = sim.cameraPose(cfg.epoch_ns + fromSeconds(t));
      const float d = sim.scene().distance(T_w_c.t.cast<float>());
      if (d < closest) {
        closest = d;
        t_closest = t;
      }
      // The IMU is within the rig too.
      EXPECT_GT(sim.scene().distance(sim.motion(cfg.epoch_ns + fromSeconds(t)).T_w_b.t.cast<float>()), 0.25f)
          << info.name << " t=" << t;
    }
    EXPECT_GE(closest, 0.3f) << info.name << " at t=" << t_closest;
    for (double t = 0; t <= cfg.duration_s; t += 2.0) {
      const cv::Mat d = sim.renderDepth(sim.cameraPose(cfg.epoch_ns + fromSeconds(t)));
      double lo, hi;
      cv::minMaxLoc(d, &lo, &hi);
      EXPECT_GT(lo, 0.05) << info.name << " t=" << t << ": a pixel sees no surface (or one too close)";
    }
  }
}

TEST(Scenarios, EveryScenarioRunsForShortDurationsAndAnySeed) {
  for (const auto& info : listScenarios())
    for (std::uint64_t seed : {1ULL, 12345ULL}) {
      SimConfig cfg = small(info.name, seed, 5.0);
      Simulator sim(cfg);
      EXPECT_EQ(sim.frameCount(), 151) << info.name;
      EXPECT_EQ(sim.imu().samples.size(), 1001u) << info.name;
      const SimFrame f = sim.frame(sim.frameCount() - 1);
      double lo, hi;
      cv::minMaxLoc(f.image, &lo, &hi);
      EXPECT_GT(lo, 1000) << info.name;  // sensible raw counts, not clipped
      EXPECT_LT(hi, 16383) << info.name;
    }
}

TEST(Scenarios, MovingStartMovesAndStaticStartIsStill) {
  Simulator moving(small("demo_moving_start", 1, 5.0));
  EXPECT_GT(moving.motion(moving.config().epoch_ns).v_w.norm(), 0.3);
  Simulator still(small("demo", 1, 5.0));
  EXPECT_LT(still.motion(still.config().epoch_ns + fromSeconds(1.0)).v_w.norm(), 1e-9);
}

TEST(Dataset, WritesEurocLayoutAndKalibrFiles) {
  const fs::path dir = tempDir("layout");
  SimConfig cfg = small("demo", 3, 1.0);
  cfg.depth = true;
  cfg.cam1 = true;
  cfg.camera.timeshift_cam_imu = 0.004;
  Simulator sim(cfg);
  const int n = writeDataset(sim, dir.string());
  EXPECT_EQ(n, sim.frameCount());
  for (const char* f : {"mav0/cam0/data.csv", "mav0/cam0/frames.csv", "mav0/imu0/data.csv",
                        "mav0/state_groundtruth_estimate0/data.csv", "mav0/depth0/data.csv", "mav0/cam1/data.csv",
                        "camchain.yaml", "imu.yaml", "scenario.yaml"})
    EXPECT_TRUE(fs::exists(dir / f)) << f;
  // The calibration read back is exactly the simulated camera.
  const CameraCalibration c = loadCamchain((dir / "camchain.yaml").string());
  EXPECT_EQ(c.camera.width(), 64);
  EXPECT_NEAR(c.camera.fx(), sim.camera().fx(), 1e-9);
  EXPECT_NEAR(c.camera.coeffs()[0], sim.camera().coeffs()[0], 1e-12);
  EXPECT_LT((c.T_c_i.matrix() - cfg.camera.T_c_i.matrix()).norm(), 1e-9);
  EXPECT_NEAR(c.timeshift_cam_imu, 0.004, 1e-12);
  const ImuCalibration ic = loadImuYaml((dir / "imu.yaml").string());
  EXPECT_NEAR(ic.gyroscope_noise_density, cfg.imu.gyro_noise_density, 1e-15);
  EXPECT_NEAR(ic.accelerometer_random_walk, cfg.imu.accel_random_walk, 1e-15);
  // Images: 16-bit, named by timestamp; depth in mm.
  std::ifstream csv(dir / "mav0/cam0/data.csv");
  std::string line;
  std::getline(csv, line);
  std::getline(csv, line);
  const std::string name = line.substr(line.find(',') + 1);
  EXPECT_EQ(std::stoll(line.substr(0, line.find(','))), sim.frameTime(0));
  const cv::Mat im = cv::imread((dir / "mav0/cam0/data" / name).string(), cv::IMREAD_UNCHANGED);
  EXPECT_EQ(im.type(), CV_16UC1);
  const cv::Mat dm = cv::imread((dir / "mav0/depth0/data" / name).string(), cv::IMREAD_UNCHANGED);
  ASSERT_EQ(dm.type(), CV_16UC1);
  const SimFrame f0 = sim.frame(0);
  EXPECT_NEAR(dm.at<std::uint16_t>(24, 32) * 1e-3, f0.depth.at<float>(24, 32), 1e-3);
  EXPECT_EQ(cv::norm(im, f0.image, cv::NORM_INF), 0.0);
  // Camera timestamps are camera time; image k shows the scene at IMU time t_cam + timeshift.
  const SE3 expect = sim.motion(sim.frameTime(0) + fromSeconds(0.004)).T_w_b * cfg.camera.T_c_i.inverse();
  EXPECT_LT((f0.T_w_c.t - expect.t).norm(), 1e-12);
  fs::remove_all(dir);
}

TEST(Dataset, SameSeedSameBytesDifferentSeedDifferentNoise) {
  const fs::path a = tempDir("a"), b = tempDir("b"), c = tempDir("c");
  SimConfig cfg = small("nuc_storm", 42, 1.0);
  cfg.depth = true;
  {
    Simulator s(cfg);
    writeDataset(s, a.string());
  }
  {
    SimConfig c2 = cfg;
    c2.threads = 1;  // thread count must not matter either
    Simulator s(c2);
    writeDataset(s, b.string());
  }
  {
    SimConfig c3 = cfg;
    c3.seed = 43;
    Simulator s(c3);
    writeDataset(s, c.string());
  }
  const auto ta = readTree(a), tb = readTree(b), tc = readTree(c);
  ASSERT_EQ(ta.size(), tb.size());
  for (const auto& [k, v] : ta) {
    ASSERT_TRUE(tb.count(k)) << k;
    EXPECT_TRUE(v == tb.at(k)) << k << " differs between two runs with the same seed";
  }
  // Different seed: same file names and depth (geometry), different images and IMU noise.
  int differ = 0, images = 0;
  for (const auto& [k, v] : ta)
    if (k.rfind("mav0/cam0/data/", 0) == 0) {
      ++images;
      differ += tc.count(k) && tc.at(k) != v;
    }
  EXPECT_EQ(differ, images);
  EXPECT_NE(ta.at("mav0/imu0/data.csv"), tc.at("mav0/imu0/data.csv"));
  for (const auto& [k, v] : ta)
    if (k.rfind("mav0/depth0/data/", 0) == 0) {
      EXPECT_TRUE(tc.count(k) && tc.at(k) == v) << k;
    }
  for (const auto& p : {a, b, c}) fs::remove_all(p);
}

TEST(Dataset, GroundTruthCorrespondences) {
  Simulator sim(small("demo", 1, 8.0));
  const SE3 Ta = sim.cameraPose(sim.frameTime(120)), Tb = sim.cameraPose(sim.frameTime(126));
  int found = 0;
  for (int y = 6; y < 48; y += 9)
    for (int x = 6; x < 64; x += 9) {
      const auto uvb = sim.correspondence(Ta, Vec2(x, y), Tb);
      if (!uvb) continue;
      ++found;
      // Consistency: the point seen at uv_b from b is the point seen at uv_a from a.
      const auto pa = sim.pointAt(Ta, Vec2(x, y));
      const auto pb = sim.pointAt(Tb, *uvb);
      ASSERT_TRUE(pa && pb);
      EXPECT_LT((*pa - *pb).norm(), 0.01 * (*pa - Tb.t).norm() + 1e-3);
    }
  EXPECT_GT(found, 20);
}

TEST(Dataset, BadInputIsAnInputError) {
  SimConfig cfg = small("demo", 1, 2.0);
  cfg.trajectory_file = "/nonexistent/trajectory.txt";
  EXPECT_THROW(Simulator{cfg}, InputError);
  cfg = small("demo", 1, 2.0);
  cfg.textures_dir = "/nonexistent/textures";
  EXPECT_THROW(Simulator{cfg}, InputError);
  cfg = small("demo", 1, 2.0);
  cfg.camera.width = 4;
  EXPECT_THROW(Simulator{cfg}, InputError);
}

TEST(Dataset, RealThermalTexturesFromSharedData) {
  const fs::path dir = fs::path(TPTIO_SOURCE_DIR) / ".." / "shared" / "data" / "flir_adas_16bit";
  if (!fs::is_directory(dir)) GTEST_SKIP() << "no ../shared/data/flir_adas_16bit";
  SimConfig cfg = small("demo", 1, 1.0);
  cfg.textures_dir = dir.string();
  Simulator with(cfg);
  ASSERT_FALSE(with.scene().textures.empty());
  // Normalized: median ~0, robust std ~1.
  std::vector<float> v = with.scene().textures[0].levels[0];
  std::nth_element(v.begin(), v.begin() + v.size() / 2, v.end());
  EXPECT_NEAR(v[v.size() / 2], 0.0f, 1e-3f);
  Simulator without(small("demo", 1, 1.0));
  EXPECT_GT(cv::norm(with.frame(10).image, without.frame(10).image, cv::NORM_INF), 0.0);
}

TEST(Dataset, BadImuCsvNamesTheLine) {
  const fs::path p = fs::temp_directory_path() / ("tptio_test_sim_bad_imu_" + std::to_string(::getpid()) + ".csv");
  {
    std::ofstream o(p);
    o << "#timestamp,wx,wy,wz,ax,ay,az\n1000,0,0,0,0,0,9.81\n2000,0,0,0,0,nan,9.81\n";
  }
  try {
    readImuCsv(p.string());
    FAIL() << "expected InputError";
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find(":3:"), std::string::npos) << e.what();
  }
  fs::remove(p);
}
