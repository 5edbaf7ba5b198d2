#include "tptio/data/rosbag_sequence.h"

#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

#include <algorithm>
#include <cmath>
#include <cstring>
#include <filesystem>
#include <map>
#include <mutex>
#include <numeric>
#include <set>

#include "tptio/core/error.h"
#include "tptio/core/log.h"
#include "tptio/data/bag_check.h"

#ifdef TPTIO_HAVE_ROSBAG
#include <rosbag/bag.h>
#include <rosbag/query.h>
#include <rosbag/view.h>
#include <sensor_msgs/CompressedImage.h>
#include <sensor_msgs/Image.h>
#include <sensor_msgs/Imu.h>
#endif

namespace tptio {
namespace fs = std::filesystem;

namespace {

bool hostIsBigEndian() {
  const std::uint16_t one = 1;
  std::uint8_t first = 0;
  std::memcpy(&first, &one, 1);
  return first == 0;
}

LoadedImage failed(const std::string& where, const std::string& what) {
  LoadedImage li;
  li.error = where + ": " + what;
  return li;
}

std::string lower(std::string s) {
  std::transform(s.begin(), s.end(), s.begin(), [](unsigned char c) { return static_cast<char>(std::tolower(c)); });
  return s;
}

void toGray(LoadedImage& li, bool color_to_gray, const std::string& where) {
  if (li.image.channels() == 1) return;
  if (!color_to_gray) {
    li.error = where + ": " + std::to_string(li.image.channels()) + "-channel image (color_to_gray is off)";
    return;
  }
  cv::Mat gray;
  cv::cvtColor(li.image, gray, li.image.channels() == 4 ? cv::COLOR_BGRA2GRAY : cv::COLOR_BGR2GRAY);
  li.image = gray;
  li.converted_to_gray = true;
}

}  // namespace

LoadedImage decodeRawImage(const std::string& encoding, std::uint32_t width, std::uint32_t height, std::uint32_t step,
                           bool is_bigendian, const std::uint8_t* data, std::size_t size, bool color_to_gray,
                           const std::string& where) {
  const std::string enc = lower(encoding);
  int type = -1, bpp = 0, channels = 1;
  bool rgb_order = false;
  if (enc == "mono16" || enc == "16uc1") {
    type = CV_16UC1, bpp = 2;
  } else if (enc == "mono8" || enc == "8uc1") {
    type = CV_8UC1, bpp = 1;
  } else if (enc == "bgr8" || enc == "rgb8" || enc == "8uc3") {
    type = CV_8UC3, bpp = 3, channels = 3, rgb_order = enc == "rgb8";
  } else if (enc == "bgra8" || enc == "rgba8" || enc == "8uc4") {
    type = CV_8UC4, bpp = 4, channels = 4, rgb_order = enc == "rgba8";
  } else {
    return failed(where, "image encoding '" + encoding +
                             "' is not supported (expected mono16, 16UC1, mono8, 8UC1, or rgb8/bgr8)");
  }
  if (width == 0 || height == 0) return failed(where, "empty image (" + std::to_string(width) + "x" +
                                                          std::to_string(height) + ")");
  const std::size_t row_bytes = static_cast<std::size_t>(width) * bpp;
  if (step < row_bytes)
    return failed(where, "step " + std::to_string(step) + " is smaller than width * " + std::to_string(bpp) +
                             " = " + std::to_string(row_bytes));
  const std::size_t need = static_cast<std::size_t>(step) * (height - 1) + row_bytes;
  if (size < need)
    return failed(where, "data has " + std::to_string(size) + " bytes, " + std::to_string(width) + "x" +
                             std::to_string(height) + " " + encoding + " with step " + std::to_string(step) +
                             " needs " + std::to_string(need));
  LoadedImage li;
  li.image.create(static_cast<int>(height), static_cast<int>(width), type);
  for (std::uint32_t r = 0; r < height; ++r)
    std::memcpy(li.image.ptr(static_cast<int>(r)), data + static_cast<std::size_t>(r) * step, row_bytes);
  if (bpp == 2 && is_bigendian != hostIsBigEndian()) {
    for (int r = 0; r < li.image.rows; ++r) {
      auto* p = li.image.ptr<std::uint16_t>(r);
      for (int c = 0; c < li.image.cols; ++c) p[c] = static_cast<std::uint16_t>((p[c] >> 8) | (p[c] << 8));
    }
  }
  if (channels > 1 && rgb_order) cv::cvtColor(li.image, li.image, channels == 3 ? cv::COLOR_RGB2BGR : cv::COLOR_RGBA2BGRA);
  toGray(li, color_to_gray, where);
  li.bit_depth = bitDepthOf(li.image);
  return li;
}

LoadedImage decodeCompressedImage(const std::string& format, const std::uint8_t* data, std::size_t size,
                                  bool color_to_gray, const std::string& where) {
  if (lower(format).find("compresseddepth") != std::string::npos)
    return failed(where, "CompressedImage format '" + format + "' (compressedDepth) is not supported");
  if (size == 0) return failed(where, "CompressedImage has no data");
  const std::string bad = unsupportedImageSignature(data, size);
  if (!bad.empty()) return failed(where, "CompressedImage: " + bad);
  LoadedImage li;
  try {
    const cv::Mat buf(1, static_cast<int>(size), CV_8UC1, const_cast<std::uint8_t*>(data));
    li.image = cv::imdecode(buf, cv::IMREAD_UNCHANGED);
  } catch (const cv::Exception& e) {
    return failed(where, std::string("cannot decode CompressedImage: ") + e.what());
  }
  if (li.image.empty()) return failed(where, "cannot decode CompressedImage (format '" + format + "')");
  toGray(li, color_to_gray, where);
  li.bit_depth = bitDepthOf(li.image);
  return li;
}

#ifndef TPTIO_HAVE_ROSBAG

namespace {
[[noreturn]] void noSupport(const std::string& path) {
  throw InputError(path + ": built without ROS bag support (install librosbag-storage-dev and "
                          "libsensor-msgs-dev, then reconfigure with -DTPTIO_WITH_ROSBAG=ON)");
}
}  // namespace

bool rosbagSupported() { return false; }
BagInfo readBagInfo(const std::string& path) { noSupport(path); }
struct RosbagSequence::Impl {};
RosbagSequence::RosbagSequence(const std::string& path, const SequenceOptions& options) { noSupport(path); }
RosbagSequence::~RosbagSequence() = default;
std::string RosbagSequence::describe() const { return path_; }
LoadedImage RosbagSequence::loadFrame(std::size_t i) const { noSupport(path_); }
CalibrationFiles RosbagSequence::calibrationFiles() const { return {}; }
ConvertStats writeSequenceToBag(const Sequence& seq, const std::string& bag_path, const BagWriteOptions& options,
                                const ConvertProgress& progress) {
  noSupport(bag_path);
}

#else  // TPTIO_HAVE_ROSBAG

}  // namespace tptio

