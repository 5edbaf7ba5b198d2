// `tptio info DATASET`: what a dataset holds, before running anything on it.
//
// Prints (stdout): frame count, image format (WxH, bit depth, file type), frame rate; IMU sample
// count and rate (from the median interval), largest IMU gap; the time span of each stream and
// their overlap; ground truth (rows, span) or its absence; the calibration files found and a
// one-line summary of each; the bad rows skipped per file. Warnings about bad rows also go to
// stderr as the reader meets them. Exit code 0; 2 when the dataset cannot be opened or a
// calibration file found next to it is malformed (the rest is still printed).
//
// Input kinds: an EuRoC/ASL folder (DIR with mav0/, or mav0 itself). Other kinds (ROS1 bags)
// get their own describe function, selected in runInfo().
#include <algorithm>
#include <cinttypes>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <iostream>
#include <sstream>
#include <string>
#include <vector>

#include "tptio/app/command.h"
#include "tptio/core/error.h"
#include "tptio/core/log.h"
#include "tptio/data/dataset.h"
#include "tptio/results/trajectory_io.h"

namespace tptio::app {
namespace {

namespace fs = std::filesystem;

struct InfoArgs {
  std::string path;
  bool check_images = false;
};

// Epoch seconds with millisecond resolution, computed in integers.
std::string sec(Timestamp t) {
  const bool neg = t < 0;
  const std::uint64_t a = neg ? static_cast<std::uint64_t>(-(t + 1)) + 1 : static_cast<std::uint64_t>(t);
  const std::uint64_t ms = (a + 500000) / 1000000;
  char buf[48];
  std::snprintf(buf, sizeof buf, "%s%" PRIu64 ".%03" PRIu64, neg ? "-" : "", ms / 1000, ms % 1000);
  return buf;
}

std::string fmt(const char* f, double v) {
  char buf[64];
  std::snprintf(buf, sizeof buf, f, v);
  return buf;
}

std::string spanText(const TimeSpan& s) {
  if (s.empty) return "empty";
  return sec(s.begin) + " .. " + sec(s.end) + " s (" + fmt("%.3f", s.seconds()) + " s)";
}

std::string badRows(const CsvStats& st) {
  return st.skipped() == 0 ? "none" : std::to_string(st.skipped()) + " skipped (" + st.summary() + ")";
}

std::string cameraSummary(const CameraCalibration& c) {
  std::ostringstream os;
  const CameraModel& m = c.camera;
  os << "pinhole " << distortionName(m.distortion()) << " " << m.width() << "x" << m.height()
     << ", f = [" << fmt("%.3f", m.fx()) << ", " << fmt("%.3f", m.fy()) << "], c = [" << fmt("%.3f", m.cx())
     << ", " << fmt("%.3f", m.cy()) << "]";
  const SE3 T_i_c = c.T_c_i.inverse();
  os << ", camera in IMU frame t_i_c = [" << fmt("%.4f", T_i_c.t.x()) << ", " << fmt("%.4f", T_i_c.t.y())
     << ", " << fmt("%.4f", T_i_c.t.z()) << "] m, rotation "
     << fmt("%.2f", so3::log(T_i_c.q).norm() * 180.0 / M_PI) << " deg";
  os << ", timeshift " << fmt("%.6g", c.timeshift_cam_imu) << " s";
  if (c.rate_hz > 0) os << ", " << fmt("%g", c.rate_hz) << " Hz";
  if (!c.rostopic.empty()) os << ", topic " << c.rostopic;
  return os.str();
}

std::string imuSummary(const ImuCalibration& c) {
  std::ostringstream os;
  os << fmt("%g", c.update_rate) << " Hz, gyro noise " << fmt("%.3e", c.gyroscope_noise_density)
     << " rad/s/sqrt(Hz), gyro walk " << fmt("%.3e", c.gyroscope_random_walk) << " rad/s^2/sqrt(Hz), accel noise "
     << fmt("%.3e", c.accelerometer_noise_density) << " m/s^2/sqrt(Hz), accel walk "
     << fmt("%.3e", c.accelerometer_random_walk) << " m/s^3/sqrt(Hz)";
  if (!c.rostopic.empty()) os << ", topic " << c.rostopic;
  return os.str();
}

// Trajectory-like files next to the dataset (e.g. groundtruth_tum.txt from OpenVINS).
std::vector<std::string> groundTruthCandidates(const std::string& dir) {
  std::vector<std::string> out;
  std::error_code ec;
  for (const auto& e : fs::directory_iterator(dir, ec)) {
    std::error_code ec2;
    if (!e.is_regular_file(ec2)) continue;
    std::string name = e.path().filename().string();
    std::string lower = name;
    std::transform(lower.begin(), lower.end(), lower.begin(), [](unsigned char c) { return std::tolower(c); });
    const std::string ext = e.path().extension().string();
    if ((ext == ".txt" || ext == ".csv" || ext == ".tum") &&
        (lower.find("groundtruth") != std::string::npos || lower.find("ground_truth") != std::string::npos ||
         lower.rfind("gt", 0) == 0))
      out.push_back(e.path().string());
  }
  std::sort(out.begin(), out.end());
  return out;
}

int describeEuroc(const InfoArgs& a, std::ostream& os) {
  const EurocDataset ds(a.path);
  int rc = kExitOk;
  os << "dataset: " << a.path << " (EuRoC/ASL layout, mav0 = " << ds.mav0() << ")\n";

  // Camera.
  const std::optional<ImageFormat> format = ds.firstFrameFormat();
  os << "camera (cam0): " << ds.frames().size() << " frames";
  if (format)
    os << ", " << format->describe();
  else
    os << ", image format unknown (none of the first frames could be loaded)";
  if (ds.frames().size() > 1)
    os << ", " << fmt("%.2f", ds.frameRateHz()) << " Hz (median interval)";
  os << "\n  time span: " << spanText(ds.frameSpan()) << "\n";
  os << "  bad rows in " << ds.frameStats().file << ": " << badRows(ds.frameStats()) << "\n";
  if (format && format->bit_depth == 8)
    os << "  note: 8-bit images (a thermal camera normally records 16-bit)\n";

  if (a.check_images) {
    // One image at a time (lazy loading): memory stays flat on long sequences.
    long unreadable = 0, mismatched = 0;
    std::string first_problem;
    for (std::size_t i = 0; i < ds.frames().size(); ++i) {
      const LoadedImage li = ds.loadFrame(i);
      std::string problem;
      if (!li.ok()) {
        ++unreadable;
        problem = li.error;
      } else if (format) {
        const std::string what = checkImage(li.image, format->width, format->height, format->bit_depth);
        if (!what.empty()) {
          ++mismatched;
          problem = ds.frames()[i].path + ": " + what;
        }
      }
      if (!problem.empty() && first_problem.empty()) first_problem = problem;
    }
    os << "  image check: " << ds.frames().size() << " loaded, " << unreadable << " unreadable, " << mismatched
       << " with another size/depth";
    if (!first_problem.empty()) os << " (first: " << first_problem << ")";
    os << "\n";
  }

  // IMU.
  os << "IMU (imu0): " << ds.imu().size() << " samples, " << fmt("%.2f", ds.imuRateHz())
     << " Hz (median interval)";
  Timestamp gap_at = 0;
  const Timestamp gap = ds.imuMaxGap(&gap_at);
  if (ds.imu().size() > 1) os << ", largest gap " << fmt("%.1f", toSeconds(gap) * 1e3) << " ms at " << sec(gap_at) << " s";
  os << "\n  time span: " << spanText(ds.imuSpan()) << "\n";
  os << "  bad rows in " << ds.imuStats().file << ": " << badRows(ds.imuStats()) << "\n";

  // Overlap.
  const TimeSpan fr = ds.frameSpan(), im = ds.imuSpan();
  const TimeSpan ov = fr.overlap(im);
  os << "overlap camera/IMU: " << (ov.empty ? std::string("none") : spanText(ov));
  if (!ov.empty) {
    if (ov.begin == fr.begin && ov.end == fr.end)
      os << "; the IMU covers all frames";
    else
      os << "; frames outside the IMU span: " << (fr.begin < im.begin ? "before " + sec(im.begin) + " s " : "")
         << (fr.end > im.end ? "after " + sec(im.end) + " s" : "");
  }
  os << "\n";

  // Ground truth.
  if (ds.hasGroundTruth()) {
    os << "ground truth: " << ds.groundTruth().size() << " rows (" << ds.groundTruthStats().file
       << "), span " << spanText(ds.groundTruthSpan()) << "\n";
    os << "  bad rows: " << badRows(ds.groundTruthStats()) << "\n";
  } else if (ds.groundTruthStats().present) {
    os << "ground truth: " << ds.groundTruthStats().file << " has no usable row ("
       << badRows(ds.groundTruthStats()) << ")\n";
  } else {
    os << "ground truth: none in mav0 (no state_groundtruth_estimate0/data.csv)\n";
  }
  std::vector<std::string> candidates = groundTruthCandidates(ds.dir());
  if (fs::path(ds.mav0()) != fs::path(ds.dir()))
    for (const auto& c : groundTruthCandidates(ds.mav0())) candidates.push_back(c);
  for (const auto& c : candidates) {
    try {
      results::TrajectoryReadReport rep;
      const Trajectory t = results::readTrajectory(c, &rep);
      TimeSpan s;
      if (!t.empty()) s = TimeSpan{t.front().t, t.back().t, false};
      os << "  trajectory file " << c << ": " << t.size() << " poses, " << rep.describe() << ", span "
         << spanText(s) << "\n";
    } catch (const InputError& e) {
      os << "  trajectory file " << c << ": not readable as a trajectory (" << e.what() << ")\n";
    }
  }

  // Calibration.
  const CalibrationFiles files = ds.calibrationFiles();
  os << "calibration:\n";
  auto show = [&](const char* what, const std::string& file, auto&& load, auto&& summary) {
    if (file.empty()) return;
    try {
      os << "  " << what << " " << file << ": " << summary(load(file)) << "\n";
    } catch (const InputError& e) {
      os << "  " << what << " " << file << ": INVALID: " << e.what() << "\n";
      rc = kExitBadInput;
    }
  };
  if (!files.hasCamera() && !files.hasImu()) os << "  none found (camchain.yaml / imu.yaml / sensor.yaml)\n";
  show("Kalibr camchain", files.camchain, [](const std::string& f) { return loadCamchain(f); }, cameraSummary);
  show("Kalibr imu", files.imu_yaml, [](const std::string& f) { return loadImuYaml(f); }, imuSummary);
  show("EuRoC camera", files.euroc_camera, [](const std::string& f) { return loadEurocCameraYaml(f); },
       cameraSummary);
  show("EuRoC IMU", files.euroc_imu, [](const std::string& f) { return loadEurocImuYaml(f); }, imuSummary);
  if (files.hasCamera())
    os << "  used for the camera: " << (files.camchain.empty() ? files.euroc_camera : files.camchain) << "\n";
  else
    os << "  no camera calibration found\n";
  if (files.hasImu())
    os << "  used for the IMU: " << (files.imu_yaml.empty() ? files.euroc_imu : files.imu_yaml) << "\n";
  else
    os << "  no IMU calibration found\n";

  // Consistency between calibration and data.
  try {
    const DatasetCalibration calib = loadDatasetCalibration(files);
    if (calib.camera && format &&
        (calib.camera->camera.width() != format->width || calib.camera->camera.height() != format->height))
      os << "  WARNING: calibrated resolution " << calib.camera->camera.width() << "x"
         << calib.camera->camera.height() << " differs from the images (" << format->width << "x" << format->height
         << ")\n";
    if (calib.imu && ds.imu().size() > 1 &&
        std::fabs(calib.imu->update_rate - ds.imuRateHz()) > 0.05 * calib.imu->update_rate)
      os << "  WARNING: calibrated IMU rate " << fmt("%g", calib.imu->update_rate) << " Hz differs from the data ("
         << fmt("%.2f", ds.imuRateHz()) << " Hz); the data's intervals are used for discretization\n";
  } catch (const InputError&) {
    // Already reported above.
  }
  return rc;
}

bool isRosBag(const std::string& path) {
  std::error_code ec;
  return fs::is_regular_file(path, ec) && fs::path(path).extension() == ".bag";
}

int runInfo(const InfoArgs& a) {
  std::error_code ec;
  if (!fs::exists(a.path, ec)) throw InputError(a.path + ": no such file or folder");
  if (isRosBag(a.path))
    throw InputError(a.path + ": ROS1 bags are not described by 'info' in this build yet "
                              "(convert to an EuRoC/ASL folder, or use a build with bag support)");
  if (!fs::is_directory(a.path, ec))
    throw InputError(a.path + ": expected an EuRoC/ASL dataset folder (DIR with mav0/, or mav0 itself)");
  return describeEuroc(a, std::cout);
}

}  // namespace

void addInfo(CLI::App& app, Registry& reg) {
  auto args = std::make_shared<InfoArgs>();
  auto* sub = app.add_subcommand(
      "info", "describe a dataset: frames, image format, IMU rate, time spans, ground truth, calibration");
  sub->add_option("DATASET", args->path, "EuRoC/ASL folder (containing mav0/, or mav0 itself)")->required();
  sub->add_flag("--check-images", args->check_images,
                "load every image (one at a time) and report unreadable ones and size/depth changes");
  sub->footer(
      "Example: tptio info ../shared/data/euroc_v1_01_excerpt\n"
      "Calibration is looked up as camchain.yaml / camchain-*.yaml and imu.yaml / imu-*.yaml next to\n"
      "mav0 or inside it, then mav0/cam0/sensor.yaml and mav0/imu0/sensor.yaml (EuRoC).");
  reg.push_back({sub, [args] { return runInfo(*args); }});
}

}  // namespace tptio::app
