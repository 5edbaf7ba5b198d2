// Odometry end to end on short simulated sequences. The simulator lives in another module, so
// the sequences are written by the tptio binary (`tptio simulate`); without it the tests skip.
#include <gtest/gtest.h>

#include <algorithm>
#include <cstdlib>
#include <filesystem>
#include <fstream>

#include "tptio/core/error.h"
#include "tptio/odometry/config.h"
#include "tptio/odometry/run.h"
#include "tptio/results/report.h"

using namespace tptio;
using namespace tptio::odometry;
namespace fs = std::filesystem;

namespace {
fs::path tempDir(const std::string& name) {
  const fs::path p = fs::temp_directory_path() / ("tptio_test_odometry_" + name);
  fs::remove_all(p);
  fs::create_directories(p);
  return p;
}
// Simulates a scenario at 320x256; returns false when the binary is missing or fails.
bool simulate(const std::string& scenario, double duration, const fs::path& out, const std::string& extra = "") {
  if (!fs::exists(TPTIO_BINARY)) return false;
  const std::string cmd = std::string(TPTIO_BINARY) + " -q simulate --scenario " + scenario + " --duration " +
                          std::to_string(duration) + " --resolution 320x256 --out " + out.string() + " " + extra +
                          " > /dev/null 2>&1";
  return std::system(cmd.c_str()) == 0;
}
RunReport runOn(const fs::path& data, const fs::path& out, const OdometryConfig& cfg = {}) {
  RunRequest req;
  req.dataset = data.string();
  req.out = out.string();
  req.config = cfg;
  return runDataset(req);
}
}  // namespace

TEST(OdometryConfig, DefaultsRoundTripAndErrorsNameTheField) {
  OdometryConfig c;
  c.estimator.window_size = 7;
  c.frontend_name = "opencv-lk";
  c.pipeline.realtime = true;
  const OdometryConfig back = parseOdometryConfig(toYaml(c), "x.yaml");
  EXPECT_EQ(back.estimator.window_size, 7);
  EXPECT_EQ(back.frontend_name, "opencv-lk");
  EXPECT_TRUE(back.pipeline.realtime);
  EXPECT_DOUBLE_EQ(back.estimator.pixel_sigma, c.estimator.pixel_sigma);
  try {
    parseOdometryConfig("estimator:\n  window_size: ten\n", "bad.yaml");
    FAIL();
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find("bad.yaml:2: estimator.window_size"), std::string::npos) << e.what();
  }
  EXPECT_THROW(parseOdometryConfig("estimator:\n  no_such_field: 1\n", "bad.yaml"), InputError);
  EXPECT_THROW(parseOdometryConfig("nonsense:\n  a: 1\n", "bad.yaml"), InputError);
  EXPECT_THROW(loadOdometryConfig("/nonexistent/tptio.yaml"), InputError);
}

