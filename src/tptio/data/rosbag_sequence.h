#pragma once
// ROS1 bag input and output without a ROS installation (Debian's rosbag_storage + sensor_msgs
// headers; no master, no catkin). Nothing here exposes a ROS type, so callers need no ROS headers.
// In a build without bag support (TPTIO_HAVE_ROSBAG undefined) every function that touches a bag
// throws InputError("...: built without ROS bag support").
//
// Reading (RosbagSequence):
//  * camera topic: sensor_msgs/Image with encoding mono16, 16UC1 (-> CV_16UC1), mono8, 8UC1
//    (-> CV_8UC1); rgb8/bgr8/rgba8/bgra8 are converted to one 8-bit channel when
//    DatasetOptions::color_to_gray (logged once). Rows are read with the message's `step`, and
//    16-bit data with is_bigendian != the host's order are byte-swapped. sensor_msgs/
//    CompressedImage: PNG (8/16-bit; any format cv::imdecode reads, e.g. JPEG, also works).
//  * IMU topic: sensor_msgs/Imu angular_velocity (rad/s) and linear_acceleration (m/s^2).
//  * Topics are picked automatically when the bag has exactly one image topic (Image or
//    CompressedImage) and exactly one Imu topic; otherwise InputError lists the candidates and
//    names the option (--image-topic / --imu-topic). A named topic that is missing, or has another
//    message type, is an InputError too.
//  * Time: header.stamp, or the bag (receive) time when the stamp is zero, -> int64 ns.
//    Messages are sorted by that time; a repeated time keeps the first message (counted, logged).
//  * Images are loaded lazily: only message references (index entries) are kept; loadFrame(i)
//    re-reads message i from the bag. Opening the bag reads each image message's header once.
//
// Writing (writeSequenceToBag): sensor_msgs/Image (mono16 or mono8, little-endian, step = width *
// bytes per pixel, header.stamp = camera time FrameRef::t_file) and sensor_msgs/Imu
// (orientation_covariance[0] = -1: no orientation), bag time = header stamp.
#include <cstddef>
#include <cstdint>
#include <functional>
#include <memory>
#include <string>
#include <vector>

#include "tptio/data/sequence.h"

namespace tptio {

/// True when this build can read and write ROS1 bags.
bool rosbagSupported();

/// One topic of a bag, for `tptio info`.
struct BagTopicInfo {
  std::string topic;
  std::string datatype;   ///< e.g. "sensor_msgs/Image"
  std::size_t messages = 0;
  Timestamp first = 0, last = 0;  ///< bag (receive) times, ns
  double rate_hz = 0;     ///< from the median interval of the bag times; 0 with < 2 messages
  /// Image topics: "640x512 mono16" from the first message (empty for other types, or when the
  /// first message cannot be decoded).
  std::string image_format;
};

struct BagInfo {
  std::string path;
  std::size_t messages = 0;
  Timestamp begin = 0, end = 0;  ///< bag times, ns
  std::vector<BagTopicInfo> topics;  ///< sorted by topic name
};

/// Reads the bag's index (and the first message of each image topic). Throws InputError when the
/// file is missing or not a readable bag.
BagInfo readBagInfo(const std::string& path);

/// Decodes the pixel payload of a sensor_msgs/Image (see the header comment for the encodings).
/// Never throws: a bad message gives LoadedImage::ok() false and error = "`where`: what is wrong".
LoadedImage decodeRawImage(const std::string& encoding, std::uint32_t width, std::uint32_t height,
                           std::uint32_t step, bool is_bigendian, const std::uint8_t* data, std::size_t size,
                           bool color_to_gray, const std::string& where);
/// Decodes a sensor_msgs/CompressedImage payload (cv::imdecode, IMREAD_UNCHANGED).
LoadedImage decodeCompressedImage(const std::string& format, const std::uint8_t* data, std::size_t size,
                                  bool color_to_gray, const std::string& where);

/// How many IMU/image messages were dropped while reading a bag.
struct BagReadStats {
  std::size_t imu_messages = 0, image_messages = 0;
  std::size_t imu_duplicates = 0, image_duplicates = 0;  ///< repeated timestamp: later one dropped
  std::size_t imu_non_finite = 0;                        ///< NaN/inf or absurd value (imuValueProblem): dropped
  std::size_t image_zero_stamp = 0, imu_zero_stamp = 0;  ///< header.stamp 0: bag time used
};

class RosbagSequence final : public Sequence {
 public:
  /// Opens the bag and indexes the topics (see the header comment). Throws InputError.
  RosbagSequence(const std::string& path, const SequenceOptions& options = {});
  ~RosbagSequence() override;

  std::string kind() const override { return "rosbag"; }
  const std::string& source() const override { return path_; }
  std::string describe() const override;
  const std::vector<ImuSample>& imu() const override { return imu_; }
  const std::vector<FrameRef>& frames() const override { return frames_; }
  const std::vector<NavState>& groundTruth() const override { return ground_truth_; }
  const std::vector<Measurement>& stream() const override { return stream_; }
  LoadedImage loadFrame(std::size_t i) const override;
  CalibrationFiles calibrationFiles() const override;

  const std::string& imageTopic() const { return image_topic_; }
  const std::string& imageType() const { return image_type_; }
  const std::string& imuTopic() const { return imu_topic_; }
  const BagReadStats& stats() const { return stats_; }

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
  std::string path_, image_topic_, image_type_, imu_topic_;
  SequenceOptions options_;
  std::vector<ImuSample> imu_;
  std::vector<FrameRef> frames_;
  std::vector<NavState> ground_truth_;
  std::vector<Measurement> stream_;
  BagReadStats stats_;
};

struct BagWriteOptions {
  std::string image_topic = "/cam0/image_raw";
  std::string imu_topic = "/imu0";
  std::string image_frame_id = "cam0";
  std::string imu_frame_id = "imu0";
  bool lz4 = false;  ///< compress chunks with LZ4
};

/// Writes every IMU sample and frame of `seq` to a new bag (overwritten if it exists). Frames are
/// stamped with their camera time (t_file); images must be 1-channel 8- or 16-bit. A frame whose
/// image does not load is skipped and logged. Throws InputError when the bag cannot be written.
ConvertStats writeSequenceToBag(const Sequence& seq, const std::string& bag_path, const BagWriteOptions& options = {},
                                const ConvertProgress& progress = {});

}  // namespace tptio
