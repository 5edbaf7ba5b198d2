// Trajectory file I/O: exact timestamps, TUM round trip, streaming writer, EuRoC csv, format
// detection and bad-input reporting.
#include <gtest/gtest.h>

#include <cstdio>
#include <filesystem>
#include <fstream>
#include <random>
#include <string>
#include <csignal>
#include <sys/wait.h>
#include <unistd.h>

#include "tptio/core/error.h"
#include "tptio/results/trajectory_io.h"

using namespace tptio;
using namespace tptio::results;
namespace fs = std::filesystem;

namespace {

fs::path tmpDir() { return fs::temp_directory_path() / ("tptio_test_results_" + std::to_string(::getpid())); }

/// Removes this process's scratch folder when the test program ends.
class ScratchCleanup : public ::testing::Environment {
 public:
  void TearDown() override {
    std::error_code ec;
    fs::remove_all(tmpDir(), ec);
  }
};
[[maybe_unused]] ::testing::Environment* const kScratchCleanup = ::testing::AddGlobalTestEnvironment(new ScratchCleanup);

std::string tmpPath(const std::string& name) {
  fs::create_directories(tmpDir());
  return (tmpDir() / name).string();
}

std::string writeFile(const std::string& name, const std::string& content) {
  const std::string p = tmpPath(name);
  std::ofstream(p, std::ios::binary) << content;
  return p;
}

/// Runs f, expects InputError, returns its message.
template <typename F>
std::string inputErrorOf(F f) {
  try {
    f();
  } catch (const InputError& e) {
    return e.what();
  }
  ADD_FAILURE() << "expected InputError";
  return "";
}

Trajectory randomTrajectory(int n, unsigned seed, Timestamp t0) {
  std::mt19937 rng(seed);
  std::uniform_real_distribution<double> u(-1.0, 1.0);
  Trajectory traj;
  Timestamp t = t0;
  for (int i = 0; i < n; ++i) {
    t += 4'000'000 + static_cast<Timestamp>(rng() % 2'000'000);  // irregular, odd ns
    const Quat q = Quat(u(rng), u(rng), u(rng), u(rng)).normalized();
    traj.push_back({t, SE3(q, Vec3(100 * u(rng), 100 * u(rng), 10 * u(rng)))});
  }
  return traj;
}

}  // namespace

TEST(Timestamps, FormatAndParseAreExactToTheNanosecond) {
  EXPECT_EQ(formatSeconds(1403715274302140123LL), "1403715274.302140123");
  EXPECT_EQ(formatSeconds(0), "0.000000000");
  EXPECT_EQ(formatSeconds(-1500000000LL), "-1.500000000");
  EXPECT_EQ(formatSeconds(7), "0.000000007");
  Timestamp t = 0;
  ASSERT_TRUE(parseSecondsToNs("1403715274.302140123", &t));
  EXPECT_EQ(t, 1403715274302140123LL);
  ASSERT_TRUE(parseSecondsToNs("1403715274.30214", &t));
  EXPECT_EQ(t, 1403715274302140000LL);
  ASSERT_TRUE(parseSecondsToNs("1.403715274302140123e9", &t));
  EXPECT_EQ(t, 1403715274302140123LL);
  ASSERT_TRUE(parseSecondsToNs("-0.5", &t));
  EXPECT_EQ(t, -500000000LL);
  ASSERT_TRUE(parseSecondsToNs("12", &t));
  EXPECT_EQ(t, 12000000000LL);
  ASSERT_TRUE(parseSecondsToNs("0.0000000015", &t));  // rounds half away from zero
  EXPECT_EQ(t, 2);
  ASSERT_TRUE(parseSecondsToNs("0.0000000014", &t));
  EXPECT_EQ(t, 1);
  ASSERT_TRUE(parseSecondsToNs("+3.25E-3", &t));
  EXPECT_EQ(t, 3250000);
  EXPECT_FALSE(parseSecondsToNs("abc", &t));
  EXPECT_FALSE(parseSecondsToNs("1.2.3", &t));
  EXPECT_FALSE(parseSecondsToNs("", &t));
  EXPECT_FALSE(parseSecondsToNs("1e", &t));
  EXPECT_FALSE(parseSecondsToNs("1e30", &t));  // overflows int64 ns
  for (Timestamp x : {1LL, 999999999LL, 1000000000LL, 1403715418862142976LL, -42LL}) {
    ASSERT_TRUE(parseSecondsToNs(formatSeconds(x), &t));
    EXPECT_EQ(t, x);
  }
}

