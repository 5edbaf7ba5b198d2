#pragma once
// A recorded thermal+IMU sequence, whatever it is stored in: what the pipeline consumes.
//
//   auto seq = openSequence(path, options);   // EuRoC/ASL folder or ROS1 bag, picked from the path
//   for (const Measurement& m : seq->stream()) {
//     if (m.kind == Measurement::Kind::Imu) propagate(seq->imu()[m.index]);
//     else { LoadedImage li = seq->loadFrame(m.index); if (!li.ok()) { warn(li.error); continue; } ... }
//   }
//
// Implementations: EurocSequence (this file, a thin wrapper over EurocDataset) and RosbagSequence
// (rosbag_sequence.h). Both hold IMU samples and frame *references* in memory and load images
// lazily (loadFrame), so a long recording never sits in memory.
//
// Time: every timestamp is int64 ns in the IMU clock; FrameRef::t = t_file + timeshift_cam_imu
// (DatasetOptions::timeshift_cam_imu), FrameRef::t_file the camera time as stored (EuRoC csv row,
// or the bag message's header.stamp).
#include <cstddef>
#include <functional>
#include <memory>
#include <optional>
#include <string>
#include <vector>

#include "tptio/core/types.h"
#include "tptio/data/dataset.h"
#include "tptio/data/image_io.h"

namespace tptio {

class Sequence {
 public:
  virtual ~Sequence() = default;

  /// "euroc" or "rosbag".
  virtual std::string kind() const = 0;
  /// The path the user gave (folder or bag file).
  virtual const std::string& source() const = 0;
  /// A one-line description for logs, e.g. "EuRoC folder /data/seq (mav0)" or
  /// "ROS1 bag run.bag (image /cam0/image_raw sensor_msgs/Image, imu /imu0)".
  virtual std::string describe() const = 0;

  /// IMU samples in the IMU frame, strictly increasing time.
  virtual const std::vector<ImuSample>& imu() const = 0;
  /// Camera frames, strictly increasing time. FrameRef::path is the image file for a folder;
  /// for a bag it is "BAG:TOPIC#N" (N = 0-based message index on the topic), for messages only.
  virtual const std::vector<FrameRef>& frames() const = 0;
  /// Ground truth T_w_b of the IMU/body frame (empty when the sequence has none).
  virtual const std::vector<NavState>& groundTruth() const = 0;
  bool hasGroundTruth() const { return !groundTruth().empty(); }

  /// IMU samples and frames merged by time; at equal times the IMU sample comes first.
  virtual const std::vector<Measurement>& stream() const = 0;

  /// Loads frame i (lazy, nothing cached). Never throws for bad data: LoadedImage::ok() is false
  /// and `error` says what and where. 16-bit data stays CV_16UC1, 8-bit CV_8UC1.
  /// Throws std::out_of_range for a bad index. Safe to call from several threads.
  virtual LoadedImage loadFrame(std::size_t i) const = 0;

  /// Calibration files found alongside (a folder: see findCalibrationFiles; a bag: the folder
  /// holding the bag, and a folder named like the bag without ".bag").
  virtual CalibrationFiles calibrationFiles() const = 0;

  /// Format of the first frame that loads (tries at most the first 10 frames).
  std::optional<ImageFormat> firstFrameFormat() const;
  TimeSpan imuSpan() const;
  TimeSpan frameSpan() const;
  TimeSpan groundTruthSpan() const;
  /// Rates from the median interval (Hz); 0 with fewer than 2 samples.
  double imuRateHz() const;
  double frameRateHz() const;
  /// Largest interval between consecutive IMU samples (ns), and the time it starts at.
  Timestamp imuMaxGap(Timestamp* at = nullptr) const;
};

/// Merges IMU samples and frames by time (IMU first at equal times), as EurocDataset::stream().
std::vector<Measurement> mergeStream(const std::vector<ImuSample>& imu, const std::vector<FrameRef>& frames);

/// EuRoC/ASL folder through the Sequence interface (all work is done by EurocDataset).
class EurocSequence final : public Sequence {
 public:
  explicit EurocSequence(const std::string& dir, const DatasetOptions& options = {});

  std::string kind() const override { return "euroc"; }
  const std::string& source() const override { return dataset_.dir(); }
  std::string describe() const override;
  const std::vector<ImuSample>& imu() const override { return dataset_.imu(); }
  const std::vector<FrameRef>& frames() const override { return dataset_.frames(); }
  const std::vector<NavState>& groundTruth() const override { return dataset_.groundTruth(); }
  const std::vector<Measurement>& stream() const override { return dataset_.stream(); }
  LoadedImage loadFrame(std::size_t i) const override { return dataset_.loadFrame(i); }
  CalibrationFiles calibrationFiles() const override { return dataset_.calibrationFiles(); }

  const EurocDataset& dataset() const { return dataset_; }

 private:
  EurocDataset dataset_;
};

/// Options for openSequence.
struct SequenceOptions {
  DatasetOptions dataset;     ///< timeshift, folders (EuRoC), gray conversion
  std::string image_topic;    ///< bag: camera topic; empty = the only image topic in the bag
  std::string imu_topic;      ///< bag: IMU topic; empty = the only sensor_msgs/Imu topic
};

/// True when `path` is a ROS1 bag file (reads the "#ROSBAG V2.0" magic; a missing file is not).
bool isRosbagFile(const std::string& path);

/// The calibration files that the sequence at `path` would find (Sequence::calibrationFiles),
/// without opening it: e.g. to read timeshift_cam_imu before openSequence.
CalibrationFiles calibrationFilesFor(const std::string& path);

/// Opens a folder (EuRoC/ASL) or a ROS1 bag (by its magic bytes, else by the ".bag" extension).
/// Throws InputError when the path does not exist, is neither, or cannot be read; a bag when the
/// build has no ROS bag support -> InputError "built without ROS bag support".
std::unique_ptr<Sequence> openSequence(const std::string& path, const SequenceOptions& options = {});

/// What a conversion wrote.
struct ConvertStats {
  std::size_t frames_written = 0, frames_skipped = 0;  ///< skipped: image failed to load (logged)
  std::size_t imu_written = 0;
  std::size_t ground_truth_written = 0;
  std::vector<std::string> calibration_copied;  ///< calibration files copied alongside
};

/// Called after each written frame with (frames done, frames total), e.g. for a progress bar.
using ConvertProgress = std::function<void(std::size_t, std::size_t)>;

/// Writes `seq` as an EuRoC/ASL folder: OUT/mav0/cam0/data/<t_file ns>.png (8- or 16-bit PNG, as
/// loaded), cam0/data.csv, imu0/data.csv (values printed round-trip exact), and
/// state_groundtruth_estimate0/data.csv (17 columns) when the sequence has ground truth.
/// Calibration files found alongside the input are copied (Kalibr yaml to OUT/, EuRoC sensor.yaml
/// to mav0/cam0, mav0/imu0). A frame that does not load is skipped and logged. Throws InputError
/// when OUT/mav0 already exists or a file cannot be written.
ConvertStats writeSequenceToEuroc(const Sequence& seq, const std::string& out_dir,
                                  const ConvertProgress& progress = {});

}  // namespace tptio
