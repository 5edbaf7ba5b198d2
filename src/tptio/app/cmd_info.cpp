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
#include <cctype>
#include <filesystem>
#include <iostream>
#include <string>
#include <vector>

#include "tptio/app/command.h"
#include "tptio/core/error.h"
#include "tptio/core/log.h"
#include "tptio/data/dataset.h"
#include "tptio/data/dataset_info.h"
#include "tptio/results/trajectory_io.h"

namespace tptio::app {
namespace {

namespace fs = std::filesystem;

struct InfoArgs {
  std::string path;
  bool check_images = false;
};

// Trajectory-like files next to the dataset (e.g. groundtruth_tum.txt as OpenVINS ships it).
std::vector<std::string> trajectoryCandidates(const std::string& dir) {
  std::vector<std::string> out;
  std::error_code ec;
  for (const auto& e : fs::directory_iterator(dir, ec)) {
    std::error_code ec2;
    if (!e.is_regular_file(ec2)) continue;
    std::string lower = e.path().filename().string();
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

void describeTrajectoryFiles(const EurocDataset& ds, std::ostream& os) {
  std::vector<std::string> files = trajectoryCandidates(ds.dir());
  if (fs::path(ds.mav0()) != fs::path(ds.dir()))
    for (const auto& f : trajectoryCandidates(ds.mav0())) files.push_back(f);
  for (const auto& f : files) {
    try {
      results::TrajectoryReadReport rep;
      const Trajectory t = results::readTrajectory(f, &rep);
      TimeSpan s;
      if (!t.empty()) s = TimeSpan{t.front().t, t.back().t, false};
      const TimeSpan ov = s.overlap(ds.frameSpan());
      os << "  trajectory file " << f << ": " << t.size() << " poses, " << rep.describe() << "\n"
         << "    time span: " << formatSpan(s) << "; overlap with the frames: "
         << (ov.empty ? std::string("none") : formatSpan(ov)) << "\n";
    } catch (const InputError& e) {
      os << "  trajectory file " << f << ": not readable as a trajectory (" << e.what() << ")\n";
    }
  }
}

int describeEuroc(const InfoArgs& a, std::ostream& os) {
  const EurocDataset ds(a.path);
  DatasetInfoOptions opt;
  opt.check_images = a.check_images;
  describeStreams(ds, opt, os);
  describeGroundTruth(ds, os);
  describeTrajectoryFiles(ds, os);
  const bool calibration_ok = describeCalibration(ds, os);
  return calibration_ok ? kExitOk : kExitBadInput;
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