TEST(Tum, WriteReadRoundTripKeepsNanosecondsAndPoses) {
  const Trajectory traj = randomTrajectory(200, 7, 1403715274302140123LL);
  const std::string p = tmpPath("roundtrip.txt");
  writeTum(p, traj, "T_w_b: pose of the IMU frame in a gravity-aligned world frame");
  {
    std::ifstream in(p);
    std::string first;
    std::getline(in, first);
    EXPECT_EQ(first, "# T_w_b: pose of the IMU frame in a gravity-aligned world frame");
  }
  TrajectoryReadReport rep;
  const Trajectory back = readTrajectory(p, &rep);
  ASSERT_EQ(back.size(), traj.size());
  EXPECT_EQ(rep.time_unit, TimeUnit::Seconds);
  EXPECT_EQ(rep.quat_order, QuatOrder::XYZW);
  EXPECT_TRUE(rep.order_from_header);
  EXPECT_EQ(rep.rows, traj.size());
  for (std::size_t i = 0; i < traj.size(); ++i) {
    EXPECT_EQ(back[i].t, traj[i].t) << i;
    EXPECT_LT((back[i].T_w_b.t - traj[i].T_w_b.t).norm(), 1e-8);
    EXPECT_LT(back[i].T_w_b.q.angularDistance(traj[i].T_w_b.q), 1e-8);
  }
}

TEST(Tum, StreamingWriterLeavesAReadableFileBeforeClose) {
  const Trajectory traj = randomTrajectory(5, 3, 1000000000LL);
  const std::string p = tmpPath("streaming.txt");
  TumWriter w(p, "T_w_b: test");
  for (int i = 0; i < 3; ++i) w.write(traj[i]);
  // Still open: another reader (e.g. after a crash) sees every line written so far.
  Trajectory partial = readTrajectory(p);
  ASSERT_EQ(partial.size(), 3u);
  EXPECT_EQ(partial[2].t, traj[2].t);
  w.write(traj[3]);
  w.write(traj[4]);
  EXPECT_EQ(readTrajectory(p).size(), 5u);
  w.close();
  EXPECT_EQ(w.written(), 5u);
  EXPECT_THROW(w.write(traj[0]), std::logic_error);
}

TEST(Tum, AKilledWriterLeavesEveryCompletedPose) {
  const Trajectory traj = randomTrajectory(50, 9, 1403715274302140000LL);
  const std::string p = tmpPath("killed.txt");
  const pid_t pid = ::fork();
  ASSERT_GE(pid, 0);
  if (pid == 0) {  // child: write, then die without closing or flushing anything else
    TumWriter w(p, "T_w_b: killed run");
    for (const auto& pose : traj) w.write(pose);
    ::kill(::getpid(), SIGKILL);
    ::_exit(0);  // not reached
  }
  int status = 0;
  ASSERT_EQ(::waitpid(pid, &status, 0), pid);
  ASSERT_TRUE(WIFSIGNALED(status));
  const Trajectory back = readTrajectory(p);
  ASSERT_EQ(back.size(), traj.size());
  EXPECT_EQ(back.back().t, traj.back().t);
}

TEST(Tum, WriterReportsUncreatableFile) {
  EXPECT_THROW(TumWriter("/nonexistent_dir_tptio/x.txt", "T_w_b"), InputError);
}

TEST(Tum, CommaSeparatedAndHeaderlessAreDetected) {
  // evo / OpenVINS csv-ish TUM: commas, no header.
  const std::string p = writeFile("comma.csv",
                                  "1.0,1,2,3,0,0,0,1\n"
                                  "1.5, 4, 5, 6, 0, 0, 0.70710678118, 0.70710678118\n");
  TrajectoryReadReport rep;
  const Trajectory t = readTrajectory(p, &rep);
  ASSERT_EQ(t.size(), 2u);
  EXPECT_EQ(rep.quat_order, QuatOrder::XYZW);
  EXPECT_FALSE(rep.order_from_header);
  EXPECT_EQ(t[1].t, 1500000000LL);
  EXPECT_NEAR(t[1].T_w_b.t.y(), 5.0, 1e-12);
  EXPECT_NEAR(t[1].T_w_b.q.z(), std::sqrt(0.5), 1e-9);
  EXPECT_NEAR(t[1].T_w_b.q.w(), std::sqrt(0.5), 1e-9);
}