// Reads only the std_msgs/Header stamp that starts every stamped message (Image, CompressedImage,
// Imu), so that indexing a bag does not copy the image payloads.
namespace tptio::detail {
struct HeaderStamp {
  std::uint32_t sec = 0, nsec = 0;
};
}  // namespace tptio::detail

namespace ros::message_traits {
template <>
struct MD5Sum<tptio::detail::HeaderStamp> {
  static const char* value() { return "*"; }
  static const char* value(const tptio::detail::HeaderStamp&) { return "*"; }
};
template <>
struct DataType<tptio::detail::HeaderStamp> {
  static const char* value() { return "*"; }
  static const char* value(const tptio::detail::HeaderStamp&) { return "*"; }
};
template <>
struct Definition<tptio::detail::HeaderStamp> {
  static const char* value() { return ""; }
  static const char* value(const tptio::detail::HeaderStamp&) { return ""; }
};
}  // namespace ros::message_traits

namespace ros::serialization {
template <>
struct Serializer<tptio::detail::HeaderStamp> {
  template <typename Stream>
  inline static void read(Stream& stream, tptio::detail::HeaderStamp& m) {
    std::uint32_t seq = 0;
    stream.next(seq);
    stream.next(m.sec);
    stream.next(m.nsec);
  }
  template <typename Stream>
  inline static void write(Stream&, const tptio::detail::HeaderStamp&) {}
  inline static uint32_t serializedLength(const tptio::detail::HeaderStamp&) { return 12; }
};
}  // namespace ros::serialization

