// The odometry keeps going through injected faults (issue 8): a short simulated sequence with a
// visual blackout, an IMU dropout or a camera-IMU time offset (RunRequest::inject, as
// `tptio run --inject`) finishes with a trajectory that continues after them, and its error stays
// bounded against the nominal run.
// The simulator lives in another module, so the data is written by the tptio binary; without it
// the test skips.
#include <gtest/gtest.h>

#include <cmath>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <string>

#include "tptio/odometry/run.h"
#include "tptio/results/trajectory_io.h"

using namespace tptio;
using namespace tptio::odometry;
namespace fs = std::filesystem;

namespace {
fs::path tempDir(const std::string& name) {
  const fs::path p = fs::temp_directory_path() / ("tptio_test_faults_" + name);
  fs::remove_all(p);
  fs::create_directories(p);
  return p;
}
bool simulateSmall(const std::string& scenario, double duration, const fs::path& out) {
  if (!fs::exists(TPTIO_BINARY)) return false;
  const std::string cmd = std::string(TPTIO_BINARY) + " -q simulate --scenario " + scenario + " --duration " +
                          std::to_string(duration) + " --resolution 320x256 --out " + out.string() + " > /dev/null 2>&1";
  return std::system(cmd.c_str()) == 0;
}
/// td_ms of the last row of OUT/states.csv (NaN when there is none).
double lastTimeOffsetMs(const std::string& run_dir) {
  std::ifstream in(fs::path(run_dir) / "states.csv");
  std::string line, last;
  while (std::getline(in, line))
    if (!line.empty() && line[0] != '#' && line[0] != 't') last = line;
  if (last.empty()) return std::nan("");
  return std::stod(last.substr(last.rfind(',') + 1));
}
}  // namespace

TEST(OdometryFaults, InjectedFaultsKeepTheErrorBounded) {
  const fs::path dir = tempDir("blackout_imu");
  if (!simulateSmall("demo", 10.0, dir / "data")) GTEST_SKIP() << "tptio binary not available to simulate";
  RunRequest req;
  req.dataset = (dir / "data").string();
  req.out = (dir / "nominal").string();
  const RunReport nominal = runDataset(req);
  ASSERT_TRUE(nominal.eval.has_value()) << nominal.eval_error;
  const double ate_nominal = nominal.eval->ate_trans_m.rmse;

  // A 1.5 s blackout while walking: IMU-only through it, then visual updates resume; the issue's
  // target (ATE within 2x nominal) holds.
  req.out = (dir / "blackout").string();
  req.inject = "blackout=4.0:1.5";
  const RunReport blackout = runDataset(req);
  ASSERT_TRUE(blackout.eval.has_value()) << blackout.eval_error;
  EXPECT_EQ(blackout.stats.frames, nominal.stats.frames);  // uniform frames, not removed
  EXPECT_EQ(blackout.stats.resets, 0);
  EXPECT_LT(blackout.eval->ate_trans_m.rmse, 2.0 * ate_nominal + 0.01) << "nominal " << ate_nominal << " m";

  // Blackout + a 0.3 s IMU dropout: the run finishes and the trajectory goes on after both, with
  // bounded error.
  req.out = (dir / "blackout_imu").string();
  req.inject = "blackout=4.0:1.5,imu_dropout=7.0:0.3";
  const RunReport faulty = runDataset(req);
  ASSERT_TRUE(faulty.eval.has_value()) << faulty.eval_error;
  EXPECT_EQ(faulty.stats.frames, nominal.stats.frames);
  const Trajectory traj = results::readTrajectory(faulty.trajectory_path);
  ASSERT_FALSE(traj.empty());
  const Timestamp t0 = 1600000000000000000LL;
  EXPECT_GT(toSeconds(traj.back().t - t0), 9.5);
  long after_dropout = 0;
  for (const auto& p : traj) after_dropout += toSeconds(p.t - t0) > 7.3;
  EXPECT_GT(after_dropout, 60);  // 2.7 s at 30 Hz = 81 frames
  EXPECT_LT(faulty.eval->ate_percent_of_length, 5.0) << "ATE " << faulty.eval->ate_trans_m.rmse << " m, nominal "
                                                     << ate_nominal << " m";

  // A camera stamped 20 ms late (on top of the simulated bolometer's lag): the online offset
  // estimate moves by about -20 ms and, with the states placed at the corrected times, the ATE
  // stays within the 2x of nominal.
  req.out = (dir / "offset").string();
  req.inject = "offset_ms=20";
  const RunReport offset = runDataset(req);
  ASSERT_TRUE(offset.eval.has_value()) << offset.eval_error;
  EXPECT_EQ(offset.stats.resets, 0);
  const double td_nominal = lastTimeOffsetMs((dir / "nominal").string());
  const double td_offset = lastTimeOffsetMs(req.out);
  EXPECT_NEAR(td_offset - td_nominal, -20.0, 3.0) << "nominal " << td_nominal << " ms, offset " << td_offset << " ms";
  EXPECT_LT(offset.eval->ate_trans_m.rmse, 2.0 * ate_nominal + 0.005) << "nominal " << ate_nominal << " m";
}
