// EuRoC/ASL dataset reader on a synthetic folder with injected faults, and on the real
// EuRoC excerpt when ../shared is present.
#include <gtest/gtest.h>

#include <algorithm>
#include <cstdint>
#include <filesystem>
#include <sstream>
#include <string>
#include <vector>

#include <opencv2/imgcodecs.hpp>

#include "test_util.h"
#include "tptio/core/error.h"
#include "tptio/data/dataset.h"
#include "tptio/data/dataset_info.h"
#include "tptio/data/rosbag_sequence.h"
#include "tptio/data/sequence.h"

namespace tptio {
namespace {

namespace fs = std::filesystem;
using test::TempDir;
using test::writeText;

constexpr Timestamp kT0 = 1403715273262142976LL;  // EuRoC-like epoch in ns
constexpr Timestamp kMs = 1000000LL;

cv::Mat syntheticImage(int k) {
  cv::Mat img(48, 64, CV_16UC1);
  for (int y = 0; y < img.rows; ++y)
    for (int x = 0; x < img.cols; ++x) img.at<std::uint16_t>(y, x) = static_cast<std::uint16_t>(20000 + 1000 * k + 64 * y + x);
  return img;
}

std::string name(Timestamp t) { return std::to_string(t) + ".png"; }

// Frames every 50 ms (k = 0..5, frame 3's image is never written); IMU at 200 Hz from
// -100 ms to +400 ms, with bad rows injected. Returns the root (the folder holding mav0).
struct SyntheticEuroc {
  fs::path root;
  std::vector<Timestamp> frame_t;   // accepted frames, in order
  std::size_t imu_rows = 0;         // accepted IMU rows
  fs::path corrupt_image;           // frame k = 5: exists but truncated

