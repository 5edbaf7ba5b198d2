#pragma once
// EuRoC / ASL dataset folder reader.
//
// Layout (DIR may be the folder holding mav0/ or mav0 itself):
//   mav0/cam0/data.csv        "#timestamp [ns],filename"; images in mav0/cam0/data/ (png, tif,
//                             tiff; 8- or 16-bit, read with cv::IMREAD_UNCHANGED)
//   mav0/imu0/data.csv        "#timestamp [ns],w_x,w_y,w_z [rad/s],a_x,a_y,a_z [m/s^2]" (IMU frame)
//   mav0/state_groundtruth_estimate0/data.csv (optional) "#timestamp, p xyz [m], q wxyz,
//                             v xyz [m/s], b_w xyz [rad/s], b_a xyz [m/s^2]": the IMU/body frame
//                             in the world frame (8 columns, pose only, are accepted too)
//
// IMU rows and image file names are held in memory; images are loaded only on request
// (loadFrame), so a long sequence never sits in memory.
//
// Bad input: a row that is out of order, duplicated (same timestamp), has the wrong number of
// columns, an unparsable or (IMU/ground truth) non-finite number, an absurd IMU value
// (imuValueProblem), or (camera) names a missing
// image file is skipped, counted in CsvStats and logged with file and line (the first
// DatasetOptions::max_warnings_per_file of each file, then a summary). A missing mav0, cam0 or
// imu0 folder, a missing cam0/imu0 data.csv, or a stream with no usable row throws InputError.
// An image that exists but cannot be decoded is reported by loadFrame (LoadedImage::ok() false,
// error names the path); it never throws, so the pipeline can skip that frame.
#include <algorithm>
#include <cstddef>
#include <cstdint>
#include <optional>
#include <string>
#include <vector>

#include "tptio/core/time.h"
#include "tptio/core/types.h"
#include "tptio/data/calibration.h"
#include "tptio/data/image_io.h"

namespace tptio {

/// One camera frame of the dataset: its time and where its image file is.
struct FrameRef {
  Timestamp t = 0;       ///< in the IMU clock: t_file + DatasetOptions::timeshift_cam_imu
  Timestamp t_file = 0;  ///< as written in cam0/data.csv
  std::string path;      ///< full path of the image file
  long csv_line = 0;     ///< line in cam0/data.csv (1-based), for messages
};

/// One entry of the merged, time-ordered measurement stream.
struct Measurement {
  enum class Kind : std::uint8_t { Imu, Image };
  Kind kind = Kind::Imu;
  Timestamp t = 0;
  std::size_t index = 0;  ///< into EurocDataset::imu() or frames()
};

/// What happened while reading one csv file.
struct CsvStats {
  std::string file;
  bool present = false;
  long rows = 0;            ///< rows accepted
  long out_of_order = 0;    ///< timestamp earlier than the previous accepted row
  long duplicates = 0;      ///< timestamp equal to the previous accepted row
  long wrong_columns = 0;
  long unparsable = 0;      ///< a field is not a number (or not an integer timestamp)
  long non_finite = 0;      ///< NaN or inf in a value
  long out_of_range = 0;    ///< IMU value beyond DatasetOptions::max_abs_gyro / max_abs_accel
  long missing_files = 0;   ///< camera rows whose image file does not exist
  std::vector<std::string> messages;  ///< the first few problems, "file:line: what"