TEST(Odometry, DemoSequenceReachesAccuracy) {
  const fs::path dir = tempDir("demo");
  if (!simulate("demo", 12.0, dir / "data")) GTEST_SKIP() << "tptio binary not available to simulate";
  const RunReport rep = runOn(dir / "data", dir / "run");
  ASSERT_TRUE(rep.eval.has_value()) << rep.eval_error;
  EXPECT_EQ(rep.stats.resets, 0);
  EXPECT_GT(rep.stats.valid, rep.stats.frames * 2 / 3);
  EXPECT_LT(rep.eval->ate_percent_of_length, 5.0) << "ATE " << rep.eval->ate_trans_m.rmse << " m over "
                                                  << rep.eval->path_length_m << " m";
  EXPECT_TRUE(fs::exists(dir / "run" / "trajectory_tum.txt"));
  EXPECT_TRUE(fs::exists(dir / "run" / "timing.csv"));
  EXPECT_TRUE(fs::exists(dir / "run" / "run.log"));
  // timing.csv carries the frontend's own stages; they are parts of the frontend's time.
  const results::TimingTable timing = results::readTimingCsv((dir / "run" / "timing.csv").string());
  std::vector<const std::vector<double>*> columns;  // frontend, then its six stages
  for (const char* name : {"frontend", "fe_frozen_check", "fe_pyramid", "fe_prediction", "fe_tracking",
                           "fe_rejection", "fe_detection"}) {
    const auto it = std::find(timing.stages.begin(), timing.stages.end(), name);
    ASSERT_NE(it, timing.stages.end()) << "timing.csv has no column " << name << "_ms";
    columns.push_back(&timing.ms[static_cast<std::size_t>(it - timing.stages.begin())]);
  }
  const std::vector<double>& frontend = *columns.front();
  const std::vector<double>& detection = *columns.back();
  double detection_total = 0;
  for (std::size_t i = 0; i < frontend.size(); ++i) {
    double parts = 0;
    for (std::size_t k = 1; k < columns.size(); ++k) parts += (*columns[k])[i];
    EXPECT_LE(parts, frontend[i] + 0.01) << "row " << i;
    detection_total += detection[i];
  }
  EXPECT_GT(detection_total, 0.0);
  EXPECT_GT(rep.mean_frontend_stages.detection, 0.0);
  EXPECT_LE(rep.mean_frontend_stages.total(), rep.mean_frontend_ms + 0.01);

  // Overlapped replay (tracking of frame k+1 beside the solve of frame k): the same trajectory in
  // every run, and about as accurate as the sequential replay (the tracker's gyro bias is one
  // frame older).
  OdometryConfig ov;
  ov.pipeline.replay_overlap = true;
  const RunReport a = runOn(dir / "data", dir / "ov_a", ov);
  const RunReport b = runOn(dir / "data", dir / "ov_b", ov);
  ASSERT_TRUE(a.eval.has_value() && b.eval.has_value());
  const auto slurp = [](const fs::path& p) {
    std::ifstream f(p);
    return std::string(std::istreambuf_iterator<char>(f), std::istreambuf_iterator<char>());
  };
  const std::string ta = slurp(dir / "ov_a" / "trajectory_tum.txt");
  EXPECT_GT(ta.size(), 1000u);
  EXPECT_EQ(ta, slurp(dir / "ov_b" / "trajectory_tum.txt"));
  EXPECT_EQ(a.stats.frames, rep.stats.frames);
  EXPECT_EQ(a.stats.resets, 0);
  EXPECT_LT(a.eval->ate_trans_m.rmse, 1.5 * rep.eval->ate_trans_m.rmse + 0.01);
}

TEST(Odometry, MovingStartInitializesDynamically) {
  const fs::path dir = tempDir("moving");
  if (!simulate("demo_moving_start", 10.0, dir / "data")) GTEST_SKIP() << "tptio binary not available to simulate";
  const RunReport rep = runOn(dir / "data", dir / "run");
  ASSERT_TRUE(rep.eval.has_value()) << rep.eval_error;
  EXPECT_GE(rep.stats.initializations, 1);
  EXPECT_EQ(rep.stats.resets, 0);
  EXPECT_GT(rep.stats.valid, rep.stats.frames / 2);
  EXPECT_LT(rep.eval->ate_percent_of_length, 10.0) << "ATE " << rep.eval->ate_trans_m.rmse << " m";
}

TEST(Odometry, NucFreezesBreakNeitherTrackingNorEstimation) {
  const fs::path dir = tempDir("nuc");
  if (!simulate("nuc_storm", 10.0, dir / "data")) GTEST_SKIP() << "tptio binary not available to simulate";
  const RunReport rep = runOn(dir / "data", dir / "run");
  ASSERT_TRUE(rep.eval.has_value()) << rep.eval_error;
  EXPECT_GT(rep.stats.frozen, 0);  // the sequence has NUC freezes
  EXPECT_EQ(rep.stats.resets, 0);
  // Every frame after initialization has a pose, frozen ones included (IMU propagation).
  EXPECT_GT(rep.stats.valid, rep.stats.frames * 2 / 3);
  EXPECT_LT(rep.eval->ate_percent_of_length, 10.0) << "ATE " << rep.eval->ate_trans_m.rmse << " m";
}
