// Bad input through the binary (issue 8): every case gives a message naming the file, line or
// field, exit code 0 (warned, the run goes on) or 2 (InputError), never a signal; frames that are
// skipped keep the trajectory going; SIGINT/SIGTERM flush the outputs and exit with 130.
// Each test changes its own copy of the tiny simulated sequence (tiny_dataset.h).
#include <gtest/gtest.h>
#include <fcntl.h>
#include <signal.h>
#include <spawn.h>
#include <sys/wait.h>

#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

#include <algorithm>
#include <cmath>
#include <thread>

#include "tiny_dataset.h"

#ifdef TPTIO_HAVE_ROSBAG
#include <rosbag/bag.h>
#include <sensor_msgs/Image.h>
#include <sensor_msgs/Imu.h>
#include <sensor_msgs/Temperature.h>
#endif

extern char** environ;

namespace tptio::apptest {
namespace {

// `tptio -q run DATA --out OUT EXTRA`: never a signal, exit code 0 or 2 only.
CommandResult runOn(const fs::path& data, const fs::path& out, const std::string& extra = "") {
  CommandResult r = tptio("-q run " + quoted(data) + " --out " + quoted(out) + " " + extra);
  EXPECT_EQ(r.signal, 0) << r.output;
  EXPECT_TRUE(r.rc == 0 || r.rc == 2) << "exit code " << r.rc << "\n" << r.output;
  return r;
}

void expectMentions(const CommandResult& r, const std::vector<std::string>& parts) {
  for (const auto& p : parts) EXPECT_NE(r.output.find(p), std::string::npos) << "'" << p << "' not in:\n" << r.output;
}

fs::path camCsv(const fs::path& data) { return data / "mav0" / "cam0" / "data.csv"; }
fs::path imuCsv(const fs::path& data) { return data / "mav0" / "imu0" / "data.csv"; }
fs::path framePath(const fs::path& data, int k) {
  const auto lines = readLines(camCsv(data));
  const std::string& row = lines.at(static_cast<std::size_t>(k) + 1);
  return data / "mav0" / "cam0" / "data" / row.substr(row.find(',') + 1);
}
long long rowTime(const std::string& row) { return std::stoll(row.substr(0, row.find(','))); }

// Pose times (ns) of OUT/trajectory_tum.txt; every line complete.
std::vector<long long> poseTimes(const fs::path& out) {
  std::vector<long long> t;
  for (const auto& l : tumPoseLines(out / "trajectory_tum.txt")) {
    EXPECT_EQ(fieldCount(l), 8) << l;
    t.push_back(std::llround(std::stod(l.substr(0, l.find(' '))) * 1e9));
  }
  return t;
}
// The run went on past frame k: it has poses after that frame's time.
void expectPosesAfterFrame(const fs::path& data, const fs::path& out, int k) {
  const long long tk = rowTime(readLines(camCsv(data)).at(static_cast<std::size_t>(k) + 1));
  const auto t = poseTimes(out);
  ASSERT_FALSE(t.empty());
  EXPECT_GT(std::count_if(t.begin(), t.end(), [&](long long x) { return x > tk; }), 10);
  EXPECT_GT(std::count_if(t.begin(), t.end(), [&](long long x) { return x < tk; }), 3);
}
long timingRows(const fs::path& out) { return static_cast<long>(readLines(out / "timing.csv").size()) - 1; }
long frameCount(const fs::path& data) { return static_cast<long>(readLines(camCsv(data)).size()) - 1; }

void truncateFile(const fs::path& p, double keep) {
  const std::string bytes = readFile(p);
  writeFile(p, bytes.substr(0, static_cast<std::size_t>(keep * static_cast<double>(bytes.size()))));
}

// Rewrites every frame as `ext` (".tif"), optionally converted to 8 bit, and the csv to match.
void rewriteFrames(const fs::path& data, const std::string& ext, bool to8bit) {
  auto lines = readLines(camCsv(data));
  for (std::size_t i = 1; i < lines.size(); ++i) {
    const std::string name = lines[i].substr(lines[i].find(',') + 1);
    const fs::path from = data / "mav0" / "cam0" / "data" / name;
    cv::Mat img = cv::imread(from.string(), cv::IMREAD_UNCHANGED);
    ASSERT_FALSE(img.empty()) << from;
    if (to8bit && img.depth() == CV_16U) img.convertTo(img, CV_8U, 1.0 / 256.0);
    const fs::path to = fs::path(from).replace_extension(ext);
    ASSERT_TRUE(cv::imwrite(to.string(), img)) << to;
    if (to != from) fs::remove(from);
    lines[i] = lines[i].substr(0, lines[i].find(',') + 1) + to.filename().string();
  }
  writeLines(camCsv(data), lines);
}

TEST(BadInput, MissingFiles) {
  TestDir dir;
  CommandResult r = runOn(dir / "no_such_dataset", dir / "out");
  EXPECT_EQ(r.rc, 2);
  expectMentions(r, {(dir / "no_such_dataset").string()});

  const fs::path data = copyTinyDataset(dir);
  for (const fs::path& f : {camCsv(data), imuCsv(data), data / "camchain.yaml"}) {
    fs::rename(f, f.string() + ".away");
    r = runOn(data, dir / "out");
    EXPECT_EQ(r.rc, 2) << f;
    expectMentions(r, {f == data / "camchain.yaml" ? "no camera calibration" : f.string()});
    fs::rename(f.string() + ".away", f);
  }
  for (const std::string opt : {"--calib", "--imu", "--config"}) {
    r = runOn(data, dir / "out", opt + " " + quoted(dir / "missing.yaml"));
    EXPECT_EQ(r.rc, 2) << opt;
    expectMentions(r, {(dir / "missing.yaml").string()});
  }
  // An image named in the csv that is not there: that row is skipped, the run goes on.
  fs::remove(framePath(data, 40));
  r = runOn(data, dir / "out");
  EXPECT_EQ(r.rc, 0);
  expectMentions(r, {camCsv(data).string() + ":42:", "image file missing"});
  EXPECT_EQ(timingRows(dir / "out"), frameCount(data) - 1);
  expectPosesAfterFrame(data, dir / "out", 40);
}

// Zero-byte frame 30 and frame 45 cut to a third: both skipped with a warning naming the file.
void checkCorruptFrames(const std::string& ext) {
  TestDir dir;
  const fs::path data = copyTinyDataset(dir);
  if (ext != ".png") rewriteFrames(data, ext, false);
  const fs::path empty = framePath(data, 30), cut = framePath(data, 45);
  writeFile(empty, "");
  truncateFile(cut, 0.33);
  const CommandResult r = runOn(data, dir / "out");
  EXPECT_EQ(r.rc, 0);
  expectMentions(r, {empty.string() + ": image file is empty", cut.string() + ": cannot decode"});
  EXPECT_EQ(timingRows(dir / "out"), frameCount(data) - 2);
  expectPosesAfterFrame(data, dir / "out", 45);
}
TEST(BadInput, ZeroByteAndTruncatedPng) { checkCorruptFrames(".png"); }
TEST(BadInput, ZeroByteAndTruncatedTiff) { checkCorruptFrames(".tif"); }

TEST(BadInput, EightBitFramesWhereSixteenBitAreExpectedAndTheReverse) {
  TestDir dir;
  const fs::path data = copyTinyDataset(dir);
  // One 8-bit frame in a 16-bit sequence: skipped, named.
  const fs::path f40 = framePath(data, 40);
  cv::Mat img16 = cv::imread(f40.string(), cv::IMREAD_UNCHANGED), img8;
  img16.convertTo(img8, CV_8U, 1.0 / 256.0);
  cv::imwrite(f40.string(), img8);
  CommandResult r = runOn(data, dir / "out");
  EXPECT_EQ(r.rc, 0);
  expectMentions(r, {f40.string() + ": 8-bit, expected 16-bit"});
  EXPECT_EQ(timingRows(dir / "out"), frameCount(data) - 1);

  // An 8-bit sequence for the 16-bit radiometric frontend: a warning, the run works; one 16-bit
  // frame in it is skipped.
  rewriteFrames(data, ".png", true);
  cv::imwrite(f40.string(), img16);
  r = runOn(data, dir / "out8");
  EXPECT_EQ(r.rc, 0);
  expectMentions(r, {"8-bit images; the radiometric frontend is made for 16-bit", f40.string() + ": 16-bit, expected 8-bit"});
  expectPosesAfterFrame(data, dir / "out8", 40);
}

TEST(BadInput, SixteenBitFramesForTheEightBitBaseline) {
  TestDir dir;
  const CommandResult r = runOn(tinyDataset(), dir / "out", "--frontend opencv-lk");
  EXPECT_EQ(r.rc, 0);
  EXPECT_EQ(timingRows(dir / "out"), frameCount(tinyDataset()));
}

TEST(BadInput, SignedSixteenBitPixelsAreNamed) {
  TestDir dir;
  const fs::path data = copyTinyDataset(dir);
  rewriteFrames(data, ".tif", false);
  auto toSigned = [](const fs::path& p) {
    cv::Mat img = cv::imread(p.string(), cv::IMREAD_UNCHANGED), s16;
    img.convertTo(s16, CV_16S, 1.0, -32768.0);
    ASSERT_TRUE(cv::imwrite(p.string(), s16)) << p;
  };
  // One signed frame: skipped, named.
  const fs::path f40 = framePath(data, 40);
  toSigned(f40);
  CommandResult r = runOn(data, dir / "out");
  EXPECT_EQ(r.rc, 0);
  expectMentions(r, {f40.string() + ": 1-channel signed 16-bit pixels"});
  EXPECT_EQ(timingRows(dir / "out"), frameCount(data) - 1);
  // A signed sequence: bad input at once.
  toSigned(framePath(data, 0));
  r = runOn(data, dir / "out");
  EXPECT_EQ(r.rc, 2);
  expectMentions(r, {framePath(data, 0).string() + ": 1-channel signed 16-bit pixels (expected"});
}

TEST(BadInput, ResolutionDifferentFromTheCalibration) {
  TestDir dir;
  const fs::path data = copyTinyDataset(dir);
  const fs::path camchain = data / "camchain.yaml";
  const std::string good = readFile(camchain);
  std::string bad = good;
  const std::string res = "resolution: [160, 128]";
  ASSERT_NE(bad.find(res), std::string::npos) << bad;
  bad.replace(bad.find(res), res.size(), "resolution: [320, 256]");
  writeFile(camchain, bad);
  CommandResult r = runOn(data, dir / "out");
  EXPECT_EQ(r.rc, 2);
  expectMentions(r, {framePath(data, 0).string(), "160x128", "320x256", camchain.string(), "resolution"});

  // One frame of another size: skipped, named.
  writeFile(camchain, good);
  const fs::path f40 = framePath(data, 40);
  cv::Mat img = cv::imread(f40.string(), cv::IMREAD_UNCHANGED);
  cv::resize(img, img, cv::Size(80, 64));
  cv::imwrite(f40.string(), img);
  r = runOn(data, dir / "out");
  EXPECT_EQ(r.rc, 0);
  expectMentions(r, {f40.string() + ": image is 80x64, expected 160x128"});
  expectPosesAfterFrame(data, dir / "out", 40);
}

TEST(BadInput, NonMonotonicAndDuplicateTimestamps) {
  TestDir dir;
  const fs::path data = copyTinyDataset(dir);
  for (const fs::path& csv : {camCsv(data), imuCsv(data)}) {
    auto lines = readLines(csv);
    const std::size_t k = csv == camCsv(data) ? 20 : 300;   // data row k is file line k + 1
    std::swap(lines[k + 10], lines[k + 11]);                  // line k + 12 goes back in time
    lines.insert(lines.begin() + static_cast<long>(k) + 1, lines[k]);  // line k + 2 repeats line k + 1
    writeLines(csv, lines);
  }
  const CommandResult r = runOn(data, dir / "out");
  EXPECT_EQ(r.rc, 0);
  expectMentions(r, {camCsv(data).string() + ":22: duplicate timestamp", camCsv(data).string() + ":33: timestamp",
                     "is earlier than the previous row's", imuCsv(data).string() + ":302: duplicate timestamp",
                     imuCsv(data).string() + ":313: timestamp"});
  EXPECT_EQ(timingRows(dir / "out"), frameCount(data) - 2);
  expectPosesAfterFrame(data, dir / "out", 40);
}

TEST(BadInput, ImuGapOverATenthOfASecond) {
  TestDir dir;
  const fs::path data = copyTinyDataset(dir);
  auto lines = readLines(imuCsv(data));
  const long long t0 = rowTime(lines[1]);
  // 0.3 s without IMU samples, while walking (2.2 .. 2.5 s).
  lines.erase(std::remove_if(lines.begin() + 1, lines.end(),
                             [&](const std::string& l) {
                               const long long t = rowTime(l) - t0;
                               return t > 2'200'000'000LL && t < 2'500'000'000LL;
                             }),
              lines.end());
  writeLines(imuCsv(data), lines);
  const CommandResult r = runOn(data, dir / "out");
  EXPECT_EQ(r.rc, 0);
  expectMentions(r, {data.string() + ": IMU gap of 0.30", "after t = 1600000002.20"});
  EXPECT_EQ(timingRows(dir / "out"), frameCount(data));
  expectPosesAfterFrame(data, dir / "out", 75);  // the estimate goes on past the gap (2.5 s)
}

TEST(BadInput, NanInfAndAbsurdImuValues) {
  TestDir dir;
  const fs::path data = copyTinyDataset(dir);
  auto lines = readLines(imuCsv(data));
  auto setField = [&](std::size_t line_no, int field, const std::string& value) {
    std::string& l = lines[line_no - 1];
    std::size_t b = 0;
    for (int i = 0; i < field; ++i) b = l.find(',', b) + 1;
    const std::size_t e = l.find(',', b);
    l.replace(b, (e == std::string::npos ? l.size() : e) - b, value);
  };
  setField(100, 1, "nan");
  setField(200, 6, "inf");
  setField(300, 2, "1e9");
  setField(400, 4, "-5e7");
  writeLines(imuCsv(data), lines);
  CommandResult r = runOn(data, dir / "out");
  EXPECT_EQ(r.rc, 0);
  const std::string f = imuCsv(data).string();
  expectMentions(r, {f + ":100: w_x is NaN/inf", f + ":200: a_z is NaN/inf", f + ":300: w_y = ", "rad/s is beyond",
                     f + ":400: a_x = "});
  expectPosesAfterFrame(data, dir / "out", 80);

  // No usable sample at all: bad input.
  for (std::size_t i = 2; i <= lines.size(); ++i) setField(i, 3, "nan");
  writeLines(imuCsv(data), lines);
  r = runOn(data, dir / "out");
  EXPECT_EQ(r.rc, 2);
  expectMentions(r, {f + ": no usable IMU sample"});
}

TEST(BadInput, CameraDataWithoutImuOverlap) {
  TestDir dir;
  const fs::path data = copyTinyDataset(dir);
  auto lines = readLines(imuCsv(data));
  for (std::size_t i = 1; i < lines.size(); ++i)
    lines[i] = std::to_string(rowTime(lines[i]) + 100'000'000'000LL) + lines[i].substr(lines[i].find(','));
  writeLines(imuCsv(data), lines);
  const CommandResult r = runOn(data, dir / "out");
  EXPECT_EQ(r.rc, 2);
  expectMentions(r, {data.string() + ": camera frames (", "do not overlap in time", "timeshift_cam_imu"});
}

TEST(BadInput, MalformedCalibrationYaml) {
  TestDir dir;
  const fs::path data = copyTinyDataset(dir);
  const auto camchain = readLines(data / "camchain.yaml");
  // Drops the field `key` (and its continuation lines) of a yaml text.
  auto without = [](const std::vector<std::string>& lines, const std::string& key, const std::string& indent) {
    std::vector<std::string> out;
    bool dropping = false;
    for (const auto& l : lines) {
      if (l.rfind(indent + key + ":", 0) == 0) {
        dropping = true;
        continue;
      }
      if (dropping && l.rfind(indent + "- ", 0) == 0) continue;
      dropping = false;
      out.push_back(l);
    }
    return out;
  };
  const fs::path bad = dir / "bad.yaml";
  for (const std::string field :
       {"T_cam_imu", "camera_model", "distortion_coeffs", "distortion_model", "intrinsics", "resolution"}) {
    const auto lines = without(camchain, field, "  ");
    ASSERT_LT(lines.size(), camchain.size()) << field;
    writeLines(bad, lines);
    const CommandResult r = runOn(data, dir / "out", "--calib " + quoted(bad));
    EXPECT_EQ(r.rc, 2) << field;
    expectMentions(r, {bad.string() + ": cam0." + field + ": missing"});
  }
  const auto imu = readLines(data / "imu.yaml");
  for (const std::string field : {"accelerometer_noise_density", "accelerometer_random_walk", "gyroscope_noise_density",
                                  "gyroscope_random_walk", "update_rate"}) {
    const auto lines = without(imu, field, "");
    ASSERT_LT(lines.size(), imu.size()) << field;
    writeLines(bad, lines);
    const CommandResult r = runOn(data, dir / "out", "--imu " + quoted(bad));
    EXPECT_EQ(r.rc, 2) << field;
    expectMentions(r, {bad.string() + ":", field + ": missing"});
  }
  // A syntax error names the line; a malformed value names line and field.
  auto lines = camchain;
  for (auto& l : lines)
    if (l.rfind("  intrinsics:", 0) == 0) l = "  intrinsics: [147.3, 147.3, 80.3";
  writeLines(bad, lines);
  CommandResult r = runOn(data, dir / "out", "--calib " + quoted(bad));
  EXPECT_EQ(r.rc, 2);
  expectMentions(r, {bad.string() + ":", "YAML syntax error"});
  for (auto& l : lines)
    if (l.rfind("  intrinsics:", 0) == 0) l = "  intrinsics: [147.3, fu, 80.3, 63.0]";
  writeLines(bad, lines);
  r = runOn(data, dir / "out", "--calib " + quoted(bad));
  EXPECT_EQ(r.rc, 2);
  expectMentions(r, {bad.string() + ":", "cam0.intrinsics"});
}

#ifdef TPTIO_HAVE_ROSBAG
ros::Time rosTime(long long ns) {
  ros::Time t;
  t.fromNSec(static_cast<std::uint64_t>(ns));
  return t;
}

TEST(BadInput, BagWithWrongMessageTypes) {
  TestDir dir;
  const fs::path bag = dir / "tiny.bag";
  CommandResult r = tptio("-q convert " + quoted(tinyDataset()) + " " + quoted(bag));
  ASSERT_EQ(r.rc, 0) << r.output;
  // Topics named with the other sensor's type.
  r = runOn(bag, dir / "out", "--imu-topic /cam0/image_raw");
  EXPECT_EQ(r.rc, 2);
  expectMentions(r, {bag.string(), "/cam0/image_raw has message type sensor_msgs/Image", "expected sensor_msgs/Imu"});
  r = runOn(bag, dir / "out", "--image-topic /imu0");
  EXPECT_EQ(r.rc, 2);
  expectMentions(r, {bag.string(), "/imu0 has message type sensor_msgs/Imu"});

  // A camera topic holding temperatures, and one whose messages change type half-way.
  const long long t0 = 1'600'000'000'000'000'000LL;
  sensor_msgs::Imu imu;
  imu.linear_acceleration.z = 9.81;
  sensor_msgs::Temperature temp;
  temp.temperature = 30;
  sensor_msgs::Image image;
  image.width = 160;
  image.height = 128;
  image.encoding = "mono16";
  image.step = 320;
  image.data.assign(320 * 128, 7);
  const fs::path temps = dir / "temps.bag", mixed = dir / "mixed.bag";
  {
    rosbag::Bag a(temps.string(), rosbag::bagmode::Write), b(mixed.string(), rosbag::bagmode::Write);
    for (int i = 0; i < 200; ++i) {
      const long long t = t0 + i * 5'000'000LL;
      imu.header.stamp = rosTime(t);
      a.write("/imu0", rosTime(t), imu);
      b.write("/imu0", rosTime(t), imu);
      if (i % 6 == 0) {
        temp.header.stamp = image.header.stamp = rosTime(t);
        a.write("/cam0/image_raw", rosTime(t), temp);
        if (i < 100)
          b.write("/cam0/image_raw", rosTime(t), image);
        else
          b.write("/cam0/image_raw", rosTime(t), temp);
      }
    }
  }
  r = runOn(temps, dir / "out");
  EXPECT_EQ(r.rc, 2);
  expectMentions(r, {temps.string(), "no sensor_msgs/CompressedImage or sensor_msgs/Image topic",
                     "/cam0/image_raw (sensor_msgs/Temperature)"});
  // rosbag files every message of a topic under its first connection's type, so the
  // temperatures claim to be sensor_msgs/Image: each fails to deserialize and is skipped.
  r = runOn(mixed, dir / "out", "--calib " + quoted(tinyDataset() / "camchain.yaml"));
  EXPECT_EQ(r.rc, 0);
  expectMentions(r, {mixed.string() + ":/cam0/image_raw#17: cannot deserialize the message as sensor_msgs/Image",
                     "wrong message type", "17 skipped"});
}
#endif

// A failure in the middle of a run (here the video encoder dies after ~30 frames, as on a full
// disk) ends it with exit code 2 and a message; the trajectory keeps the lines written before.
// In real-time mode the failure happens in the backend thread.
TEST(BadInput, FailureMidRunKeepsTheTrajectoryWrittenSoFar) {
  TestDir dir;
  const fs::path bin = dir / "bin";
  fs::create_directories(bin);
  // Lists no encoders; as the encoder, reads 40 frames of 320x256 BGR, then fails.
  writeFile(bin / "ffmpeg", "#!/bin/sh\ncase \"$*\" in *-encoders*) exit 0;; esac\n"
                            "head -c 9830400 > /dev/null\necho 'ffmpeg: No space left on device' >&2\nexit 1\n");
  fs::permissions(bin / "ffmpeg", fs::perms::owner_all);
  for (const std::string mode : {"", "--realtime"}) {
    const fs::path out = dir / ("out" + mode);
    const CommandResult r = runCommand("env PATH=" + bin.string() + ":/usr/bin:/bin " + quoted(TPTIO_BINARY) +
                                       " -q run " + quoted(tinyDataset()) + " --out " + quoted(out) + " --video " +
                                       mode);
    EXPECT_EQ(r.signal, 0) << mode << "\n" << r.output;
    EXPECT_EQ(r.rc, 2) << mode << "\n" << r.output;
    expectMentions(r, {(out / "tracks.mp4").string() + ": ffmpeg stopped accepting frames"});
    const std::string traj = readFile(out / "trajectory_tum.txt");
    ASSERT_FALSE(traj.empty()) << mode;
    EXPECT_EQ(traj.back(), '\n');
    const auto poses = poseTimes(out);  // complete lines only
    EXPECT_GE(poses.size(), 5u) << mode;
    const long rows = timingRows(out);
    EXPECT_GE(rows, 35) << mode;
    EXPECT_LT(rows, frameCount(tinyDataset())) << mode;
  }
}

// Starts `tptio -q run DATA --out OUT --realtime` (frames paced at their recorded rate), sends
// `sig` once the trajectory has a few poses, and returns the exit status.
int interruptRun(const fs::path& data, const fs::path& out, int sig) {
  const std::string log = (out.string() + ".log");
  std::vector<std::string> args = {TPTIO_BINARY, "-q", "run", data.string(), "--out", out.string(), "--realtime"};
  std::vector<char*> argv;
  for (auto& a : args) argv.push_back(a.data());
  argv.push_back(nullptr);
  posix_spawn_file_actions_t fa;
  posix_spawn_file_actions_init(&fa);
  posix_spawn_file_actions_addopen(&fa, 1, log.c_str(), O_WRONLY | O_CREAT | O_TRUNC, 0644);
  posix_spawn_file_actions_adddup2(&fa, 1, 2);
  pid_t pid = -1;
  const int rc = posix_spawn(&pid, TPTIO_BINARY, &fa, nullptr, argv.data(), environ);
  posix_spawn_file_actions_destroy(&fa);
  if (rc != 0) return -1000;
  const auto deadline = std::chrono::steady_clock::now() + std::chrono::seconds(30);
  int status = 0;
  bool exited = false;
  while (std::chrono::steady_clock::now() < deadline) {
    if (::waitpid(pid, &status, WNOHANG) == pid) {
      exited = true;
      break;
    }
    if (tumPoseLines(out / "trajectory_tum.txt").size() >= 5) break;
    std::this_thread::sleep_for(std::chrono::milliseconds(20));
  }
  if (!exited) {
    ::kill(pid, sig);
    ::waitpid(pid, &status, 0);
  }
  if (!WIFEXITED(status)) ADD_FAILURE() << "killed by signal " << WTERMSIG(status) << "\n" << readFile(log);
  return WIFEXITED(status) ? WEXITSTATUS(status) : -WTERMSIG(status);
}

TEST(Signals, SigintAndSigtermFlushTheOutputsAndExit130) {
  TestDir dir;
  for (const int sig : {SIGINT, SIGTERM}) {
    const fs::path out = dir / ("out_" + std::to_string(sig));
    EXPECT_EQ(interruptRun(tinyDataset(), out, sig), 130) << "signal " << sig << "\n" << readFile(out.string() + ".log");
    const std::string traj = readFile(out / "trajectory_tum.txt");
    ASSERT_FALSE(traj.empty());
    EXPECT_EQ(traj.back(), '\n');
    const auto poses = poseTimes(out);
    EXPECT_GE(poses.size(), 5u);
    // Stopped early (the real-time run takes 3 s), every csv line complete.
    const long rows = timingRows(out);
    EXPECT_LT(rows, frameCount(tinyDataset()));
    EXPECT_EQ(static_cast<long>(readLines(out / "frontend.csv").size()) - 1, rows);
    EXPECT_EQ(readFile(out / "timing.csv").back(), '\n');
    EXPECT_NE(readFile(out.string() + ".log").find("interrupted"), std::string::npos);
  }
}

}  // namespace
}  // namespace tptio::apptest
