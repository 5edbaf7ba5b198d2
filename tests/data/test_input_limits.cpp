// Regression tests for what fuzzing (fuzz/) found in the readers: out-of-range csv timestamps
// (signed overflow in the stream statistics) and corrupt bags that rosbag_storage would trust
// (multi-GB allocations from a length field), plus the structural bag check on valid bags.
#include <gtest/gtest.h>

#include <cstring>
#include <fstream>
#include <string>

#include "test_util.h"
#include "tptio/core/error.h"
#include "tptio/data/bag_check.h"
#include "tptio/data/dataset.h"
#include "tptio/data/rosbag_sequence.h"
#include "tptio/data/sequence.h"

#ifdef TPTIO_HAVE_ROSBAG
#include <rosbag/bag.h>
#include <sensor_msgs/Image.h>
#include <sensor_msgs/Imu.h>
#endif

namespace tptio {
namespace {

using test::readText;
using test::TempDir;
using test::writeText;

TEST(CsvTimestamps, OutOfRangeRowsAreSkippedAndStatsDoNotOverflow) {
  TempDir dir;
  writeText(dir.file("mav0/imu0/data.csv"),
            "#timestamp [ns],w_x,w_y,w_z,a_x,a_y,a_z\n"
            "-9000000000000000000,0,0,0,0,0,9.81\n"
            "1000000000000000000,0,0,0,0,0,9.81\n"
            "2000000000000000000,0,0,0,0,0,9.81\n"
            "9000000000000000000,0,0,0,0,0,9.81\n");
  writeText(dir.file("mav0/cam0/data.csv"), "#timestamp [ns],filename\n1500000000000000000,a.png\n");
  writeText(dir.file("mav0/cam0/data/a.png"), "");
  const EurocSequence seq(dir.path().string());
  ASSERT_EQ(seq.imu().size(), 2u);
  EXPECT_EQ(seq.dataset().imuStats().unparsable, 2);
  ASSERT_FALSE(seq.dataset().imuStats().messages.empty());
  EXPECT_NE(seq.dataset().imuStats().messages[0].find(":2: timestamp '-9000000000000000000' is out of range"),
            std::string::npos)
      << seq.dataset().imuStats().messages[0];
  EXPECT_EQ(seq.imuMaxGap(), 1000000000000000000);
  EXPECT_DOUBLE_EQ(seq.imuRateHz(), 1e-9);
}

#ifdef TPTIO_HAVE_ROSBAG

constexpr Timestamp kLimitsT0 = 1600000000000000000;

// A bag as `rosbag record` writes it: 20 IMU messages, 4 mono16 frames, in several chunks.
std::string writeBag(const std::string& path, rosbag::CompressionType compression) {
  rosbag::Bag bag(path, rosbag::bagmode::Write);
  bag.setCompression(compression);
  bag.setChunkThreshold(2048);  // several chunks, so that chunk infos and indexes repeat
  for (int i = 0; i < 20; ++i) {
    ros::Time t;
    t.fromNSec(static_cast<std::uint64_t>(kLimitsT0 + i * 5000000LL));
    sensor_msgs::Imu imu;
    imu.header.stamp = t;
    imu.header.frame_id = "imu0";
    imu.linear_acceleration.z = 9.81;
    bag.write("/imu0", t, imu);
    if (i % 5 == 0) {
      sensor_msgs::Image im;
      im.header.stamp = t;
      im.height = 8;
      im.width = 12;
      im.encoding = "mono16";
      im.step = 24;
      im.data.assign(8 * 24, static_cast<std::uint8_t>(i));
      bag.write("/cam0/image_raw", t, im);
    }
  }
  bag.close();
  return path;
}

std::string errorOf(const std::string& path) {
  try {
    checkBagStructure(path);
  } catch (const InputError& e) {
    return e.what();
  }
  return "";
}

TEST(BagCheck, AcceptsBagsWrittenByRosbagUncompressedLz4AndBz2) {
  TempDir dir;
  for (const auto& [name, c] : {std::pair{"none", rosbag::compression::Uncompressed},
                                std::pair{"lz4", rosbag::compression::LZ4}, std::pair{"bz2", rosbag::compression::BZ2}}) {
    const std::string bag = writeBag(dir.file(std::string(name) + ".bag"), c);
    EXPECT_EQ(errorOf(bag), "") << name;
    const RosbagSequence seq(bag);
    EXPECT_EQ(seq.imu().size(), 20u) << name;
    ASSERT_EQ(seq.frames().size(), 4u) << name;
    EXPECT_TRUE(seq.loadFrame(3).ok()) << name;
  }
}

TEST(BagCheck, EveryTruncationIsAnInputError) {
  TempDir dir;
  const std::string full = readText(writeBag(dir.file("full.bag"), rosbag::compression::LZ4));
  const std::string cut = dir.file("cut.bag");
  for (std::size_t n = 0; n < full.size(); n += 37) {
    writeText(cut, full.substr(0, n));
    EXPECT_NE(errorOf(cut), "") << "truncated at " << n;
    EXPECT_THROW(openSequence(cut), InputError) << "truncated at " << n;
  }
}

TEST(BagCheck, LengthFieldOfFourGigabytesIsRejectedBeforeRosbagAllocatesIt) {
  TempDir dir;
  std::string bytes = readText(writeBag(dir.file("ok.bag"), rosbag::compression::Uncompressed));
  // The first record after the 13-byte version line: its header length becomes 0xFFFFFFF0.
  const std::uint32_t huge = 0xFFFFFFF0u;
  std::memcpy(&bytes[13], &huge, 4);
  const std::string bad = dir.file("bad.bag");
  writeText(bad, bytes);
  const std::string e = errorOf(bad);
  EXPECT_NE(e.find("byte 13: record header of 4294967280 bytes runs past the end"), std::string::npos) << e;
  EXPECT_THROW(RosbagSequence{bad}, InputError);
  EXPECT_THROW(readBagInfo(bad), InputError);
}

TEST(BagCheck, ByteFlipsGiveInputErrorsOrAReadableBag) {
  TempDir dir;
  const std::string good = readText(writeBag(dir.file("ok.bag"), rosbag::compression::Uncompressed));
  const std::string flipped = dir.file("flipped.bag");
  int rejected = 0;
  for (std::size_t pos = 13; pos < good.size(); pos += good.size() / 48) {
    std::string bytes = good;
    bytes[pos] = static_cast<char>(bytes[pos] ^ 0xA5);
    writeText(flipped, bytes);
    try {
      const RosbagSequence seq(flipped);
      for (std::size_t i = 0; i < seq.frames().size(); ++i) (void)seq.loadFrame(i);
    } catch (const InputError&) {
      ++rejected;
    }  // any other exception fails the test
  }
  EXPECT_GT(rejected, 0);
}

#endif  // TPTIO_HAVE_ROSBAG

}  // namespace
}  // namespace tptio