TEST(Tum, HeaderNamingWFirstSwitchesQuaternionOrder) {
  const std::string p = writeFile("wfirst.txt",
                                  "# t x y z qw qx qy qz\n"
                                  "0.1 1 2 3 0.70710678118 0.70710678118 0 0\n");
  TrajectoryReadReport rep;
  const Trajectory t = readTrajectory(p, &rep);
  ASSERT_EQ(t.size(), 1u);
  EXPECT_EQ(rep.quat_order, QuatOrder::WXYZ);
  EXPECT_TRUE(rep.order_from_header);
  EXPECT_NEAR(t[0].T_w_b.q.w(), std::sqrt(0.5), 1e-9);
  EXPECT_NEAR(t[0].T_w_b.q.x(), std::sqrt(0.5), 1e-9);
}

TEST(Euroc, GroundTruthCsvWithAllColumns) {
  std::vector<NavState> states(3);
  for (int i = 0; i < 3; ++i) {
    states[i].t = 1403715274302140000LL + i * 5000000LL;
    states[i].T_w_b = SE3(Quat(Eigen::AngleAxisd(0.1 * i, Vec3(1, 2, 3).normalized())), Vec3(i, 2.0 * i, -0.5));
    states[i].v_w = Vec3(0.1, 0.2 * i, 0.3);
    states[i].bias_gyro = Vec3(-0.002, 0.0207, 0.076);
    states[i].bias_accel = Vec3(-0.0122, 0.104, 0.094 + i);
  }
  const std::string p = tmpPath("euroc_gt.csv");
  writeEurocGroundTruth(p, states);
  TrajectoryReadReport rep;
  bool vb = false;
  const auto back = readTrajectoryStates(p, &vb, &rep);
  EXPECT_TRUE(vb);
  EXPECT_EQ(rep.time_unit, TimeUnit::Nanoseconds);
  EXPECT_EQ(rep.quat_order, QuatOrder::WXYZ);
  EXPECT_EQ(rep.columns, 17u);
  ASSERT_EQ(back.size(), 3u);
  for (int i = 0; i < 3; ++i) {
    EXPECT_EQ(back[i].t, states[i].t);
    EXPECT_LT((back[i].T_w_b.t - states[i].T_w_b.t).norm(), 1e-9);
    EXPECT_LT(back[i].T_w_b.q.angularDistance(states[i].T_w_b.q), 1e-8);
    EXPECT_LT((back[i].v_w - states[i].v_w).norm(), 1e-9);
    EXPECT_LT((back[i].bias_gyro - states[i].bias_gyro).norm(), 1e-9);
    EXPECT_LT((back[i].bias_accel - states[i].bias_accel).norm(), 1e-9);
  }
  // readTrajectory detects the same file as EuRoC.
  EXPECT_EQ(readTrajectory(p).size(), 3u);
  EXPECT_NE(rep.describe().find("EuRoC"), std::string::npos);
}

TEST(Euroc, EightColumnsWithoutHeaderAreEurocByNanosecondTime) {
  const std::string p = writeFile("euroc8.csv",
                                  "1403715274302140000,0.878612,2.142470,0.947262,0.060514,-0.828459,-0.058956,-0.553641\n"
                                  "1403715274307140000,0.878658,2.142398,0.947252,0.060571,-0.828433,-0.059051,-0.553664\n");
  TrajectoryReadReport rep;
  bool vb = true;
  const auto s = readTrajectoryStates(p, &vb, &rep);
  EXPECT_FALSE(vb);
  ASSERT_EQ(s.size(), 2u);
  EXPECT_EQ(rep.quat_order, QuatOrder::WXYZ);
  EXPECT_EQ(s[1].t, 1403715274307140000LL);
  EXPECT_NEAR(s[0].T_w_b.q.w(), 0.060514, 1e-5);  // normalized, |q| was 1 to 1e-6
  EXPECT_NEAR(s[0].T_w_b.q.x(), -0.828459, 1e-5);
  // The forced EuRoC reader gives the same.
  EXPECT_EQ(readEurocGroundTruth(p).size(), 2u);
  // A dataset folder stands for its ground-truth csv.
  const fs::path seq = tmpDir() / "seq";
  fs::create_directories(seq / "mav0/state_groundtruth_estimate0");
  fs::copy_file(p, seq / "mav0/state_groundtruth_estimate0/data.csv", fs::copy_options::overwrite_existing);
  EXPECT_EQ(readTrajectory(seq.string()).size(), 2u);
  fs::create_directories(tmpDir() / "no_gt");
  const std::string m = inputErrorOf([&] { readTrajectory((tmpDir() / "no_gt").string()); });
  EXPECT_NE(m.find("state_groundtruth_estimate0"), std::string::npos) << m;
}

