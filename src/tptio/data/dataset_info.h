#pragma once
// Human-readable description of an EuRoC/ASL dataset (what `tptio info` prints), in sections
// so that the caller can add its own lines between them (e.g. trajectory files read by the
// results module, or a ROS bag description in place of the folder one).
#include <ostream>
#include <string>

#include "tptio/data/dataset.h"

namespace tptio {

struct DatasetInfoOptions {
  /// Load every image (one at a time) and count unreadable ones and size/depth changes.
  bool check_images = false;
};

/// Epoch seconds with millisecond resolution, computed in integers ("1403715273.262").
std::string formatEpochMs(Timestamp t);
/// "1403715273.262 .. 1403715274.212 s (0.950 s)", or "empty".
std::string formatSpan(const TimeSpan& s);
/// One-line summaries of calibrations.
std::string summarizeCamera(const CameraCalibration& c);
std::string summarizeImu(const ImuCalibration& c);

/// Dataset folder, camera (frames, format, rate, span, bad rows), IMU (samples, rate, largest
/// gap, span, bad rows) and their overlap.
void describeStreams(const EurocDataset& ds, const DatasetInfoOptions& opt, std::ostream& os);
/// The state_groundtruth_estimate0 stream, or its absence, and its overlap with the frames.
void describeGroundTruth(const EurocDataset& ds, std::ostream& os);
/// Calibration files found, one summary line each, which ones are used, and consistency with
/// the data. Returns false when a calibration file is malformed (its error is printed).
bool describeCalibration(const EurocDataset& ds, std::ostream& os);

}  // namespace tptio
