// ROS1 bag input/output through the Sequence interface: bags written here with rosbag::Bag
// (mono16, big-endian mono16, padded step, mono8, PNG CompressedImage, Imu), read back exactly;
// automatic topic choice, ambiguity and wrong-type errors; EuRoC folder -> bag -> folder round trip.
#include <gtest/gtest.h>

#include <cmath>
#include <cstdint>
#include <filesystem>
#include <random>
#include <string>
#include <vector>

#include <opencv2/core.hpp>
#include <opencv2/imgcodecs.hpp>

#include "test_util.h"
#include "tptio/core/error.h"
#include "tptio/data/rosbag_sequence.h"
#include "tptio/data/sequence.h"

#ifdef TPTIO_HAVE_ROSBAG
#include <rosbag/bag.h>
#include <sensor_msgs/CompressedImage.h>
#include <sensor_msgs/Image.h>
#include <sensor_msgs/Imu.h>
#include <sensor_msgs/Temperature.h>
#endif

namespace tptio {
namespace {

namespace fs = std::filesystem;
using test::TempDir;

constexpr Timestamp kBagT0 = 1403715273262142976LL;
constexpr Timestamp kBagMs = 1000000LL;

cv::Mat pattern16(int k, int w = 20, int h = 12) {
  cv::Mat img(h, w, CV_16UC1);
  for (int y = 0; y < h; ++y)
    for (int x = 0; x < w; ++x) img.at<std::uint16_t>(y, x) = static_cast<std::uint16_t>(257 * (k + 1) + 517 * y + 3 * x);
  return img;
}

cv::Mat pattern8(int k, int w = 20, int h = 12) {
  cv::Mat img(h, w, CV_8UC1);
  for (int y = 0; y < h; ++y)
    for (int x = 0; x < w; ++x) img.at<std::uint8_t>(y, x) = static_cast<std::uint8_t>(k * 31 + 7 * y + x);
  return img;
}

bool sameImage(const cv::Mat& a, const cv::Mat& b) {
  return a.type() == b.type() && a.size() == b.size() && cv::norm(a, b, cv::NORM_INF) == 0;
}

// Expects InputError whose message contains every `parts` string.
template <typename F>
void expectInputError(F&& f, const std::vector<std::string>& parts) {
  try {
    f();
    ADD_FAILURE() << "no InputError";
  } catch (const InputError& e) {
    const std::string msg = e.what();
    for (const auto& p : parts) EXPECT_NE(msg.find(p), std::string::npos) << "'" << p << "' not in: " << msg;
  }
}

TEST(DecodeRawImage, Mono16LittleAndBigEndianWithPaddedStep) {
  const cv::Mat ref = pattern16(3, 5, 4);
  for (bool big : {false, true}) {
    const std::uint32_t step = 5 * 2 + 6;  // 6 padding bytes per row
    std::vector<std::uint8_t> data(step * 4, 0xEE);
    for (int y = 0; y < 4; ++y)
      for (int x = 0; x < 5; ++x) {
        const std::uint16_t v = ref.at<std::uint16_t>(y, x);
        data[y * step + 2 * x + (big ? 1 : 0)] = static_cast<std::uint8_t>(v & 0xFF);
        data[y * step + 2 * x + (big ? 0 : 1)] = static_cast<std::uint8_t>(v >> 8);
      }
    const LoadedImage li = decodeRawImage(big ? "mono16" : "16UC1", 5, 4, step, big, data.data(), data.size(), true, "x");
    ASSERT_TRUE(li.ok()) << li.error;
    EXPECT_EQ(li.bit_depth, 16);
    EXPECT_TRUE(sameImage(li.image, ref)) << "big-endian " << big;
  }
}

TEST(DecodeRawImage, BadMessagesGiveErrorsNotCrashes) {
  std::vector<std::uint8_t> data(10 * 4, 1);
  LoadedImage li = decodeRawImage("mono16", 10, 4, 20, false, data.data(), data.size(), true, "bag:/cam#3");
  EXPECT_FALSE(li.ok());
  EXPECT_NE(li.error.find("bag:/cam#3"), std::string::npos);
  EXPECT_NE(li.error.find("needs 80"), std::string::npos) << li.error;
  li = decodeRawImage("mono16", 10, 4, 10, false, data.data(), data.size(), true, "w");
  EXPECT_NE(li.error.find("step 10 is smaller"), std::string::npos) << li.error;
  li = decodeRawImage("bayer_rggb8", 10, 4, 10, false, data.data(), data.size(), true, "w");
  EXPECT_NE(li.error.find("not supported"), std::string::npos) << li.error;
  li = decodeRawImage("mono8", 0, 4, 10, false, data.data(), data.size(), true, "w");
  EXPECT_FALSE(li.ok());
  li = decodeCompressedImage("png", data.data(), data.size(), true, "w");
  EXPECT_FALSE(li.ok());
  EXPECT_NE(li.error.find("unsupported image format"), std::string::npos) << li.error;
  // A PNG signature on a broken body reaches the decoder and fails there.
  std::vector<std::uint8_t> broken = {0x89, 'P', 'N', 'G', '\r', '\n', 0x1a, '\n', 0, 0, 0, 13, 'I', 'H', 'D', 'R'};
  li = decodeCompressedImage("png", broken.data(), broken.size(), true, "w");
  EXPECT_FALSE(li.ok());
  EXPECT_NE(li.error.find("cannot decode"), std::string::npos) << li.error;
}

TEST(DecodeRawImage, RgbIsConvertedToGrayWhenAllowed) {
  std::vector<std::uint8_t> data = {10, 20, 30, 200, 100, 50};  // two rgb8 pixels
  LoadedImage li = decodeRawImage("rgb8", 2, 1, 6, false, data.data(), data.size(), true, "w");
  ASSERT_TRUE(li.ok()) << li.error;
  EXPECT_TRUE(li.converted_to_gray);
  EXPECT_EQ(li.image.type(), CV_8UC1);
  // ITU-R 601 luma: 0.299 R + 0.587 G + 0.114 B.
  EXPECT_NEAR(li.image.at<std::uint8_t>(0, 0), 0.299 * 10 + 0.587 * 20 + 0.114 * 30, 1.0);
  EXPECT_NEAR(li.image.at<std::uint8_t>(0, 1), 0.299 * 200 + 0.587 * 100 + 0.114 * 50, 1.0);
  li = decodeRawImage("rgb8", 2, 1, 6, false, data.data(), data.size(), false, "w");
  EXPECT_FALSE(li.ok());
}

#ifdef TPTIO_HAVE_ROSBAG

ros::Time rosTime(Timestamp t) {
  ros::Time r;
  r.fromNSec(static_cast<std::uint64_t>(t));
  return r;
}

sensor_msgs::Image imageMsg(const cv::Mat& img, Timestamp stamp, bool big_endian = false, std::uint32_t pad = 0,
                            const std::string& encoding = "") {
  sensor_msgs::Image m;
  m.header.stamp = rosTime(stamp);
  m.height = static_cast<std::uint32_t>(img.rows);
  m.width = static_cast<std::uint32_t>(img.cols);
  const int bpp = img.depth() == CV_16U ? 2 : 1;
  m.encoding = !encoding.empty() ? encoding : bpp == 2 ? "mono16" : "mono8";
  m.is_bigendian = big_endian;
  m.step = static_cast<std::uint32_t>(img.cols * bpp) + pad;
  m.data.assign(static_cast<std::size_t>(m.step) * m.height, 0xAB);
  for (int y = 0; y < img.rows; ++y)
    for (int x = 0; x < img.cols; ++x) {
      std::uint8_t* p = &m.data[y * m.step + x * bpp];
      if (bpp == 1) {
        p[0] = img.at<std::uint8_t>(y, x);
      } else {
        const std::uint16_t v = img.at<std::uint16_t>(y, x);
        p[big_endian ? 1 : 0] = static_cast<std::uint8_t>(v & 0xFF);
        p[big_endian ? 0 : 1] = static_cast<std::uint8_t>(v >> 8);
      }
    }
  return m;
}

sensor_msgs::Imu imuMsg(Timestamp t, int i) {
  sensor_msgs::Imu m;
  m.header.stamp = rosTime(t);
  m.angular_velocity.x = 0.001 * i + 1e-17;
  m.angular_velocity.y = -0.2 / 3.0;
  m.angular_velocity.z = std::sin(0.1 * i);
  m.linear_acceleration.x = 0.1;
  m.linear_acceleration.y = std::cos(0.3 * i) / 7.0;
  m.linear_acceleration.z = 9.80665 + 1e-9 * i;
  return m;
}

// A thermal-camera bag: /thermal/image mono16 (frame 1 big-endian, frame 2 with padded rows,
// frame 3 16UC1 recorded 2 ms late in bag time), /imu0 at 200 Hz, and a Temperature topic.
struct ThermalBag {
  std::string path;
  std::vector<cv::Mat> images;
  std::vector<Timestamp> frame_t;
  std::vector<Timestamp> imu_t;