  long skipped() const {
    return out_of_order + duplicates + wrong_columns + unparsable + non_finite + out_of_range + missing_files;
  }
  /// "2 out of order, 1 duplicated, ..." (only the non-zero counts; "none" when all are zero).
  std::string summary() const;
};

/// Closed time interval [begin, end] of a stream; empty when it has no samples.
struct TimeSpan {
  Timestamp begin = 0;
  Timestamp end = 0;
  bool empty = true;
  double seconds() const { return empty ? 0.0 : toSeconds(end - begin); }
  /// Intersection (empty when the spans do not overlap).
  TimeSpan overlap(const TimeSpan& o) const;
};

/// Span of a time-ordered vector of anything with a `.t` (IMU samples, frames, states).
template <typename T>
TimeSpan spanOf(const std::vector<T>& v) {
  TimeSpan s;
  if (v.empty()) return s;
  s.begin = v.front().t;
  s.end = v.back().t;
  s.empty = false;
  return s;
}

/// Rate (Hz) from the median interval of a time-ordered vector with `.t`; 0 with < 2 entries.
template <typename T>
double rateOf(const std::vector<T>& v) {
  if (v.size() < 2) return 0.0;
  std::vector<Timestamp> dts;
  dts.reserve(v.size() - 1);
  for (std::size_t i = 1; i < v.size(); ++i) dts.push_back(v[i].t - v[i - 1].t);
  const std::size_t mid = dts.size() / 2;
  std::nth_element(dts.begin(), dts.begin() + static_cast<std::ptrdiff_t>(mid), dts.end());
  return dts[mid] > 0 ? 1e9 / static_cast<double>(dts[mid]) : 0.0;
}

/// Calibration files found next to a dataset (empty string: not found).
struct CalibrationFiles {
  std::string camchain;      ///< Kalibr camchain (camchain.yaml, camchain-*.yaml, *camchain*.yaml)
  std::string imu_yaml;      ///< Kalibr imu.yaml (imu.yaml, imu-*.yaml)
  std::string euroc_camera;  ///< mav0/cam0/sensor.yaml
  std::string euroc_imu;     ///< mav0/imu0/sensor.yaml
  bool hasCamera() const { return !camchain.empty() || !euroc_camera.empty(); }
  bool hasImu() const { return !imu_yaml.empty() || !euroc_imu.empty(); }
};

/// Looks in DIR and DIR/mav0 (or, when DIR is mav0, in DIR and its parent) for Kalibr files,
/// and in mav0/cam0, mav0/imu0 for EuRoC sensor.yaml files. Kalibr files take precedence.
CalibrationFiles findCalibrationFiles(const std::string& dir);

/// Calibration loaded from CalibrationFiles: Kalibr files preferred over EuRoC sensor.yaml.
struct DatasetCalibration {
  std::optional<CameraCalibration> camera;
  std::string camera_source;  ///< the file it came from
  std::optional<ImuCalibration> imu;
  std::string imu_source;
};
/// Throws InputError when a file that exists is malformed; a missing file leaves the optional empty.
DatasetCalibration loadDatasetCalibration(const CalibrationFiles& files,
                                          const std::string& camera = "cam0",
                                          const std::string& imu = "imu0");

struct DatasetOptions {
  /// Kalibr timeshift_cam_imu in seconds (t_imu = t_cam + shift), added to frame timestamps
  /// so that the stream is ordered in the IMU clock.
  double timeshift_cam_imu = 0.0;
  std::string camera_folder = "cam0";
  std::string imu_folder = "imu0";
  /// Convert 3/4-channel images to one channel in loadFrame (logged once).
  bool color_to_gray = true;
  /// Per-file limit of logged bad-row messages (the counts are always complete).
  std::size_t max_warnings_per_file = 10;
  /// IMU samples with a component beyond these are skipped as absurd (a glitch or wrong units):
  /// MEMS gyros saturate at 35-70 rad/s, accelerometers at 16-200 g.
  double max_abs_gyro = 100.0;    ///< rad/s
  double max_abs_accel = 2000.0;  ///< m/s^2
};

/// "" when every component of the sample is finite and within the options' limits, else what
/// is wrong, e.g. "w_x = 1e+09 rad/s is beyond +-100 rad/s".
std::string imuValueProblem(const ImuSample& sample, const DatasetOptions& options);

class EurocDataset {
 public:
  /// Reads the csv files (not the images). Throws InputError as described at the top.
  explicit EurocDataset(const std::string& dir, const DatasetOptions& options = {});

  /// The folder given by the user and the mav0 folder actually used.
  const std::string& dir() const { return dir_; }
  const std::string& mav0() const { return mav0_; }

  const std::vector<ImuSample>& imu() const { return imu_; }
  const std::vector<FrameRef>& frames() const { return frames_; }
  /// Ground truth: T_w_b of the IMU/body frame, v_w, biases (zero when the file has 8 columns).
  const std::vector<NavState>& groundTruth() const { return ground_truth_; }
  bool hasGroundTruth() const { return !ground_truth_.empty(); }

  /// IMU samples and frames merged by time; at equal times the IMU sample comes first, so
  /// that propagation up to an image includes the sample taken at that instant.
  const std::vector<Measurement>& stream() const { return stream_; }

  /// Loads frame i from disk (lazy; nothing is cached). Never throws for a bad file: see
  /// LoadedImage. Throws std::out_of_range for a bad index. Safe to call from several threads.
  LoadedImage loadFrame(std::size_t i) const;
  /// Format of the first frame that loads (reads at most a few files); nullopt when none of
  /// the first 10 frames loads.
  std::optional<ImageFormat> firstFrameFormat() const;

  TimeSpan imuSpan() const;
  TimeSpan frameSpan() const;
  TimeSpan groundTruthSpan() const;
  /// IMU rate from the median sample interval (Hz); 0 with fewer than 2 samples.
  double imuRateHz() const;
  /// Frame rate from the median frame interval (Hz); 0 with fewer than 2 frames.
  double frameRateHz() const;
  /// Largest interval between consecutive IMU samples (ns), and the time it starts at.
  Timestamp imuMaxGap(Timestamp* at = nullptr) const;

  const CsvStats& imuStats() const { return imu_stats_; }
  const CsvStats& frameStats() const { return frame_stats_; }
  const CsvStats& groundTruthStats() const { return gt_stats_; }

  CalibrationFiles calibrationFiles() const { return findCalibrationFiles(dir_); }

 private:
  void readFrames(const std::string& csv, const std::string& image_dir);
  void readImu(const std::string& csv);
  void readGroundTruth(const std::string& csv);
  void buildStream();

  DatasetOptions options_;
  std::string dir_, mav0_;
  std::vector<ImuSample> imu_;
  std::vector<FrameRef> frames_;
  std::vector<NavState> ground_truth_;
  std::vector<Measurement> stream_;
  CsvStats imu_stats_, frame_stats_, gt_stats_;
};

/// True when `dir` looks like an EuRoC/ASL folder (has mav0/ or is mav0 with cam0/ or imu0/).
bool isEurocFolder(const std::string& dir);

}  // namespace tptio
