#pragma once
// Human-readable description of a recorded sequence (what `tptio info` prints), for an
// EuRoC/ASL folder or a ROS1 bag (through the Sequence interface). It comes in sections so that
// the caller can add its own lines between them (e.g. trajectory files read by the results module).
#include <ostream>
#include <string>

#include "tptio/data/dataset.h"
#include "tptio/data/sequence.h"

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

/// The source, camera (frames, format, rate, span, skipped input), IMU (samples, rate,
/// largest gap, span, skipped input) and their overlap.
void describeStreams(const Sequence& seq, const DatasetInfoOptions& opt, std::ostream& os);
/// The topics of a ROS1 bag (type, messages, rate, image format). Throws InputError for a bad bag.
void describeBagTopics(const std::string& bag, std::ostream& os);
/// Ground truth (rows, span, coverage of the frames) or its absence.
void describeGroundTruth(const Sequence& seq, std::ostream& os);
/// Calibration files found, one summary line each, which ones are used, and consistency with
/// the data. Returns false when a calibration file is malformed (its error is printed).
bool describeCalibration(const Sequence& seq, std::ostream& os);

}  // namespace tptio