TEST(BadInput, MalformedRowsAreReportedWithFileAndLine) {
  const std::string p = writeFile("bad_field.txt",
                                  "# t x y z qx qy qz qw\n"
                                  "1.0 0 0 0 0 0 0 1\n"
                                  "\n"
                                  "2.0 0 0 x 0 0 0 1\n");
  std::string m = inputErrorOf([&] { readTrajectory(p); });
  EXPECT_NE(m.find(p + ":4:"), std::string::npos) << m;
  EXPECT_NE(m.find("field 4"), std::string::npos) << m;

  const std::string p2 = writeFile("few_fields.txt", "1.0 0 0 0 0 0 0 1\n2.0 0 0 0 0 1\n3.0 0 0 0 0 0 0 1\n");
  m = inputErrorOf([&] { readTrajectory(p2); });
  EXPECT_NE(m.find(p2 + ":2:"), std::string::npos) << m;

  const std::string p3 = writeFile("nan.txt", "1.0 0 0 0 0 0 0 1\n2.0 nan 0 0 0 0 0 1\n");
  m = inputErrorOf([&] { readTrajectory(p3); });
  EXPECT_NE(m.find(p3 + ":2:"), std::string::npos) << m;

  const std::string p5 = writeFile("empty_field.csv", "1.0,0,0,0,0,0,0,1\n2.0,0,,0,0,0,0,1\n");
  m = inputErrorOf([&] { readTrajectory(p5); });
  EXPECT_NE(m.find(p5 + ":2: field 3"), std::string::npos) << m;

  const std::string p4 = writeFile("quat.txt", "1.0 0 0 0 0 0 0 1\n2.0 0 0 0 0 0 0 2\n");
  m = inputErrorOf([&] { readTrajectory(p4); });
  EXPECT_NE(m.find(p4 + ":2:"), std::string::npos) << m;
  EXPECT_NE(m.find("quaternion"), std::string::npos) << m;
}

TEST(BadInput, OutOfOrderTimestampNamesBothLines) {
  const std::string p = writeFile("order.txt", "# hdr\n1.0 0 0 0 0 0 0 1\n2.0 0 0 0 0 0 0 1\n1.5 0 0 0 0 0 0 1\n");
  const std::string m = inputErrorOf([&] { readTrajectory(p); });
  EXPECT_NE(m.find(p + ":4:"), std::string::npos) << m;
  EXPECT_NE(m.find("line 3"), std::string::npos) << m;
}

TEST(BadInput, DuplicateTimestampsAndTruncatedLastLineAreSkippedAndCounted) {
  const std::string p = writeFile("dup.txt",
                                  "1.0 0 0 0 0 0 0 1\n"
                                  "1.0 5 5 5 0 0 0 1\n"
                                  "2.0 1 0 0 0 0 0 1\n"
                                  "3.0 2 0 0 0 0");  // killed writer: no newline, incomplete
  TrajectoryReadReport rep;
  const Trajectory t = readTrajectory(p, &rep);
  ASSERT_EQ(t.size(), 2u);
  EXPECT_EQ(rep.skipped_duplicate_time, 1u);
  EXPECT_EQ(rep.skipped_truncated_last_line, 1u);
  EXPECT_NEAR(t[0].T_w_b.t.x(), 0.0, 0.0);  // the first of the duplicates is kept
  // The same incomplete line followed by a newline is an error, not a crash artefact.
  const std::string p2 = writeFile("trunc_nl.txt", "1.0 0 0 0 0 0 0 1\n3.0 2 0 0 0 0\n");
  const std::string m = inputErrorOf([&] { readTrajectory(p2); });
  EXPECT_NE(m.find(p2 + ":2:"), std::string::npos) << m;
}

TEST(BadInput, MissingAndEmptyFiles) {
  std::string m = inputErrorOf([] { readTrajectory("/nonexistent/tptio/traj.txt"); });
  EXPECT_NE(m.find("/nonexistent/tptio/traj.txt"), std::string::npos);
  const std::string p = writeFile("empty.txt", "# only a header\n\n");
  m = inputErrorOf([&] { readTrajectory(p); });
  EXPECT_NE(m.find("no poses"), std::string::npos) << m;
}

TEST(Shared, EurocExcerptGroundTruthLoadsWhenPresent) {
  const std::string p = std::string(TPTIO_SOURCE_DIR) + "/../shared/data/euroc_v1_01_excerpt/groundtruth_tum.txt";
  if (!fs::exists(p)) GTEST_SKIP() << "shared data not present: " << p;
  TrajectoryReadReport rep;
  const Trajectory t = readTrajectory(p, &rep);
  EXPECT_EQ(t.size(), 28712u);
  EXPECT_EQ(rep.quat_order, QuatOrder::XYZW);
  EXPECT_EQ(t.front().t, 1403715274302140000LL);
}