  explicit ThermalBag(const std::string& p, bool second_camera = false) : path(p) {
    rosbag::Bag bag(path, rosbag::bagmode::Write);
    for (int i = 0; i < 50; ++i) {
      const Timestamp t = kBagT0 + 5 * kBagMs * i;
      bag.write("/imu0", rosTime(t + kBagMs / 10), imuMsg(t, i));  // bag time = receive time, later
      imu_t.push_back(t);
      if (i % 10 == 0) {
        const int k = i / 10;
        images.push_back(pattern16(k));
        frame_t.push_back(t);
        const bool big = k == 1;
        const std::uint32_t pad = k == 2 ? 8 : 0;
        bag.write("/thermal/image", rosTime(t + (k == 3 ? 2 : 1) * kBagMs),
                  imageMsg(images.back(), t, big, pad, k == 3 ? "16UC1" : ""));
        if (second_camera) bag.write("/rgb/image", rosTime(t), imageMsg(pattern8(k), t));
        sensor_msgs::Temperature temp;
        temp.header.stamp = rosTime(t);
        temp.temperature = 30.0 + k;
        bag.write("/camera/temperature", rosTime(t), temp);
      }
    }
    bag.close();
  }
};

TEST(RosbagSequence, ReadsMono16BigEndianPaddedAndImuExactly) {
  TempDir dir;
  const ThermalBag ref(dir.file("thermal.bag"));
  ASSERT_TRUE(isRosbagFile(ref.path));
  auto seq = openSequence(ref.path);
  ASSERT_EQ(seq->kind(), "rosbag");
  const auto& bag = dynamic_cast<const RosbagSequence&>(*seq);
  EXPECT_EQ(bag.imageTopic(), "/thermal/image");  // found automatically
  EXPECT_EQ(bag.imuTopic(), "/imu0");
  EXPECT_EQ(bag.imageType(), "sensor_msgs/Image");

  ASSERT_EQ(seq->frames().size(), ref.images.size());
  for (std::size_t i = 0; i < ref.images.size(); ++i) {
    EXPECT_EQ(seq->frames()[i].t, ref.frame_t[i]) << "header.stamp, not bag time";
    const LoadedImage li = seq->loadFrame(i);
    ASSERT_TRUE(li.ok()) << li.error;
    EXPECT_EQ(li.bit_depth, 16);
    EXPECT_TRUE(sameImage(li.image, ref.images[i])) << "frame " << i;
  }
  // Lazy re-read gives the same pixels in any order.
  EXPECT_TRUE(sameImage(seq->loadFrame(1).image, ref.images[1]));
  EXPECT_TRUE(sameImage(seq->loadFrame(0).image, ref.images[0]));
  EXPECT_THROW(seq->loadFrame(ref.images.size()), std::out_of_range);

  ASSERT_EQ(seq->imu().size(), ref.imu_t.size());
  for (std::size_t i = 0; i < ref.imu_t.size(); ++i) {
    const sensor_msgs::Imu m = imuMsg(ref.imu_t[i], static_cast<int>(i));
    const ImuSample& s = seq->imu()[i];
    EXPECT_EQ(s.t, ref.imu_t[i]);
    EXPECT_EQ(s.gyro.x(), m.angular_velocity.x);
    EXPECT_EQ(s.gyro.y(), m.angular_velocity.y);
    EXPECT_EQ(s.gyro.z(), m.angular_velocity.z);
    EXPECT_EQ(s.accel.x(), m.linear_acceleration.x);
    EXPECT_EQ(s.accel.y(), m.linear_acceleration.y);
    EXPECT_EQ(s.accel.z(), m.linear_acceleration.z);
  }
  EXPECT_NEAR(seq->imuRateHz(), 200.0, 1e-9);
  EXPECT_NEAR(seq->frameRateHz(), 20.0, 1e-9);
  // The merged stream is ordered, IMU first at equal times.
  const auto& st = seq->stream();
  ASSERT_EQ(st.size(), seq->imu().size() + seq->frames().size());
  for (std::size_t i = 1; i < st.size(); ++i) EXPECT_LE(st[i - 1].t, st[i].t);
  EXPECT_EQ(st[0].kind, Measurement::Kind::Imu);
  EXPECT_EQ(st[1].kind, Measurement::Kind::Image);
  const auto fmt = seq->firstFrameFormat();
  ASSERT_TRUE(fmt.has_value());
  EXPECT_EQ(fmt->width, 20);
  EXPECT_EQ(fmt->bit_depth, 16);
}

TEST(RosbagSequence, TimeshiftAppliesToFrames) {
  TempDir dir;
  const ThermalBag ref(dir.file("thermal.bag"));
  SequenceOptions opt;
  opt.dataset.timeshift_cam_imu = 0.0025;
  auto seq = openSequence(ref.path, opt);
  EXPECT_EQ(seq->frames()[2].t_file, ref.frame_t[2]);
  EXPECT_EQ(seq->frames()[2].t, ref.frame_t[2] + 2500000);
}

TEST(RosbagSequence, AmbiguousImageTopicsAreListed) {
  TempDir dir;
  const ThermalBag ref(dir.file("two.bag"), /*second_camera=*/true);
  expectInputError([&] { openSequence(ref.path); },
                   {"2 camera topics", "--image-topic", "/thermal/image (sensor_msgs/Image)", "/rgb/image"});
  SequenceOptions opt;
  opt.image_topic = "/rgb/image";
  auto seq = openSequence(ref.path, opt);
  ASSERT_EQ(seq->frames().size(), 5u);
  const LoadedImage li = seq->loadFrame(4);
  ASSERT_TRUE(li.ok()) << li.error;
  EXPECT_EQ(li.bit_depth, 8);
  EXPECT_TRUE(sameImage(li.image, pattern8(4)));
}

TEST(RosbagSequence, WrongTypeAndMissingTopicErrors) {
  TempDir dir;
  const ThermalBag ref(dir.file("thermal.bag"));
  SequenceOptions opt;
  opt.image_topic = "/imu0";
  expectInputError([&] { openSequence(ref.path, opt); },
                   {"topic /imu0 has message type sensor_msgs/Imu", "expected sensor_msgs/", "/thermal/image"});
  opt = {};
  opt.imu_topic = "/camera/temperature";
  expectInputError([&] { openSequence(ref.path, opt); },
                   {"/camera/temperature has message type sensor_msgs/Temperature", "expected sensor_msgs/Imu"});
  opt = {};
  opt.imu_topic = "/imu1";
  expectInputError([&] { openSequence(ref.path, opt); }, {"no topic /imu1", "/imu0 (sensor_msgs/Imu)"});
}

TEST(RosbagSequence, NoImuTopicAndNotABag) {
  TempDir dir;
  {
    rosbag::Bag bag(dir.file("cam_only.bag"), rosbag::bagmode::Write);
    bag.write("/cam", rosTime(kBagT0), imageMsg(pattern8(0), kBagT0));
  }
  expectInputError([&] { openSequence(dir.file("cam_only.bag")); }, {"no sensor_msgs/Imu topic", "/cam"});
  test::writeText(dir.file("fake.bag"), "not a bag\n");
  expectInputError([&] { openSequence(dir.file("fake.bag")); }, {"fake.bag", "not a readable ROS1 bag"});
  expectInputError([&] { openSequence(dir.file("missing.bag")); }, {"missing.bag", "no such"});
  test::writeText(dir.file("notes.txt"), "hello\n");
  expectInputError([&] { openSequence(dir.file("notes.txt")); }, {"neither"});
}

TEST(RosbagSequence, ZeroStampUsesBagTimeAndOrderIsByStamp) {
  TempDir dir;
  const std::string path = dir.file("stamps.bag");
  {
    rosbag::Bag bag(path, rosbag::bagmode::Write);
    for (int i = 0; i < 10; ++i) bag.write("/imu", rosTime(kBagT0 + i * 5 * kBagMs), imuMsg(kBagT0 + i * 5 * kBagMs, i));
    // Recorded out of header order (bag times increasing), one with header.stamp 0.
    bag.write("/cam", rosTime(kBagT0 + 10 * kBagMs), imageMsg(pattern8(1), kBagT0 + 20 * kBagMs));
    bag.write("/cam", rosTime(kBagT0 + 11 * kBagMs), imageMsg(pattern8(0), kBagT0 + 5 * kBagMs));
    sensor_msgs::Image zero = imageMsg(pattern8(2), 0);
    bag.write("/cam", rosTime(kBagT0 + 30 * kBagMs), zero);
    bag.write("/cam", rosTime(kBagT0 + 31 * kBagMs), imageMsg(pattern8(3), kBagT0 + 30 * kBagMs));  // repeats frame 2's time
  }
  auto seq = openSequence(path);
  const auto& rb = dynamic_cast<const RosbagSequence&>(*seq);
  ASSERT_EQ(seq->frames().size(), 3u);
  EXPECT_EQ(seq->frames()[0].t, kBagT0 + 5 * kBagMs);
  EXPECT_EQ(seq->frames()[1].t, kBagT0 + 20 * kBagMs);
  EXPECT_EQ(seq->frames()[2].t, kBagT0 + 30 * kBagMs);
  EXPECT_TRUE(sameImage(seq->loadFrame(0).image, pattern8(0)));
  EXPECT_TRUE(sameImage(seq->loadFrame(1).image, pattern8(1)));
  EXPECT_TRUE(sameImage(seq->loadFrame(2).image, pattern8(2)));  // the first of the repeated time
  EXPECT_EQ(rb.stats().image_zero_stamp, 1u);
  EXPECT_EQ(rb.stats().image_duplicates, 1u);
}

TEST(RosbagSequence, CompressedPng16AndBadMessagesDoNotThrow) {
  TempDir dir;
  const std::string path = dir.file("compressed.bag");
  {
    rosbag::Bag bag(path, rosbag::bagmode::Write);
    for (int i = 0; i < 4; ++i) bag.write("/imu", rosTime(kBagT0 + i * 10 * kBagMs), imuMsg(kBagT0 + i * 10 * kBagMs, i));
    for (int k = 0; k < 3; ++k) {
      sensor_msgs::CompressedImage m;
      m.header.stamp = rosTime(kBagT0 + k * 10 * kBagMs);
      m.format = "mono16; png compressed";
      if (k == 1) {
        m.data = {1, 2, 3, 4};  // corrupt payload
      } else {
        ASSERT_TRUE(cv::imencode(".png", pattern16(k), m.data));
      }
      bag.write("/thermal/compressed", m.header.stamp, m);
    }
  }
  auto seq = openSequence(path);
  ASSERT_EQ(seq->frames().size(), 3u);
  LoadedImage li = seq->loadFrame(0);
  ASSERT_TRUE(li.ok()) << li.error;
  EXPECT_TRUE(sameImage(li.image, pattern16(0)));
  li = seq->loadFrame(1);
  EXPECT_FALSE(li.ok());
  EXPECT_NE(li.error.find("compressed.bag:/thermal/compressed#1"), std::string::npos) << li.error;
  EXPECT_TRUE(sameImage(seq->loadFrame(2).image, pattern16(2)));
}

TEST(RosbagSequence, CalibrationFoundNextToTheBag) {
  TempDir dir;
  const ThermalBag ref(dir.file("run1.bag"));
  test::writeText(dir.file("camchain-imucam-run.yaml"), "cam0: {}\n");
  test::writeText(dir.file("imu.yaml"), "imu0: {}\n");
  CalibrationFiles c = openSequence(ref.path)->calibrationFiles();
  EXPECT_EQ(c.camchain, dir.file("camchain-imucam-run.yaml"));
  EXPECT_EQ(c.imu_yaml, dir.file("imu.yaml"));
  // A folder named like the bag takes precedence.
  test::writeText(dir.file("run1/camchain.yaml"), "cam0: {}\n");
  c = calibrationFilesFor(ref.path);
  EXPECT_EQ(c.camchain, dir.file("run1/camchain.yaml"));
}

TEST(RosbagInfo, TopicsTypesCountsRates) {
  TempDir dir;
  const ThermalBag ref(dir.file("thermal.bag"));
  const BagInfo info = readBagInfo(ref.path);
  EXPECT_EQ(info.messages, 50u + 5u + 5u);
  ASSERT_EQ(info.topics.size(), 3u);
  EXPECT_EQ(info.topics[0].topic, "/camera/temperature");
  EXPECT_EQ(info.topics[0].datatype, "sensor_msgs/Temperature");
  EXPECT_EQ(info.topics[1].topic, "/imu0");
  EXPECT_EQ(info.topics[1].messages, 50u);
  EXPECT_NEAR(info.topics[1].rate_hz, 200.0, 1e-6);
  EXPECT_EQ(info.topics[2].topic, "/thermal/image");
  EXPECT_EQ(info.topics[2].datatype, "sensor_msgs/Image");
  EXPECT_EQ(info.topics[2].messages, 5u);
  EXPECT_EQ(info.topics[2].image_format, "20x12 mono16");
  EXPECT_NEAR(info.topics[2].rate_hz, 20.0, 1.0);  // bag times jitter by 1 ms on frame 3
}

// A small EuRoC folder with 16-bit frames, IMU with awkward doubles and ground truth.
void writeEuroc(const fs::path& root, int bits) {
  const fs::path cam = root / "mav0" / "cam0", imu = root / "mav0" / "imu0";
  fs::create_directories(cam / "data");
  fs::create_directories(imu);
  std::string csv = "#timestamp [ns],filename\n";
  for (int k = 0; k < 6; ++k) {
    const Timestamp t = kBagT0 + 50 * kBagMs * k;
    const std::string name = std::to_string(t) + ".png";
    ASSERT_TRUE(cv::imwrite((cam / "data" / name).string(), bits == 16 ? pattern16(k, 33, 17) : pattern8(k, 33, 17)));
    csv += std::to_string(t) + "," + name + "\n";
  }
  test::writeText((cam / "data.csv").string(), csv);
  std::mt19937 rng(7);
  std::normal_distribution<double> n(0.0, 1.0);
  std::string icsv = "#timestamp [ns],w_x,w_y,w_z,a_x,a_y,a_z\n";
  for (int i = 0; i < 60; ++i) {
    char row[512];
    std::snprintf(row, sizeof row, "%lld,%.17g,%.17g,%.17g,%.17g,%.17g,%.17g\n",
                  static_cast<long long>(kBagT0 - 10 * kBagMs + 5 * kBagMs * i), n(rng), n(rng) * 1e-5, n(rng) / 3.0,
                  9.81 + n(rng), n(rng) * 1e2, -n(rng));  // within the absurd-value limits
    icsv += row;
  }
  test::writeText((imu / "data.csv").string(), icsv);
  std::string gt = "#timestamp,p_x,p_y,p_z,q_w,q_x,q_y,q_z\n";
  for (int i = 0; i < 20; ++i) {
    const double a = 0.05 * i;
    char row[512];
    std::snprintf(row, sizeof row, "%lld,%.17g,%.17g,%.17g,%.17g,0,0,%.17g\n",
                  static_cast<long long>(kBagT0 + 10 * kBagMs * i), std::cos(a), std::sin(a), 0.1 * a, std::cos(a / 2),
                  std::sin(a / 2));
    gt += row;
  }
  test::writeText((root / "mav0" / "state_groundtruth_estimate0" / "data.csv").string(), gt);
  test::writeText((root / "camchain.yaml").string(), "cam0:\n  camera_model: pinhole\n");
}

void expectSameSequence(const Sequence& a, const Sequence& b, bool compare_gt) {
  ASSERT_EQ(a.imu().size(), b.imu().size());
  for (std::size_t i = 0; i < a.imu().size(); ++i) {
    EXPECT_EQ(a.imu()[i].t, b.imu()[i].t);
    EXPECT_EQ(a.imu()[i].gyro, b.imu()[i].gyro) << i;
    EXPECT_EQ(a.imu()[i].accel, b.imu()[i].accel) << i;
  }
  ASSERT_EQ(a.frames().size(), b.frames().size());
  for (std::size_t i = 0; i < a.frames().size(); ++i) {
    EXPECT_EQ(a.frames()[i].t, b.frames()[i].t);
    EXPECT_EQ(a.frames()[i].t_file, b.frames()[i].t_file);
    const LoadedImage ia = a.loadFrame(i), ib = b.loadFrame(i);
    ASSERT_TRUE(ia.ok() && ib.ok()) << ia.error << ib.error;
    EXPECT_TRUE(sameImage(ia.image, ib.image)) << "frame " << i;
  }
  if (!compare_gt) return;
  ASSERT_EQ(a.groundTruth().size(), b.groundTruth().size());
  for (std::size_t i = 0; i < a.groundTruth().size(); ++i) {
    EXPECT_EQ(a.groundTruth()[i].t, b.groundTruth()[i].t);
    EXPECT_EQ(a.groundTruth()[i].T_w_b.t, b.groundTruth()[i].T_w_b.t);
    EXPECT_EQ(a.groundTruth()[i].T_w_b.q.coeffs(), b.groundTruth()[i].T_w_b.q.coeffs());
  }
}

TEST(Convert, EurocToBagToEurocIsIdentical) {
  for (int bits : {16, 8}) {
    TempDir dir;
    const fs::path src = dir.path() / ("src" + std::to_string(bits));
    writeEuroc(src, bits);
    auto folder = openSequence(src.string());
    ASSERT_EQ(folder->kind(), "euroc");
    ASSERT_EQ(folder->frames().size(), 6u);

    const std::string bag = dir.file("seq.bag");
    std::size_t last_progress = 0;
    const ConvertStats to_bag =
        writeSequenceToBag(*folder, bag, {}, [&](std::size_t done, std::size_t total) { last_progress = done; });
    EXPECT_EQ(to_bag.frames_written, 6u);
    EXPECT_EQ(to_bag.imu_written, 60u);
    EXPECT_EQ(last_progress, 6u);

    auto from_bag = openSequence(bag);
    const auto& rb = dynamic_cast<const RosbagSequence&>(*from_bag);
    EXPECT_EQ(rb.imageTopic(), "/cam0/image_raw");
    EXPECT_EQ(rb.imuTopic(), "/imu0");
    expectSameSequence(*folder, *from_bag, false);
    EXPECT_EQ(from_bag->loadFrame(0).bit_depth, bits);

    const fs::path out = dir.path() / "back";
    const ConvertStats to_folder = writeSequenceToEuroc(*from_bag, out.string());
    EXPECT_EQ(to_folder.frames_written, 6u);
    auto back = openSequence(out.string());
    expectSameSequence(*folder, *back, false);
    // Calibration next to the bag? None here (the yaml is in src/): nothing copied.
    EXPECT_TRUE(to_folder.calibration_copied.empty());

    // Folder -> folder keeps ground truth and copies the Kalibr file.
    const fs::path copy = dir.path() / "copy";
    const ConvertStats to_copy = writeSequenceToEuroc(*folder, copy.string());
    EXPECT_EQ(to_copy.ground_truth_written, 20u);
    EXPECT_TRUE(fs::exists(copy / "camchain.yaml"));
    auto copied = openSequence(copy.string());
    expectSameSequence(*folder, *copied, true);
    // Refuses to overwrite.
    expectInputError([&] { writeSequenceToEuroc(*folder, copy.string()); }, {"already exists"});
  }
}

#else

TEST(RosbagSequence, BuiltWithoutSupportSaysSo) {
  TempDir dir;
  test::writeText(dir.file("x.bag"), "#ROSBAG V2.0\n");
  EXPECT_FALSE(rosbagSupported());
  expectInputError([&] { openSequence(dir.file("x.bag")); }, {"built without ROS bag support"});
}

#endif

}  // namespace
}  // namespace tptio
