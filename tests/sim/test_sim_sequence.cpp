// SimSequence: the simulator as an in-memory Sequence gives the same frames, stamps, IMU and
// ground truth as the Simulator (and so as the EuRoC folder writeDataset() would write).
#include <gtest/gtest.h>

#include <opencv2/core.hpp>

#include "tptio/sim/sim_sequence.h"

using namespace tptio;
using namespace tptio::sim;

namespace {
SimConfig smallConfig() {
  SimConfig c = scenarioConfig("demo");
  c.duration_s = 2.0;
  c.camera.width = 80;
  c.camera.height = 64;
  c.camera.rate_hz = 10.0;
  c.camera.timeshift_cam_imu = 0.004;
  c.threads = 1;
  return c;
}
}  // namespace

TEST(SimSequence, MatchesTheSimulator) {
  const SimConfig cfg = smallConfig();
  const SimSequence seq(cfg);
  Simulator ref(cfg);
  ASSERT_EQ(static_cast<int>(seq.frames().size()), ref.frameCount());
  ASSERT_GE(seq.frames().size(), 19u);
  EXPECT_EQ(seq.kind(), "sim");
  for (std::size_t k = 0; k < seq.frames().size(); ++k) {
    EXPECT_EQ(seq.frames()[k].t_file, ref.frameTime(static_cast<int>(k)));
    EXPECT_EQ(seq.frames()[k].t, ref.frameTime(static_cast<int>(k)) + 4000000);  // IMU clock
  }
  // Frames rendered on demand, byte-identical to the simulator's, in any order.
  for (int k : {0, 7, 3, 18}) {
    const LoadedImage li = seq.loadFrame(static_cast<std::size_t>(k));
    ASSERT_TRUE(li.ok()) << li.error;
    EXPECT_EQ(li.image.type(), CV_16UC1);
    EXPECT_EQ(li.bit_depth, 16);
    EXPECT_EQ(cv::norm(li.image, ref.frame(k).image, cv::NORM_INF), 0.0) << "frame " << k;
  }
  EXPECT_THROW(seq.loadFrame(seq.frames().size()), std::out_of_range);
  // IMU and ground truth are the simulator's; the stream merges them in time order.
  ASSERT_EQ(seq.imu().size(), ref.imu().samples.size());
  EXPECT_EQ(seq.imu().back().t, ref.imu().samples.back().t);
  EXPECT_EQ(seq.groundTruth().size(), ref.imu().truth.size());
  EXPECT_EQ(seq.stream().size(), seq.imu().size() + seq.frames().size());
  for (std::size_t i = 1; i < seq.stream().size(); ++i) ASSERT_GE(seq.stream()[i].t, seq.stream()[i - 1].t);
  EXPECT_NEAR(seq.frameRateHz(), 10.0, 1e-6);
  EXPECT_NEAR(seq.imuRateHz(), 200.0, 1e-6);
  // The calibration is exactly the simulated sensors'.
  EXPECT_EQ(seq.cameraCalibration().camera.width(), 80);
  EXPECT_DOUBLE_EQ(seq.cameraCalibration().timeshift_cam_imu, 0.004);
  EXPECT_DOUBLE_EQ(seq.imuCalibration().gyroscope_noise_density, cfg.imu.gyro_noise_density);
}