namespace tptio {

namespace {

constexpr const char* kImageType = "sensor_msgs/Image";
constexpr const char* kCompressedType = "sensor_msgs/CompressedImage";
constexpr const char* kImuType = "sensor_msgs/Imu";

Timestamp toNs(const ros::Time& t) { return static_cast<Timestamp>(t.toNSec()); }

ros::Time fromNs(Timestamp t, const std::string& what) {
  if (t < 0 || t / kNsPerSecond > 0xFFFFFFFFLL)
    throw InputError(what + ": timestamp " + std::to_string(t) + " ns cannot be stored in a ROS time");
  ros::Time rt;
  rt.fromNSec(static_cast<std::uint64_t>(t));
  return rt;
}

Timestamp stampOr(std::uint32_t sec, std::uint32_t nsec, const ros::Time& bag_time, std::size_t& zero_count) {
  if (sec == 0 && nsec == 0) {
    ++zero_count;
    return toNs(bag_time);
  }
  return static_cast<Timestamp>(sec) * kNsPerSecond + nsec;
}

void openBag(rosbag::Bag& bag, const std::string& path) {
  std::error_code ec;
  if (!fs::is_regular_file(path, ec)) throw InputError(path + ": no such bag file");
  checkBagStructure(path);  // rosbag_storage trusts the file's lengths and positions (bag_check.h)
  try {
    bag.open(path, rosbag::bagmode::Read);
  } catch (const std::exception& e) {  // BagException, or std::runtime_error for an out-of-range time
    throw InputError(path + ": not a readable ROS1 bag: " + e.what());
  }
}

struct TopicType {
  std::string topic, datatype;
  bool operator<(const TopicType& o) const { return topic < o.topic || (topic == o.topic && datatype < o.datatype); }
};

std::set<TopicType> topicsOf(const rosbag::Bag& bag) {
  rosbag::View all(bag);
  std::set<TopicType> out;
  for (const rosbag::ConnectionInfo* c : all.getConnections()) out.insert({c->topic, c->datatype});
  return out;
}

std::string listTopics(const std::set<TopicType>& topics, const std::set<std::string>& types = {}) {
  std::string s;
  for (const auto& t : topics) {
    if (!types.empty() && !types.count(t.datatype)) continue;
    s += (s.empty() ? "" : ", ") + t.topic + " (" + t.datatype + ")";
  }
  return s.empty() ? "none" : s;
}

// Picks the topic of one of `types`: the requested one (checked), or the only candidate.
std::string chooseTopic(const std::string& path, const std::set<TopicType>& topics, const std::string& requested,
                        const std::set<std::string>& types, const std::string& what, const std::string& option,
                        std::string* datatype) {
  std::string expected;
  for (const auto& t : types) expected += (expected.empty() ? "" : " or ") + t;
  if (!requested.empty()) {
    bool found = false;
    for (const auto& t : topics) {
      if (t.topic != requested) continue;
      found = true;
      if (!types.count(t.datatype))
        throw InputError(path + ": topic " + requested + " has message type " + t.datatype + ", expected " +
                         expected + " for the " + what + " (" + what + " topics in the bag: " +
                         listTopics(topics, types) + ")");
      *datatype = t.datatype;
    }
    if (!found)
      throw InputError(path + ": no topic " + requested + " in the bag (" + what +
                       " topics: " + listTopics(topics, types) + "; all topics: " + listTopics(topics) + ")");
    return requested;
  }
  std::vector<TopicType> cands;
  for (const auto& t : topics)
    if (types.count(t.datatype)) cands.push_back(t);
  if (cands.empty())
    throw InputError(path + ": no " + expected + " topic for the " + what + " in the bag (topics: " +
                     listTopics(topics) + ")");
  if (cands.size() > 1)
    throw InputError(path + ": " + std::to_string(cands.size()) + " " + what + " topics, choose one with " + option +
                     ": " + listTopics(topics, types));
  *datatype = cands.front().datatype;
  return cands.front().topic;
}

double medianRate(std::vector<Timestamp> t) {
  if (t.size() < 2) return 0;
  std::vector<Timestamp> dts;
  for (std::size_t i = 1; i < t.size(); ++i) dts.push_back(t[i] - t[i - 1]);
  const std::size_t mid = dts.size() / 2;
  std::nth_element(dts.begin(), dts.begin() + static_cast<std::ptrdiff_t>(mid), dts.end());
  return dts[mid] > 0 ? 1e9 / static_cast<double>(dts[mid]) : 0.0;
}

// ROS deserialization resizes strings and arrays to the length found in the data before checking
// it, so a message of another type filed under the topic (or a corrupt one) can cost gigabytes:
// the lengths are checked on the raw bytes first (bag_check.h).
std::string lengthProblem(const rosbag::MessageInstance& m) {
  std::vector<std::uint8_t> raw(m.size());
  ros::serialization::OStream os(raw.data(), static_cast<std::uint32_t>(raw.size()));
  m.write(os);
  return messageLengthProblem(m.getDataType(), m.getMD5Sum(), raw.data(), raw.size());
}

LoadedImage decodeInstance(const rosbag::MessageInstance& m, bool color_to_gray, const std::string& where) {
  try {
    if (const std::string problem = lengthProblem(m); !problem.empty())
      return failed(where, "cannot deserialize the message as " + m.getDataType() +
                               " (wrong message type or corrupt message): " + problem);
    if (m.getDataType() == kImageType) {
      auto msg = m.instantiate<sensor_msgs::Image>();
      if (!msg) return failed(where, "message is not a sensor_msgs/Image (md5 mismatch)");
      return decodeRawImage(msg->encoding, msg->width, msg->height, msg->step, msg->is_bigendian != 0,
                            msg->data.data(), msg->data.size(), color_to_gray, where);
    }
    if (m.getDataType() == kCompressedType) {
      auto msg = m.instantiate<sensor_msgs::CompressedImage>();
      if (!msg) return failed(where, "message is not a sensor_msgs/CompressedImage (md5 mismatch)");
      return decodeCompressedImage(msg->format, msg->data.data(), msg->data.size(), color_to_gray, where);
    }
    return failed(where, "message type " + m.getDataType() + " is not an image");
  } catch (const std::exception& e) {
    return failed(where, "cannot deserialize the message as " + m.getDataType() +
                             " (wrong message type or corrupt message): " + e.what());
  }
}

}  // namespace

bool rosbagSupported() { return true; }

BagInfo readBagInfo(const std::string& path) {
  rosbag::Bag bag;
  openBag(bag, path);
  BagInfo info;
  info.path = path;
  try {
    std::map<std::string, BagTopicInfo> by_topic;
    std::map<std::string, std::vector<Timestamp>> times;
    rosbag::View view(bag);
    for (const rosbag::MessageInstance& m : view) {
      BagTopicInfo& t = by_topic[m.getTopic()];
      if (t.topic.empty()) {
        t.topic = m.getTopic();
        t.datatype = m.getDataType();
        if (t.datatype == kImageType || t.datatype == kCompressedType) {
          const LoadedImage li = decodeInstance(m, true, path + ":" + t.topic);
          if (li.ok()) {
            t.image_format = std::to_string(li.image.cols) + "x" + std::to_string(li.image.rows) + " ";
            if (t.datatype == kImageType) {
              auto msg = m.instantiate<sensor_msgs::Image>();
              t.image_format += msg ? msg->encoding : "?";
            } else {
              auto msg = m.instantiate<sensor_msgs::CompressedImage>();
              t.image_format += (msg ? msg->format : std::string("?")) + ", " + std::to_string(li.bit_depth) + "-bit";
            }
          } else {
            t.image_format = "undecodable: " + li.error;
          }
        }
      } else if (t.datatype != m.getDataType() && t.datatype.find(m.getDataType()) == std::string::npos) {
        t.datatype += "|" + m.getDataType();
      }
      const Timestamp tn = toNs(m.getTime());
      times[t.topic].push_back(tn);
      ++t.messages;
      ++info.messages;
    }
    for (auto& [name, t] : by_topic) {
      const auto& ts = times[name];
      t.first = ts.front();
      t.last = ts.back();
      t.rate_hz = medianRate(ts);
      info.topics.push_back(t);
    }
    if (info.messages > 0) {
      info.begin = toNs(view.getBeginTime());
      info.end = toNs(view.getEndTime());
    }
  } catch (const std::exception& e) {  // BagException, ros::serialization exceptions, out-of-range times
    throw InputError(path + ": cannot read bag: " + e.what());
  }
  return info;
}

struct RosbagSequence::Impl {
  rosbag::Bag bag;
  std::vector<rosbag::MessageInstance> images;  ///< index entries only; frames_[i] -> images[i]
  mutable std::mutex mutex;  ///< rosbag::Bag keeps a read buffer: one reader at a time
};

RosbagSequence::RosbagSequence(const std::string& path, const SequenceOptions& options)
    : impl_(std::make_unique<Impl>()), path_(path), options_(options) {
  openBag(impl_->bag, path);
  const Timestamp shift = fromSeconds(options.dataset.timeshift_cam_imu);
  try {
    const auto topics = topicsOf(impl_->bag);
    image_topic_ = chooseTopic(path, topics, options.image_topic, {kImageType, kCompressedType}, "camera",
                               "--image-topic", &image_type_);
    std::string imu_type;
    imu_topic_ = chooseTopic(path, topics, options.imu_topic, {kImuType}, "IMU", "--imu-topic", &imu_type);

    // IMU: deserialize every message (small), keep finite ones, sort by stamp, drop repeats.
    {
      rosbag::View view(impl_->bag, rosbag::TopicQuery(imu_topic_));
      for (const rosbag::MessageInstance& m : view) {
        if (m.getDataType() != kImuType)
          throw InputError(path + ": topic " + imu_topic_ + " holds a " + m.getDataType() +
                           " message, expected sensor_msgs/Imu");
        if (const std::string problem = lengthProblem(m); !problem.empty())
          throw InputError(path + ": topic " + imu_topic_ + ": message does not match sensor_msgs/Imu: " + problem);
        auto msg = m.instantiate<sensor_msgs::Imu>();
        if (!msg) throw InputError(path + ": topic " + imu_topic_ + ": message does not match sensor_msgs/Imu");
        ++stats_.imu_messages;
        ImuSample s;
        s.t = stampOr(msg->header.stamp.sec, msg->header.stamp.nsec, m.getTime(), stats_.imu_zero_stamp);
        s.gyro = Vec3(msg->angular_velocity.x, msg->angular_velocity.y, msg->angular_velocity.z);
        s.accel = Vec3(msg->linear_acceleration.x, msg->linear_acceleration.y, msg->linear_acceleration.z);
        const std::string problem = imuValueProblem(s, options.dataset);
        if (!problem.empty()) {
          if (++stats_.imu_non_finite <= options.dataset.max_warnings_per_file)
            TPTIO_LOG(Warn) << path << ":" << imu_topic_ << "#" << stats_.imu_messages - 1 << ": " << problem
                            << "; message skipped";
          continue;
        }
        imu_.push_back(s);
      }
      std::stable_sort(imu_.begin(), imu_.end(), [](const ImuSample& a, const ImuSample& b) { return a.t < b.t; });
      const auto end = std::unique(imu_.begin(), imu_.end(),
                                   [](const ImuSample& a, const ImuSample& b) { return a.t == b.t; });
      stats_.imu_duplicates = static_cast<std::size_t>(imu_.end() - end);
      imu_.erase(end, imu_.end());
    }

    // Frames: read only each message's header stamp; keep the index entry for loadFrame.
    {
      struct Entry {
        Timestamp t;
        std::size_t n;  // message number on the topic
        std::size_t k;  // into `instances`
      };
      std::vector<Entry> entries;
      std::vector<rosbag::MessageInstance> instances;
      rosbag::View view(impl_->bag, rosbag::TopicQuery(image_topic_));
      std::size_t n = 0;
      for (const rosbag::MessageInstance& m : view) {
        if (m.getDataType() != image_type_)
          throw InputError(path + ": topic " + image_topic_ + " holds a " + m.getDataType() + " message, expected " +
                           image_type_);
        auto stamp = m.instantiate<detail::HeaderStamp>();
        ++stats_.image_messages;
        entries.push_back({stampOr(stamp->sec, stamp->nsec, m.getTime(), stats_.image_zero_stamp), n++,
                           instances.size()});
        instances.push_back(m);
      }
      std::stable_sort(entries.begin(), entries.end(), [](const Entry& a, const Entry& b) { return a.t < b.t; });
      for (std::size_t i = 0; i < entries.size(); ++i) {
        if (i > 0 && entries[i].t == entries[i - 1].t) {
          ++stats_.image_duplicates;
          continue;
        }
        FrameRef f;
        f.t_file = entries[i].t;
        f.t = entries[i].t + shift;
        f.path = path + ":" + image_topic_ + "#" + std::to_string(entries[i].n);
        f.csv_line = 0;
        frames_.push_back(f);
        impl_->images.push_back(instances[entries[i].k]);
      }
    }
  } catch (const rosbag::BagException& e) {
    throw InputError(path + ": cannot read bag: " + e.what());
  } catch (const InputError&) {
    throw;
  } catch (const std::exception& e) {  // e.g. ros::serialization::StreamOverrunException: a short message
    throw InputError(path + ": cannot read bag (malformed message): " + e.what());
  }
  if (imu_.empty()) throw InputError(path + ": topic " + imu_topic_ + " has no usable IMU message");
  if (frames_.empty()) throw InputError(path + ": topic " + image_topic_ + " has no image message");
  if (stats_.imu_duplicates + stats_.imu_non_finite + stats_.image_duplicates > 0)
    TPTIO_LOG(Warn) << path << ": dropped " << stats_.imu_duplicates << " IMU messages with a repeated stamp, "
                    << stats_.imu_non_finite << " with NaN/inf or absurd values, " << stats_.image_duplicates
                    << " images with a repeated stamp";
  if (stats_.image_zero_stamp + stats_.imu_zero_stamp > 0)
    TPTIO_LOG(Warn) << path << ": " << stats_.image_zero_stamp << " image and " << stats_.imu_zero_stamp
                    << " IMU messages have header.stamp 0; their bag time is used";
  stream_ = mergeStream(imu_, frames_);
}

RosbagSequence::~RosbagSequence() = default;

std::string RosbagSequence::describe() const {
  return "ROS1 bag " + path_ + " (camera " + image_topic_ + " " + image_type_ + ", IMU " + imu_topic_ + ")";
}

LoadedImage RosbagSequence::loadFrame(std::size_t i) const {
  if (i >= frames_.size())
    throw std::out_of_range("RosbagSequence::loadFrame: index " + std::to_string(i) + " >= " +
                            std::to_string(frames_.size()));
  std::lock_guard<std::mutex> lock(impl_->mutex);
  LoadedImage li = decodeInstance(impl_->images[i], options_.dataset.color_to_gray, frames_[i].path);
  if (li.converted_to_gray) {
    static std::once_flag once;
    std::call_once(once, [&] { TPTIO_LOG(Info) << path_ << ": color images converted to one 8-bit channel"; });
  }
  return li;
}

CalibrationFiles RosbagSequence::calibrationFiles() const { return calibrationFilesFor(path_); }

ConvertStats writeSequenceToBag(const Sequence& seq, const std::string& bag_path, const BagWriteOptions& options,
                                const ConvertProgress& progress) {
  ConvertStats st;
  rosbag::Bag bag;
  try {
    bag.open(bag_path, rosbag::bagmode::Write);
  } catch (const rosbag::BagException& e) {
    throw InputError(bag_path + ": cannot create bag: " + e.what());
  }
  if (options.lz4) bag.setCompression(rosbag::compression::LZ4);
  try {
    // Write in time order (IMU first at equal times), as a recorder would have.
    const auto& frames = seq.frames();
    const auto& imu = seq.imu();
    std::uint32_t imu_seq = 0, image_seq = 0;
    for (const Measurement& m : seq.stream()) {
      if (m.kind == Measurement::Kind::Imu) {
        const ImuSample& s = imu[m.index];
        sensor_msgs::Imu msg;
        msg.header.seq = imu_seq++;
        msg.header.stamp = fromNs(s.t, bag_path);
        msg.header.frame_id = options.imu_frame_id;
        msg.orientation.w = 1.0;
        msg.orientation_covariance[0] = -1.0;  // REP 145: no orientation estimate
        msg.angular_velocity.x = s.gyro.x();
        msg.angular_velocity.y = s.gyro.y();
        msg.angular_velocity.z = s.gyro.z();
        msg.linear_acceleration.x = s.accel.x();
        msg.linear_acceleration.y = s.accel.y();
        msg.linear_acceleration.z = s.accel.z();
        bag.write(options.imu_topic, msg.header.stamp, msg);
        ++st.imu_written;
        continue;
      }
      const FrameRef& f = frames[m.index];
      const LoadedImage li = seq.loadFrame(m.index);
      const bool ok = li.ok() && li.image.channels() == 1 && (li.image.depth() == CV_8U || li.image.depth() == CV_16U);
      if (!ok) {
        TPTIO_LOG(Warn) << (li.ok() ? f.path + ": not a 1-channel 8/16-bit image" : li.error) << "; frame skipped";
        ++st.frames_skipped;
      } else {
        sensor_msgs::Image msg;
        msg.header.seq = image_seq++;
        msg.header.stamp = fromNs(f.t_file, bag_path);
        msg.header.frame_id = options.image_frame_id;
        msg.height = static_cast<std::uint32_t>(li.image.rows);
        msg.width = static_cast<std::uint32_t>(li.image.cols);
        const bool sixteen = li.image.depth() == CV_16U;
        msg.encoding = sixteen ? "mono16" : "mono8";
        msg.is_bigendian = hostIsBigEndian() ? 1 : 0;
        const std::size_t row = static_cast<std::size_t>(li.image.cols) * (sixteen ? 2 : 1);
        msg.step = static_cast<std::uint32_t>(row);
        msg.data.resize(row * static_cast<std::size_t>(li.image.rows));
        for (int r = 0; r < li.image.rows; ++r) std::memcpy(msg.data.data() + row * r, li.image.ptr(r), row);
        bag.write(options.image_topic, msg.header.stamp, msg);
        ++st.frames_written;
      }
      if (progress) progress(st.frames_written + st.frames_skipped, frames.size());
    }
    bag.close();
  } catch (const rosbag::BagException& e) {
    throw InputError(bag_path + ": cannot write bag: " + e.what());
  }
  return st;
}

#endif  // TPTIO_HAVE_ROSBAG

}  // namespace tptio