  explicit SyntheticEuroc(const fs::path& dir) : root(dir) {
    const fs::path cam = dir / "mav0" / "cam0";
    fs::create_directories(cam / "data");
    auto ft = [](int k) { return kT0 + 50 * kMs * k; };
    for (int k : {0, 1, 2, 4, 5}) {
      const fs::path p = cam / "data" / name(ft(k));
      EXPECT_TRUE(cv::imwrite(p.string(), syntheticImage(k)));
    }
    corrupt_image = cam / "data" / name(ft(5));
    fs::resize_file(corrupt_image, fs::file_size(corrupt_image) / 2);
    std::string csv = "#timestamp [ns],filename\n";                          // line 1
    csv += std::to_string(ft(0)) + "," + name(ft(0)) + "\n";                // 2
    csv += std::to_string(ft(1)) + "," + name(ft(1)) + "\r\n";              // 3 (CRLF)
    csv += std::to_string(ft(2)) + ", " + name(ft(2)) + "\n";               // 4 (space)
    csv += std::to_string(ft(2)) + "," + name(ft(2)) + "\n";                // 5 duplicate
    csv += std::to_string(ft(3)) + "," + name(ft(3)) + "\n";                // 6 missing file
    csv += std::to_string(ft(0) + 10 * kMs) + "," + name(ft(0)) + "\n";     // 7 out of order
    csv += "\n";                                                            // 8 blank
    csv += std::to_string(ft(4)) + "," + name(ft(4)) + "\n";                // 9
    csv += std::to_string(ft(5)) + "," + name(ft(5)) + "\n";                // 10 (corrupt image)
    csv += std::to_string(ft(5) + kMs) + "," + name(ft(5)) + ",extra\n";    // 11 wrong columns
    csv += "12x34," + name(ft(5)) + "\n";                                   // 12 unparsable
    writeText((cam / "data.csv").string(), csv);
    frame_t = {ft(0), ft(1), ft(2), ft(4), ft(5)};

    std::string imu = "#timestamp [ns],w_RS_S_x [rad s^-1],w_RS_S_y [rad s^-1],w_RS_S_z [rad s^-1],"
                      "a_RS_S_x [m s^-2],a_RS_S_y [m s^-2],a_RS_S_z [m s^-2]\n";
    auto row = [](Timestamp t, const std::string& wx = "0.01") {
      return std::to_string(t) + "," + wx + ",-0.02,0.03,9.81,0.1,-0.2\n";
    };
    for (int i = 0; i <= 100; ++i) {
      const Timestamp t = kT0 - 100 * kMs + 5 * kMs * i;
      imu += row(t, std::to_string(0.001 * i));
      ++imu_rows;
      if (i == 10) imu += row(t);                                      // duplicate
      if (i == 20) imu += row(t - 20 * kMs);                           // out of order
      if (i == 30) imu += row(t + kMs, "nan");                         // NaN
      if (i == 40) imu += row(t + kMs, "-inf");                        // inf
      if (i == 50) imu += std::to_string(t + kMs) + ",1,2,3,4,5\n";    // 6 columns
      if (i == 60) imu += row(t + kMs, "1.0.0");                       // unparsable
    }
    writeText((dir / "mav0" / "imu0" / "data.csv").string(), imu);
  }
};

TEST(EurocDataset, ReadsSyntheticFolderWithFaults) {
  TempDir tmp;
  const SyntheticEuroc syn(tmp.path());
  const EurocDataset ds(syn.root.string());

  ASSERT_EQ(ds.frames().size(), syn.frame_t.size());
  for (std::size_t i = 0; i < ds.frames().size(); ++i) {
    EXPECT_EQ(ds.frames()[i].t, syn.frame_t[i]);
    EXPECT_EQ(ds.frames()[i].t_file, syn.frame_t[i]);
  }
  EXPECT_EQ(ds.frames()[1].csv_line, 3);
  EXPECT_EQ(ds.frames()[3].csv_line, 9);

  const CsvStats& fs_ = ds.frameStats();
  EXPECT_EQ(fs_.rows, 5);
  EXPECT_EQ(fs_.duplicates, 1);
  EXPECT_EQ(fs_.missing_files, 1);
  EXPECT_EQ(fs_.out_of_order, 1);
  EXPECT_EQ(fs_.wrong_columns, 1);
  EXPECT_EQ(fs_.unparsable, 1);
  EXPECT_EQ(fs_.skipped(), 5);
  ASSERT_EQ(fs_.messages.size(), 5u);
  const std::string csv = (syn.root / "mav0" / "cam0" / "data.csv").string();
  EXPECT_EQ(fs_.messages[0].rfind(csv + ":5: duplicate timestamp", 0), 0u) << fs_.messages[0];
  EXPECT_NE(fs_.messages[1].find(csv + ":6: "), std::string::npos) << fs_.messages[1];
  EXPECT_NE(fs_.messages[1].find("image file missing"), std::string::npos) << fs_.messages[1];
  EXPECT_EQ(fs_.messages[2].rfind(csv + ":7: timestamp", 0), 0u) << fs_.messages[2];
  EXPECT_EQ(fs_.messages[3].rfind(csv + ":11: expected 2", 0), 0u) << fs_.messages[3];
  EXPECT_EQ(fs_.messages[4].rfind(csv + ":12: timestamp '12x34'", 0), 0u) << fs_.messages[4];

  const CsvStats& is = ds.imuStats();
  EXPECT_EQ(ds.imu().size(), syn.imu_rows);
  EXPECT_EQ(is.duplicates, 1);
  EXPECT_EQ(is.out_of_order, 1);
  EXPECT_EQ(is.non_finite, 2);
  EXPECT_EQ(is.wrong_columns, 1);
  EXPECT_EQ(is.unparsable, 1);
  EXPECT_EQ(is.summary(), "1 out of order, 1 duplicated, 1 wrong column count, 1 unparsable, 2 NaN/inf");
  for (std::size_t i = 0; i < ds.imu().size(); ++i) {
    EXPECT_EQ(ds.imu()[i].t, kT0 - 100 * kMs + 5 * kMs * static_cast<Timestamp>(i));
    EXPECT_DOUBLE_EQ(ds.imu()[i].gyro.x(), 0.001 * static_cast<double>(i));
  }
  EXPECT_DOUBLE_EQ(ds.imu()[3].accel.x(), 9.81);
  EXPECT_DOUBLE_EQ(ds.imu()[3].accel.z(), -0.2);
  EXPECT_DOUBLE_EQ(ds.imuRateHz(), 200.0);
  EXPECT_DOUBLE_EQ(ds.frameRateHz(), 20.0);
  EXPECT_EQ(ds.imuMaxGap(), 5 * kMs);
  EXPECT_FALSE(ds.hasGroundTruth());
  EXPECT_FALSE(ds.groundTruthStats().present);

  const TimeSpan is_span = ds.imuSpan(), fr_span = ds.frameSpan();
  EXPECT_EQ(is_span.begin, kT0 - 100 * kMs);
  EXPECT_EQ(is_span.end, kT0 + 400 * kMs);
  EXPECT_EQ(fr_span.begin, kT0);
  EXPECT_EQ(fr_span.end, kT0 + 250 * kMs);
  const TimeSpan ov = is_span.overlap(fr_span);
  EXPECT_FALSE(ov.empty);
  EXPECT_EQ(ov.begin, kT0);
  EXPECT_EQ(ov.end, kT0 + 250 * kMs);
  EXPECT_DOUBLE_EQ(ov.seconds(), 0.25);

  // One stream, time-ordered; at equal times the IMU sample precedes the image.
  const auto& st = ds.stream();
  ASSERT_EQ(st.size(), ds.imu().size() + ds.frames().size());
  std::size_t images = 0;
  for (std::size_t i = 0; i < st.size(); ++i) {
    const bool is_image = st[i].kind == Measurement::Kind::Image;
    images += is_image;
    EXPECT_EQ(st[i].t, is_image ? ds.frames()[st[i].index].t : ds.imu()[st[i].index].t);
    if (i > 0) {
      EXPECT_LE(st[i - 1].t, st[i].t);
      if (is_image) {
        EXPECT_EQ(st[i - 1].kind, Measurement::Kind::Imu);
        EXPECT_EQ(st[i - 1].t, st[i].t);  // frames fall on IMU samples here
      }
    }
  }
  EXPECT_EQ(images, 5u);
}

TEST(EurocDataset, ImagesAreLoadedLazilyWithDepthAndErrors) {
  TempDir tmp;
  const SyntheticEuroc syn(tmp.path());
  const EurocDataset ds(syn.root.string());

  const LoadedImage first = ds.loadFrame(0);
  ASSERT_TRUE(first.ok()) << first.error;
  EXPECT_EQ(first.image.type(), CV_16UC1);
  EXPECT_EQ(first.bit_depth, 16);
  EXPECT_EQ(cv::norm(first.image, syntheticImage(0), cv::NORM_INF), 0.0);

  const std::optional<ImageFormat> fmt = ds.firstFrameFormat();
  ASSERT_TRUE(fmt.has_value());
  EXPECT_EQ(fmt->describe(), "64x48 16-bit png");

  // Nothing was held: a file changed after opening is read as it is now...
  ASSERT_TRUE(cv::imwrite(ds.frames()[1].path, syntheticImage(9)));
  EXPECT_EQ(cv::norm(ds.loadFrame(1).image, syntheticImage(9), cv::NORM_INF), 0.0);
  // ... and a file removed after opening is reported, not crashed on.
  fs::remove(ds.frames()[0].path);
  const LoadedImage gone = ds.loadFrame(0);
  EXPECT_FALSE(gone.ok());
  EXPECT_NE(gone.error.find(ds.frames()[0].path + ": image file does not exist"), std::string::npos) << gone.error;

  // The truncated PNG is a frame (its file exists) that fails to load, naming the path.
  ASSERT_EQ(ds.frames()[4].path, syn.corrupt_image.string());
  const LoadedImage bad = ds.loadFrame(4);
  EXPECT_FALSE(bad.ok());
  EXPECT_TRUE(bad.image.empty());
  EXPECT_NE(bad.error.find(syn.corrupt_image.string() + ": cannot decode image"), std::string::npos) << bad.error;
  EXPECT_THROW(loadImageOrThrow(syn.corrupt_image.string()), InputError);
  EXPECT_THROW(ds.loadFrame(5), std::out_of_range);

  // Size / depth check helper.
  EXPECT_EQ(checkImage(first.image, 64, 48, 16), "");
  EXPECT_EQ(checkImage(first.image, 752, 480, 8), "image is 64x48, expected 752x480; 16-bit, expected 8-bit");
  EXPECT_EQ(checkImage(cv::Mat(), 64, 48, 16), "image is empty");
}

TEST(EurocDataset, TimeshiftMovesFramesIntoImuClock) {
  TempDir tmp;
  const SyntheticEuroc syn(tmp.path());
  DatasetOptions opt;
  opt.timeshift_cam_imu = 0.0025;  // t_imu = t_cam + 2.5 ms: frames fall between IMU samples
  const EurocDataset ds(syn.root.string(), opt);
  ASSERT_EQ(ds.frames().size(), 5u);
  EXPECT_EQ(ds.frames()[0].t, kT0 + 2500000);
  EXPECT_EQ(ds.frames()[0].t_file, kT0);
  const auto& st = ds.stream();
  for (std::size_t i = 1; i < st.size(); ++i) {
    EXPECT_LE(st[i - 1].t, st[i].t);
    if (st[i].kind == Measurement::Kind::Image) {
      EXPECT_LT(st[i - 1].t, st[i].t);
    }
  }
}

TEST(EurocDataset, AcceptsMav0ItselfAndFindsCalibration) {
  TempDir tmp;
  const SyntheticEuroc syn(tmp.path());
  const fs::path mav0 = syn.root / "mav0";
  const EurocDataset ds(mav0.string());
  EXPECT_EQ(ds.frames().size(), 5u);
  EXPECT_EQ(fs::path(ds.mav0()), mav0);

  // No calibration yet.
  CalibrationFiles none = findCalibrationFiles(syn.root.string());
  EXPECT_FALSE(none.hasCamera());
  EXPECT_FALSE(none.hasImu());
  EXPECT_FALSE(loadDatasetCalibration(none).camera.has_value());

  writeText((mav0 / "cam0" / "sensor.yaml").string(),
            "%YAML:1.0\nsensor_type: camera\nT_BS:\n  cols: 4\n  rows: 4\n  data: [1.0, 0.0, 0.0, 0.1, 0.0, 1.0, "
            "0.0, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 0.0, 1.0]\nrate_hz: 20\nresolution: [64, 48]\ncamera_model: "
            "pinhole\nintrinsics: [50.0, 50.0, 32.0, 24.0]\ndistortion_model: radial-tangential\n"
            "distortion_coefficients: [0.0, 0.0, 0.0, 0.0]\n");
  writeText((mav0 / "imu0" / "sensor.yaml").string(),
            "%YAML:1.0\nsensor_type: imu\nrate_hz: 200\ngyroscope_noise_density: 1.0e-4\n"
            "gyroscope_random_walk: 1.0e-5\naccelerometer_noise_density: 1.0e-3\naccelerometer_random_walk: 1.0e-3\n");
  CalibrationFiles euroc = findCalibrationFiles(syn.root.string());
  EXPECT_EQ(euroc.euroc_camera, (mav0 / "cam0" / "sensor.yaml").string());
  EXPECT_EQ(euroc.euroc_imu, (mav0 / "imu0" / "sensor.yaml").string());
  EXPECT_TRUE(euroc.camchain.empty());
  DatasetCalibration dc = loadDatasetCalibration(euroc);
  ASSERT_TRUE(dc.camera && dc.imu);
  EXPECT_EQ(dc.camera_source, euroc.euroc_camera);
  EXPECT_NEAR(dc.camera->T_c_i.t.x(), -0.1, 1e-15);  // T_c_i = T_BS^-1
  EXPECT_DOUBLE_EQ(dc.imu->update_rate, 200.0);

  // Kalibr files next to mav0 take precedence, also when DIR is mav0 itself.
  CameraCalibration kalibr = *dc.camera;
  kalibr.timeshift_cam_imu = 0.003;
  writeCamchain((syn.root / "camchain-imucam-seq.yaml").string(), kalibr);
  ImuCalibration imu = *dc.imu;
  imu.update_rate = 400.0;
  writeImuYaml((mav0 / "imu.yaml").string(), imu);
  for (const fs::path& dir : {syn.root, mav0}) {
    const CalibrationFiles k = findCalibrationFiles(dir.string());
    EXPECT_EQ(fs::path(k.camchain).filename(), "camchain-imucam-seq.yaml") << dir;
    EXPECT_EQ(fs::path(k.imu_yaml).filename(), "imu.yaml") << dir;
    const DatasetCalibration c = loadDatasetCalibration(k);
    EXPECT_DOUBLE_EQ(c.camera->timeshift_cam_imu, 0.003);
    EXPECT_DOUBLE_EQ(c.imu->update_rate, 400.0);
  }
  EXPECT_FALSE(ds.calibrationFiles().camchain.empty());
}

TEST(EurocDataset, ReadsGroundTruth) {
  TempDir tmp;
  const SyntheticEuroc syn(tmp.path());
  const fs::path gt = syn.root / "mav0" / "state_groundtruth_estimate0" / "data.csv";
  writeText(gt.string(),
            "#timestamp, p_RS_R_x [m], p_RS_R_y [m], p_RS_R_z [m], q_RS_w [], q_RS_x [], q_RS_y [], q_RS_z [], "
            "v_RS_R_x [m s^-1], v_RS_R_y [m s^-1], v_RS_R_z [m s^-1], b_w_RS_S_x [rad s^-1], b_w_RS_S_y [rad s^-1], "
            "b_w_RS_S_z [rad s^-1], b_a_RS_S_x [m s^-2], b_a_RS_S_y [m s^-2], b_a_RS_S_z [m s^-2]\n" +
                std::to_string(kT0) + ",0.878612,2.142470,0.947262,0.060514,-0.828459,-0.058956,-0.553641," +
                "0.1,0.2,0.3,-0.002,0.02,0.07,-0.01,0.1,0.08\n" + std::to_string(kT0 + 5 * kMs) +
                ",1,2,3,2,0,0,0,0,0,0,0,0,0,0,0,0\n" +  // quaternion norm 2: skipped
                std::to_string(kT0 + 10 * kMs) + ",1,2,3,1,0,0,0,0,0,0\n" +  // 11 columns
                std::to_string(kT0 + 15 * kMs) + ",1,2,3,0.7071067811865476,0,0,0.7071067811865476\n");  // 8 columns
  const EurocDataset ds(syn.root.string());
  ASSERT_TRUE(ds.hasGroundTruth());
  ASSERT_EQ(ds.groundTruth().size(), 2u);
  const NavState& s = ds.groundTruth()[0];
  EXPECT_EQ(s.t, kT0);
  EXPECT_NEAR(s.T_w_b.t.y(), 2.142470, 1e-15);
  const Quat q_expected = Quat(0.060514, -0.828459, -0.058956, -0.553641).normalized();
  EXPECT_NEAR(s.T_w_b.q.angularDistance(q_expected), 0.0, 1e-12);
  EXPECT_DOUBLE_EQ(s.v_w.z(), 0.3);
  EXPECT_DOUBLE_EQ(s.bias_gyro.z(), 0.07);
  EXPECT_DOUBLE_EQ(s.bias_accel.x(), -0.01);
  const NavState& p = ds.groundTruth()[1];
  EXPECT_NEAR((p.T_w_b * Vec3(1, 0, 0) - Vec3(1, 3, 3)).norm(), 0.0, 1e-12);  // 90 deg yaw + t
  EXPECT_EQ(p.v_w, Vec3::Zero());
  EXPECT_EQ(ds.groundTruthStats().unparsable, 1);
  EXPECT_EQ(ds.groundTruthStats().wrong_columns, 1);
  EXPECT_EQ(ds.groundTruthSpan().end, kT0 + 15 * kMs);
}

TEST(EurocDataset, MissingPiecesAreInputErrors) {
  TempDir tmp;
  auto errorOf = [](const std::string& dir) -> std::string {
    try {
      EurocDataset ds(dir);
    } catch (const InputError& e) {
      return e.what();
    }
    return "NO ERROR";
  };
  EXPECT_NE(errorOf(tmp.file("nowhere")).find("dataset folder does not exist"), std::string::npos);
  EXPECT_NE(errorOf(tmp.path().string()).find("not an EuRoC/ASL dataset folder"), std::string::npos);

  const SyntheticEuroc syn(tmp.path());
  const fs::path imu_csv = syn.root / "mav0" / "imu0" / "data.csv";
  const std::string saved = test::readText(imu_csv.string());
  writeText(imu_csv.string(), "#timestamp,...\n1,nan,0,0,0,0,0\n2,1,2\n");
  const std::string e = errorOf(syn.root.string());
  EXPECT_NE(e.find(imu_csv.string() + ": no usable IMU sample (skipped rows: 1 wrong column count, 1 NaN/inf)"),
            std::string::npos) << e;
  fs::remove(imu_csv);
  EXPECT_NE(errorOf(syn.root.string()).find(imu_csv.string() + ": IMU csv missing"), std::string::npos);
  writeText(imu_csv.string(), saved);
  EXPECT_EQ(errorOf(syn.root.string()), "NO ERROR");
  fs::remove_all(syn.root / "mav0" / "cam0" / "data");
  EXPECT_NE(errorOf(syn.root.string()).find("image folder missing"), std::string::npos);
}

TEST(EurocDataset, AbsurdImuValuesAreSkippedAndNamed) {
  TempDir tmp;
  const SyntheticEuroc syn(tmp.path());
  const fs::path imu_csv = syn.root / "mav0" / "imu0" / "data.csv";
  std::string imu = "#timestamp [ns],w_x,w_y,w_z,a_x,a_y,a_z\n";            // line 1
  imu += std::to_string(kT0) + ",0.1,0,0,0,0,9.81\n";                       // 2
  imu += std::to_string(kT0 + 5 * kMs) + ",0,-250,0,0,0,9.81\n";            // 3 gyro beyond 100 rad/s
  imu += std::to_string(kT0 + 10 * kMs) + ",0,0,0,0,3e4,9.81\n";            // 4 accel beyond 2000 m/s^2
  imu += std::to_string(kT0 + 15 * kMs) + ",99.5,0,0,-1999,0,9.81\n";       // 5 within the limits
  writeText(imu_csv.string(), imu);
  const EurocDataset ds(syn.root.string());
  ASSERT_EQ(ds.imu().size(), 2u);
  EXPECT_EQ(ds.imu()[1].gyro.x(), 99.5);
  EXPECT_EQ(ds.imuStats().out_of_range, 2);
  EXPECT_EQ(ds.imuStats().summary(), "2 absurd IMU value");
  ASSERT_EQ(ds.imuStats().messages.size(), 2u);
  EXPECT_EQ(ds.imuStats().messages[0].rfind(imu_csv.string() + ":3: w_y = -250", 0), 0u) << ds.imuStats().messages[0];
  EXPECT_NE(ds.imuStats().messages[0].find("rad/s is beyond +-100"), std::string::npos) << ds.imuStats().messages[0];
  EXPECT_EQ(ds.imuStats().messages[1].rfind(imu_csv.string() + ":4: a_y = 30000", 0), 0u) << ds.imuStats().messages[1];

  // The limits are options.
  DatasetOptions wide;
  wide.max_abs_gyro = 1000;
  wide.max_abs_accel = 1e5;
  EXPECT_EQ(EurocDataset(syn.root.string(), wide).imu().size(), 4u);
}

TEST(ImageIo, LoadsEightAndSixteenBitTiffAndColour) {
  TempDir tmp;
  cv::Mat img8(10, 12, CV_8UC1, cv::Scalar(77));
  cv::Mat img16(10, 12, CV_16UC1, cv::Scalar(40000));
  cv::Mat colour(10, 12, CV_8UC3, cv::Scalar(10, 20, 30));
  ASSERT_TRUE(cv::imwrite(tmp.file("a.tif"), img8));
  ASSERT_TRUE(cv::imwrite(tmp.file("b.tiff"), img16));
  ASSERT_TRUE(cv::imwrite(tmp.file("c.png"), colour));
  const LoadedImage a = loadImage(tmp.file("a.tif"));
  ASSERT_TRUE(a.ok());
  EXPECT_EQ(a.bit_depth, 8);
  EXPECT_EQ(imageFormatOf(a.image, tmp.file("a.tif")).describe(), "12x10 8-bit tif");
  const LoadedImage b = loadImage(tmp.file("b.tiff"));
  ASSERT_TRUE(b.ok());
  EXPECT_EQ(b.image.type(), CV_16UC1);
  EXPECT_EQ(b.image.at<std::uint16_t>(3, 4), 40000);
  const LoadedImage c = loadImage(tmp.file("c.png"));
  EXPECT_EQ(c.image.channels(), 3);
  EXPECT_EQ(checkImage(c.image, 12, 10, 8), "3 channels, expected 1");
  const LoadedImage g = loadImage(tmp.file("c.png"), true);
  EXPECT_TRUE(g.converted_to_gray);
  EXPECT_EQ(g.image.type(), CV_8UC1);
  writeText(tmp.file("empty.png"), "");
  EXPECT_NE(loadImage(tmp.file("empty.png")).error.find("image file is empty"), std::string::npos);
  writeText(tmp.file("junk.png"), "this is not a png at all");
  EXPECT_NE(loadImage(tmp.file("junk.png")).error.find("unsupported image format"), std::string::npos);
}

TEST(ImageIo, RefusesFormatsOutsideTheListBeforeOpenCvDecodesThem) {
  // A corrupt PNG signature on bytes that carry "DICM" (found by fuzz_image): OpenCV hands such
  // a file to its DICOM decoder, and libgdcm aborts the process on it. It must be an error.
  TempDir tmp;
  std::string bytes = "\x89PN";
  bytes += std::string(120, '\xf3');
  bytes += std::string("\x64\x00\xd8\xff\x0a\x44\xff\xff", 8);
  bytes += "DICM\x82";
  writeText(tmp.file("dicom.png"), bytes);
  const LoadedImage li = loadImage(tmp.file("dicom.png"));
  EXPECT_FALSE(li.ok());
  EXPECT_NE(li.error.find("unsupported image format: not PNG, TIFF, JPEG, PNM or BMP (first bytes 89 50 4e f3"),
            std::string::npos)
      << li.error;
  // The formats on the list pass the signature test.
  const unsigned char png[8] = {0x89, 'P', 'N', 'G', '\r', '\n', 0x1a, '\n'};
  const unsigned char tif[4] = {'I', 'I', '*', 0}, tif_be[4] = {'M', 'M', 0, '*'}, jpg[3] = {0xff, 0xd8, 0xff};
  const unsigned char pgm[3] = {'P', '5', '\n'}, bmp[2] = {'B', 'M'};
  for (const auto& [head, n] : std::vector<std::pair<const unsigned char*, std::size_t>>{
           {png, 8}, {tif, 4}, {tif_be, 4}, {jpg, 3}, {pgm, 3}, {bmp, 2}})
    EXPECT_EQ(unsupportedImageSignature(head, n), "");
  EXPECT_NE(unsupportedImageSignature(png, 7), "");  // truncated signature
  EXPECT_NE(unsupportedImageSignature(nullptr, 0), "");
}

bool contains(const std::string& text, const std::string& part) { return text.find(part) != std::string::npos; }

TEST(DatasetInfo, DescribesSyntheticFolder) {
  TempDir tmp;
  const SyntheticEuroc syn(tmp.path());
  const EurocSequence ds(syn.root.string());
  std::ostringstream os;
  DatasetInfoOptions opt;
  opt.check_images = true;
  describeStreams(ds, opt, os);
  describeGroundTruth(ds, os);
  EXPECT_TRUE(describeCalibration(ds, os));
  const std::string s = os.str();
  EXPECT_TRUE(contains(s, "camera: 5 frames, 64x48 16-bit png, 20.00 Hz")) << s;
  EXPECT_TRUE(contains(s, "time span: 1403715273.262 .. 1403715273.512 s (0.250 s)")) << s;
  EXPECT_TRUE(contains(s, "data.csv: 5 skipped (1 out of order, 1 duplicated, 1 wrong column count, 1 unparsable, "
                          "1 missing image file)")) << s;
  EXPECT_TRUE(contains(s, "image check: 5 images, 1 unreadable, 0 with another size/depth")) << s;
  EXPECT_TRUE(contains(s, syn.corrupt_image.string() + ": cannot decode")) << s;
  EXPECT_TRUE(contains(s, "IMU: 101 samples, 200.00 Hz (median interval), largest gap 5.0 ms")) << s;
  EXPECT_TRUE(contains(s, "6 skipped (1 out of order, 1 duplicated, 1 wrong column count, 1 unparsable, 2 NaN/inf)"))
      << s;
  EXPECT_TRUE(contains(s, "overlap camera/IMU: 1403715273.262 .. 1403715273.512 s (0.250 s); the IMU covers all frames"))
      << s;
  EXPECT_TRUE(contains(s, "ground truth: none in mav0")) << s;
  EXPECT_TRUE(contains(s, "camera calibration used: none found")) << s;
}

TEST(DatasetInfo, ReportsCalibrationProblemsAndMismatches) {
  TempDir tmp;
  const SyntheticEuroc syn(tmp.path());
  CameraCalibration cam;
  cam.camera = CameraModel(640, 512, 400, 400, 320, 256, Distortion::None, {});
  writeCamchain((syn.root / "camchain.yaml").string(), cam);
  ImuCalibration imu;
  imu.update_rate = 400;
  writeImuYaml((syn.root / "imu.yaml").string(), imu);
  const EurocSequence ds(syn.root.string());
  std::ostringstream os;
  EXPECT_TRUE(describeCalibration(ds, os));
  std::string s = os.str();
  EXPECT_TRUE(contains(s, "Kalibr camchain " + (syn.root / "camchain.yaml").string() + ": pinhole none 640x512")) << s;
  EXPECT_TRUE(contains(s, "WARNING: calibrated resolution 640x512 differs from the images (64x48)")) << s;
  EXPECT_TRUE(contains(s, "WARNING: calibrated IMU rate 400 Hz differs from the data (200.00 Hz)")) << s;

  writeText((syn.root / "imu.yaml").string(), "update_rate: 200\n");
  std::ostringstream os2;
  EXPECT_FALSE(describeCalibration(ds, os2));
  s = os2.str();
  EXPECT_TRUE(contains(s, "INVALID: " + (syn.root / "imu.yaml").string() + ": imu0: missing")) << s;
}

TEST(DatasetInfo, GroundTruthCoverage) {
  TempDir tmp;
  const SyntheticEuroc syn(tmp.path());
  std::string csv = "#timestamp,px,py,pz,qw,qx,qy,qz\n";
  for (int i = 0; i < 30; ++i) csv += std::to_string(kT0 + 100 * kMs + 5 * kMs * i) + ",0,0,0,1,0,0,0\n";
  writeText((syn.root / "mav0" / "state_groundtruth_estimate0" / "data.csv").string(), csv);
  const EurocSequence ds(syn.root.string());
  std::ostringstream os;
  describeGroundTruth(ds, os);
  const std::string s = os.str();
  EXPECT_TRUE(contains(s, "ground truth: 30 rows in ")) << s;
  EXPECT_TRUE(contains(s, "covers 0.145 s of the 0.250 s of frames")) << s;
}

TEST(DatasetInfo, DescribesBag) {
  if (!rosbagSupported()) GTEST_SKIP() << "built without ROS bag support";
  TempDir tmp;
  const SyntheticEuroc syn(tmp.path());
  fs::remove(syn.corrupt_image);  // the bag writer skips frames that do not load
  const EurocSequence folder(syn.root.string());
  const std::string bag = tmp.file("seq.bag");
  writeSequenceToBag(folder, bag);
  std::ostringstream os;
  describeBagTopics(bag, os);
  const std::unique_ptr<Sequence> seq = openSequence(bag);
  describeStreams(*seq, DatasetInfoOptions{}, os);
  describeGroundTruth(*seq, os);
  const std::string s = os.str();
  EXPECT_TRUE(contains(s, "/cam0/image_raw [sensor_msgs/Image]: 4 messages")) << s;
  EXPECT_TRUE(contains(s, "/imu0 [sensor_msgs/Imu]: 101 messages, 200.00 Hz")) << s;
  EXPECT_TRUE(contains(s, "camera: 4 frames")) << s;
  EXPECT_TRUE(contains(s, "IMU: 101 samples, 200.00 Hz")) << s;
  EXPECT_TRUE(contains(s, "ground truth: none in the sequence")) << s;
}

TEST(EurocExcerpt, LoadsTheSharedV101Excerpt) {
  const std::string dir = TPTIO_SOURCE_DIR "/../shared/data/euroc_v1_01_excerpt";
  if (!fs::is_directory(dir)) GTEST_SKIP() << dir << " not present";
  const EurocDataset ds(dir);
  EXPECT_EQ(ds.frames().size(), 20u);
  EXPECT_GT(ds.imu().size(), 28500u);
  EXPECT_LT(ds.imu().size(), 29500u);
  EXPECT_EQ(ds.frameStats().skipped(), 0);
  EXPECT_EQ(ds.imuStats().skipped(), 0);
  EXPECT_NEAR(ds.imuRateHz(), 200.0, 1.0);
  EXPECT_NEAR(ds.frameRateHz(), 20.0, 0.5);
  const std::optional<ImageFormat> fmt = ds.firstFrameFormat();
  ASSERT_TRUE(fmt.has_value());
  EXPECT_EQ(fmt->width, 752);
  EXPECT_EQ(fmt->height, 480);
  EXPECT_EQ(fmt->bit_depth, 8);
  EXPECT_EQ(fmt->channels, 1);
  const LoadedImage last = ds.loadFrame(19);
  ASSERT_TRUE(last.ok()) << last.error;
  EXPECT_EQ(checkImage(last.image, 752, 480, 8), "");
  // The frames lie inside the IMU stream.
  const TimeSpan ov = ds.imuSpan().overlap(ds.frameSpan());
  EXPECT_EQ(ov.begin, ds.frameSpan().begin);
  EXPECT_EQ(ov.end, ds.frameSpan().end);
  // Gravity: the IMU is nearly static at the start, |a| ~ 9.81.
  EXPECT_NEAR(ds.imu().front().accel.norm(), 9.81, 0.3);

  const DatasetCalibration calib = loadDatasetCalibration(ds.calibrationFiles());
  ASSERT_TRUE(calib.camera && calib.imu);
  EXPECT_EQ(calib.camera->camera.width(), 752);
  EXPECT_EQ(calib.camera->camera.distortion(), Distortion::RadTan);
  EXPECT_NEAR(calib.camera->T_c_i.inverse().t.x(), -0.0216401454975, 1e-12);
  EXPECT_DOUBLE_EQ(calib.imu->gyroscope_noise_density, 1.6968e-04);
  EXPECT_DOUBLE_EQ(calib.imu->update_rate, 200.0);

  std::ostringstream os;
  const EurocSequence seq(dir);
  describeStreams(seq, DatasetInfoOptions{}, os);
  EXPECT_TRUE(describeCalibration(seq, os));
  const std::string s = os.str();
  EXPECT_TRUE(contains(s, "camera: 20 frames, 752x480 8-bit png, 20.00 Hz")) << s;
  EXPECT_TRUE(contains(s, "200.00 Hz (median interval)")) << s;
  EXPECT_TRUE(contains(s, "the IMU covers all frames")) << s;
  EXPECT_TRUE(contains(s, "EuRoC camera ")) << s;
}

}  // namespace
}  // namespace tptio
