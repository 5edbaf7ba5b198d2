#include "tptio/data/dataset_info.h"

#include <cinttypes>
#include <cmath>
#include <cstdio>
#include <sstream>

#include "tptio/core/error.h"
#include "tptio/data/rosbag_sequence.h"

namespace tptio {
namespace {

std::string fmt(const char* f, double v) {
  char buf[64];
  std::snprintf(buf, sizeof buf, f, v);
  return buf;
}

std::string badRows(const CsvStats& st) {
  return st.skipped() == 0 ? "none" : std::to_string(st.skipped()) + " skipped (" + st.summary() + ")";
}

// "covers all frames" / "covers 0.4 of 0.95 s of the frames" / "does not overlap the frames".
std::string coverage(const TimeSpan& stream, const TimeSpan& frames) {
  const TimeSpan ov = stream.overlap(frames);
  if (ov.empty) return "does not overlap the frames";
  if (ov.begin == frames.begin && ov.end == frames.end) return "covers all frames";
  return "covers " + fmt("%.3f", ov.seconds()) + " s of the " + fmt("%.3f", frames.seconds()) +
         " s of frames (" + formatSpan(ov) + ")";
}

}  // namespace

std::string formatEpochMs(Timestamp t) {
  const bool neg = t < 0;
  const std::uint64_t a = neg ? static_cast<std::uint64_t>(-(t + 1)) + 1 : static_cast<std::uint64_t>(t);
  const std::uint64_t ms = (a + 500000) / 1000000;
  char buf[48];
  std::snprintf(buf, sizeof buf, "%s%" PRIu64 ".%03" PRIu64, neg ? "-" : "", ms / 1000, ms % 1000);
  return buf;
}

std::string formatSpan(const TimeSpan& s) {
  if (s.empty) return "empty";
  return formatEpochMs(s.begin) + " .. " + formatEpochMs(s.end) + " s (" + fmt("%.3f", s.seconds()) + " s)";
}

std::string summarizeCamera(const CameraCalibration& c) {
  std::ostringstream os;
  const CameraModel& m = c.camera;
  os << "pinhole " << distortionName(m.distortion()) << " " << m.width() << "x" << m.height() << ", f = ["
     << fmt("%.3f", m.fx()) << ", " << fmt("%.3f", m.fy()) << "], c = [" << fmt("%.3f", m.cx()) << ", "
     << fmt("%.3f", m.cy()) << "]";
  const SE3 T_i_c = c.T_c_i.inverse();
  os << ", camera origin in the IMU frame [" << fmt("%.4f", T_i_c.t.x()) << ", " << fmt("%.4f", T_i_c.t.y())
     << ", " << fmt("%.4f", T_i_c.t.z()) << "] m, rotation " << fmt("%.2f", so3::log(T_i_c.q).norm() * 180.0 / M_PI)
     << " deg, timeshift " << fmt("%.6g", c.timeshift_cam_imu) << " s";
  if (c.rate_hz > 0) os << ", " << fmt("%g", c.rate_hz) << " Hz";
  if (!c.rostopic.empty()) os << ", topic " << c.rostopic;
  return os.str();
}

std::string summarizeImu(const ImuCalibration& c) {
  std::ostringstream os;
  os << fmt("%g", c.update_rate) << " Hz, gyro noise " << fmt("%.3e", c.gyroscope_noise_density)
     << " rad/s/sqrt(Hz), gyro walk " << fmt("%.3e", c.gyroscope_random_walk)
     << " rad/s^2/sqrt(Hz), accel noise " << fmt("%.3e", c.accelerometer_noise_density)
     << " m/s^2/sqrt(Hz), accel walk " << fmt("%.3e", c.accelerometer_random_walk) << " m/s^3/sqrt(Hz)";
  if (!c.rostopic.empty()) os << ", topic " << c.rostopic;
  return os.str();
}

void describeStreams(const Sequence& seq, const DatasetInfoOptions& opt, std::ostream& os) {
  const auto* euroc = dynamic_cast<const EurocSequence*>(&seq);
  const auto* bag = dynamic_cast<const RosbagSequence*>(&seq);
  if (euroc)
    os << "dataset: " << euroc->dataset().dir() << " (EuRoC/ASL layout, mav0 = " << euroc->dataset().mav0() << ")\n";
  else
    os << "dataset: " << seq.describe() << "\n";

  const std::optional<ImageFormat> format = seq.firstFrameFormat();
  os << "camera: " << seq.frames().size() << " frames";
  if (format)
    os << ", " << format->describe();
  else
    os << ", image format unknown (none of the first frames could be loaded)";
  if (seq.frames().size() > 1) os << ", " << fmt("%.2f", seq.frameRateHz()) << " Hz (median interval)";
  os << "\n  time span: " << formatSpan(seq.frameSpan()) << "\n";
  if (euroc) {
    const CsvStats& st = euroc->dataset().frameStats();
    os << "  bad rows in " << st.file << ": " << badRows(st) << "\n";
  } else if (bag) {
    const BagReadStats& st = bag->stats();
    os << "  messages on " << bag->imageTopic() << ": " << st.image_messages << ", dropped " << st.image_duplicates
       << " with a repeated time; " << st.image_zero_stamp << " with a zero header stamp (bag time used)\n";
  }
  if (format && format->bit_depth == 8)
    os << "  note: 8-bit images (thermal cameras normally record 16-bit; tracking runs on them as they are)\n";

  if (opt.check_images) {
    // One image at a time (lazy loading): memory stays flat on long sequences.
    long unreadable = 0, mismatched = 0;
    std::string first_problem;
    for (std::size_t i = 0; i < seq.frames().size(); ++i) {
      const LoadedImage li = seq.loadFrame(i);
      std::string problem;
      if (!li.ok()) {
        ++unreadable;
        problem = li.error;
      } else if (format) {
        const std::string what = checkImage(li.image, format->width, format->height, format->bit_depth);
        if (!what.empty()) {
          ++mismatched;
          problem = seq.frames()[i].path + ": " + what;
        }
      }
      if (!problem.empty() && first_problem.empty()) first_problem = problem;
    }
    os << "  image check: " << seq.frames().size() << " images, " << unreadable << " unreadable, " << mismatched
       << " with another size/depth than the first";
    if (!first_problem.empty()) os << " (first: " << first_problem << ")";
    os << "\n";
  }

  os << "IMU: " << seq.imu().size() << " samples";
  if (seq.imu().size() > 1) {
    Timestamp gap_at = 0;
    const Timestamp gap = seq.imuMaxGap(&gap_at);
    os << ", " << fmt("%.2f", seq.imuRateHz()) << " Hz (median interval), largest gap "
       << fmt("%.1f", toSeconds(gap) * 1e3) << " ms at " << formatEpochMs(gap_at) << " s";
  }
  os << "\n  time span: " << formatSpan(seq.imuSpan()) << "\n";
  if (euroc) {
    const CsvStats& st = euroc->dataset().imuStats();
    os << "  bad rows in " << st.file << ": " << badRows(st) << "\n";
  } else if (bag) {
    const BagReadStats& st = bag->stats();
    os << "  messages on " << bag->imuTopic() << ": " << st.imu_messages << ", dropped " << st.imu_duplicates
       << " with a repeated time and " << st.imu_non_finite << " with NaN/inf or absurd values; " << st.imu_zero_stamp
       << " with a zero header stamp (bag time used)\n";
  }

  const TimeSpan fr = seq.frameSpan(), im = seq.imuSpan();
  const TimeSpan ov = fr.overlap(im);
  os << "overlap camera/IMU: " << (ov.empty ? std::string("none") : formatSpan(ov)) << "; the IMU "
     << coverage(im, fr) << "\n";
}

void describeBagTopics(const std::string& path, std::ostream& os) {
  const BagInfo info = readBagInfo(path);
  TimeSpan span;
  if (info.messages > 0) span = TimeSpan{info.begin, info.end, false};
  os << "bag: " << info.path << ": " << info.messages << " messages, " << info.topics.size() << " topics, "
     << formatSpan(span) << "\n";
  for (const BagTopicInfo& t : info.topics) {
    os << "  " << t.topic << " [" << t.datatype << "]: " << t.messages << " messages";
    if (t.rate_hz > 0) os << ", " << fmt("%.2f", t.rate_hz) << " Hz";
    if (!t.image_format.empty()) os << ", " << t.image_format;
    os << "\n";
  }
}

void describeGroundTruth(const Sequence& seq, std::ostream& os) {
  const auto* euroc = dynamic_cast<const EurocSequence*>(&seq);
  if (seq.hasGroundTruth()) {
    os << "ground truth: " << seq.groundTruth().size() << " rows";
    if (euroc) os << " in " << euroc->dataset().groundTruthStats().file;
    os << "\n  time span: " << formatSpan(seq.groundTruthSpan()) << "; " << coverage(seq.groundTruthSpan(), seq.frameSpan())
       << "\n";
    if (euroc) os << "  bad rows: " << badRows(euroc->dataset().groundTruthStats()) << "\n";
  } else if (euroc && euroc->dataset().groundTruthStats().present) {
    const CsvStats& st = euroc->dataset().groundTruthStats();
    os << "ground truth: " << st.file << " has no usable row (" << badRows(st) << ")\n";
  } else if (euroc) {
    os << "ground truth: none in mav0 (no state_groundtruth_estimate0/data.csv)\n";
  } else {
    os << "ground truth: none in the sequence\n";
  }
}

bool describeCalibration(const Sequence& ds, std::ostream& os) {
  const CalibrationFiles files = ds.calibrationFiles();
  bool valid = true;
  os << "calibration:\n";
  auto show = [&](const char* what, const std::string& file, auto&& load, auto&& summary) {
    if (file.empty()) return;
    try {
      os << "  " << what << " " << file << ": " << summary(load(file)) << "\n";
    } catch (const InputError& e) {
      os << "  " << what << " " << file << ": INVALID: " << e.what() << "\n";
      valid = false;
    }
  };
  show("Kalibr camchain", files.camchain, [](const std::string& f) { return loadCamchain(f); }, summarizeCamera);
  show("Kalibr imu", files.imu_yaml, [](const std::string& f) { return loadImuYaml(f); }, summarizeImu);
  show("EuRoC camera", files.euroc_camera, [](const std::string& f) { return loadEurocCameraYaml(f); },
       summarizeCamera);
  show("EuRoC IMU", files.euroc_imu, [](const std::string& f) { return loadEurocImuYaml(f); }, summarizeImu);
  os << "  camera calibration used: "
     << (files.hasCamera() ? (files.camchain.empty() ? files.euroc_camera : files.camchain)
                           : std::string("none found (camchain.yaml, camchain-*.yaml, mav0/cam0/sensor.yaml)"))
     << "\n";
  os << "  IMU calibration used: "
     << (files.hasImu() ? (files.imu_yaml.empty() ? files.euroc_imu : files.imu_yaml)
                        : std::string("none found (imu.yaml, imu-*.yaml, mav0/imu0/sensor.yaml)"))
     << "\n";
  if (!valid) return false;

  // Consistency between the calibration used and the data.
  const DatasetCalibration calib = loadDatasetCalibration(files);
  const std::optional<ImageFormat> format = ds.firstFrameFormat();
  if (calib.camera && format &&
      (calib.camera->camera.width() != format->width || calib.camera->camera.height() != format->height))
    os << "  WARNING: calibrated resolution " << calib.camera->camera.width() << "x" << calib.camera->camera.height()
       << " differs from the images (" << format->width << "x" << format->height << ")\n";
  if (calib.imu && ds.imu().size() > 1 &&
      std::fabs(calib.imu->update_rate - ds.imuRateHz()) > 0.05 * calib.imu->update_rate)
    os << "  WARNING: calibrated IMU rate " << fmt("%g", calib.imu->update_rate) << " Hz differs from the data ("
       << fmt("%.2f", ds.imuRateHz()) << " Hz)\n";
  return true;
}

}  // namespace tptio
