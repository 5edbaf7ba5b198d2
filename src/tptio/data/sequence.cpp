#include "tptio/data/sequence.h"

#include <opencv2/imgcodecs.hpp>

#include <algorithm>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <fstream>

#include "tptio/core/error.h"
#include "tptio/core/log.h"
#include "tptio/data/rosbag_sequence.h"

namespace tptio {
namespace fs = std::filesystem;

namespace {


// Shortest text that reads back as the same double.
std::string exact(double v) {
  char buf[40];
  for (int prec = 15; prec <= 17; ++prec) {
    std::snprintf(buf, sizeof buf, "%.*g", prec, v);
    if (std::strtod(buf, nullptr) == v) break;
  }
  return buf;
}

void createDirs(const fs::path& p) {
  std::error_code ec;
  fs::create_directories(p, ec);
  if (ec) throw InputError(p.string() + ": cannot create folder: " + ec.message());
}

std::ofstream openOut(const fs::path& p) {
  std::ofstream out(p, std::ios::binary | std::ios::trunc);
  if (!out) throw InputError(p.string() + ": cannot create file");
  return out;
}

void copyIfAny(const std::string& from, const fs::path& to, ConvertStats& st) {
  if (from.empty()) return;
  std::error_code ec;
  createDirs(to.parent_path());
  fs::copy_file(from, to, fs::copy_options::overwrite_existing, ec);
  if (ec) {
    TPTIO_LOG(Warn) << from << ": not copied to " << to.string() << ": " << ec.message();
    return;
  }
  st.calibration_copied.push_back(to.string());
}

}  // namespace

std::optional<ImageFormat> Sequence::firstFrameFormat() const {
  for (std::size_t i = 0; i < frames().size() && i < 10; ++i) {
    const LoadedImage li = loadFrame(i);
    if (li.ok()) return imageFormatOf(li.image, kind() == "euroc" ? frames()[i].path : "");
  }
  return std::nullopt;
}

TimeSpan Sequence::imuSpan() const { return spanOf(imu()); }
TimeSpan Sequence::frameSpan() const { return spanOf(frames()); }
TimeSpan Sequence::groundTruthSpan() const { return spanOf(groundTruth()); }
double Sequence::imuRateHz() const { return rateOf(imu()); }
double Sequence::frameRateHz() const { return rateOf(frames()); }

Timestamp Sequence::imuMaxGap(Timestamp* at) const {
  const auto& s = imu();
  Timestamp gap = 0, start = s.empty() ? 0 : s.front().t;
  for (std::size_t i = 1; i < s.size(); ++i)
    if (s[i].t - s[i - 1].t > gap) {
      gap = s[i].t - s[i - 1].t;
      start = s[i - 1].t;
    }
  if (at) *at = start;
  return gap;
}

std::vector<Measurement> mergeStream(const std::vector<ImuSample>& imu, const std::vector<FrameRef>& frames) {
  std::vector<Measurement> out;
  out.reserve(imu.size() + frames.size());
  std::size_t i = 0, k = 0;
  while (i < imu.size() || k < frames.size()) {
    const bool take_imu = k >= frames.size() || (i < imu.size() && imu[i].t <= frames[k].t);
    if (take_imu) {
      out.push_back({Measurement::Kind::Imu, imu[i].t, i});
      ++i;
    } else {
      out.push_back({Measurement::Kind::Image, frames[k].t, k});
      ++k;
    }
  }
  return out;
}

EurocSequence::EurocSequence(const std::string& dir, const DatasetOptions& options) : dataset_(dir, options) {}

std::string EurocSequence::describe() const {
  return "EuRoC folder " + dataset_.dir() + " (" + dataset_.mav0() + ")";
}

bool isRosbagFile(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  if (!in) return false;
  char magic[13] = {0};
  in.read(magic, 13);
  return in.gcount() == 13 && std::string(magic, 13) == "#ROSBAG V2.0\n";
}

CalibrationFiles calibrationFilesFor(const std::string& path) {
  std::error_code ec;
  if (fs::is_directory(path, ec)) return findCalibrationFiles(path);
  // A bag: a folder named like the bag without ".bag" first, then the folder holding the bag.
  const fs::path p(path);
  const fs::path named = p.parent_path() / p.stem();
  if (fs::is_directory(named, ec)) {
    const CalibrationFiles c = findCalibrationFiles(named.string());
    if (c.hasCamera() || c.hasImu()) return c;
  }
  return findCalibrationFiles(p.parent_path().empty() ? std::string(".") : p.parent_path().string());
}

std::unique_ptr<Sequence> openSequence(const std::string& path, const SequenceOptions& options) {
  std::error_code ec;
  if (!fs::exists(path, ec)) throw InputError(path + ": no such file or folder");
  if (fs::is_directory(path, ec)) {
    if (!isEurocFolder(path))
      throw InputError(path + ": not an EuRoC/ASL folder (expected mav0/ with cam0/ and imu0/ inside)");
    return std::make_unique<EurocSequence>(path, options.dataset);
  }
  const bool by_ext = fs::path(path).extension() == ".bag";
  if (isRosbagFile(path) || by_ext) return std::make_unique<RosbagSequence>(path, options);
  throw InputError(path + ": neither an EuRoC/ASL folder nor a ROS1 bag (no '#ROSBAG V2.0' header)");
}

ConvertStats writeSequenceToEuroc(const Sequence& seq, const std::string& out_dir, const ConvertProgress& progress) {
  ConvertStats st;
  const fs::path out(out_dir);
  const fs::path mav0 = out / "mav0";
  std::error_code ec;
  if (fs::exists(mav0, ec)) throw InputError(mav0.string() + ": already exists; choose a new output folder");
  const fs::path cam = mav0 / "cam0", imu = mav0 / "imu0";
  createDirs(cam / "data");
  createDirs(imu);

  {
    std::ofstream csv = openOut(imu / "data.csv");
    csv << "#timestamp [ns],w_RS_S_x [rad s^-1],w_RS_S_y [rad s^-1],w_RS_S_z [rad s^-1],"
           "a_RS_S_x [m s^-2],a_RS_S_y [m s^-2],a_RS_S_z [m s^-2]\n";
    for (const ImuSample& s : seq.imu()) {
      csv << s.t << ',' << exact(s.gyro.x()) << ',' << exact(s.gyro.y()) << ',' << exact(s.gyro.z()) << ','
          << exact(s.accel.x()) << ',' << exact(s.accel.y()) << ',' << exact(s.accel.z()) << '\n';
      ++st.imu_written;
    }
    if (!csv) throw InputError((imu / "data.csv").string() + ": write failed");
  }

  {
    std::ofstream csv = openOut(cam / "data.csv");
    csv << "#timestamp [ns],filename\n";
    const auto& frames = seq.frames();
    for (std::size_t i = 0; i < frames.size(); ++i) {
      const LoadedImage li = seq.loadFrame(i);
      bool ok = li.ok() && li.image.channels() == 1 &&
                (li.image.depth() == CV_8U || li.image.depth() == CV_16U);
      if (!ok) {
        TPTIO_LOG(Warn) << (li.ok() ? frames[i].path + ": not a 1-channel 8/16-bit image" : li.error)
                        << "; frame skipped";
      } else {
        const std::string name = std::to_string(frames[i].t_file) + ".png";
        const fs::path file = cam / "data" / name;
        bool written = false;
        try {
          written = cv::imwrite(file.string(), li.image);
        } catch (const cv::Exception& e) {
          TPTIO_LOG(Warn) << file.string() << ": " << e.what();
        }
        if (!written) throw InputError(file.string() + ": cannot write PNG");
        csv << frames[i].t_file << ',' << name << '\n';
      }
      ok ? ++st.frames_written : ++st.frames_skipped;
      if (progress) progress(i + 1, frames.size());
    }
    if (!csv) throw InputError((cam / "data.csv").string() + ": write failed");
  }

  if (seq.hasGroundTruth()) {
    const fs::path gt_dir = mav0 / "state_groundtruth_estimate0";
    createDirs(gt_dir);
    std::ofstream csv = openOut(gt_dir / "data.csv");
    csv << "#timestamp, p_RS_R_x [m], p_RS_R_y [m], p_RS_R_z [m], q_RS_w [], q_RS_x [], q_RS_y [], q_RS_z [], "
           "v_RS_R_x [m s^-1], v_RS_R_y [m s^-1], v_RS_R_z [m s^-1], b_w_RS_S_x [rad s^-1], "
           "b_w_RS_S_y [rad s^-1], b_w_RS_S_z [rad s^-1], b_a_RS_S_x [m s^-2], b_a_RS_S_y [m s^-2], "
           "b_a_RS_S_z [m s^-2]\n";
    for (const NavState& s : seq.groundTruth()) {
      const Vec3& p = s.T_w_b.t;
      const Quat& q = s.T_w_b.q;
      csv << s.t;
      for (double v : {p.x(), p.y(), p.z(), q.w(), q.x(), q.y(), q.z(), s.v_w.x(), s.v_w.y(), s.v_w.z(),
                       s.bias_gyro.x(), s.bias_gyro.y(), s.bias_gyro.z(), s.bias_accel.x(), s.bias_accel.y(),
                       s.bias_accel.z()})
        csv << ',' << exact(v);
      csv << '\n';
      ++st.ground_truth_written;
    }
  }

  const CalibrationFiles cal = seq.calibrationFiles();
  if (!cal.camchain.empty()) copyIfAny(cal.camchain, out / fs::path(cal.camchain).filename(), st);
  if (!cal.imu_yaml.empty()) copyIfAny(cal.imu_yaml, out / fs::path(cal.imu_yaml).filename(), st);
  copyIfAny(cal.euroc_camera, cam / "sensor.yaml", st);
  copyIfAny(cal.euroc_imu, imu / "sensor.yaml", st);
  return st;
}

}  // namespace tptio
