// `tptio info DATASET`: what a recorded sequence holds, before running anything on it.
//
// Prints (stdout): frame count, image format (WxH, bit depth, file type), frame rate; IMU sample
// count and rate (from the median interval), largest IMU gap; the time span of each stream and
// their overlap; ground truth (rows, span) or its absence, and trajectory files lying next to the
// data (e.g. groundtruth_tum.txt); the calibration files found and a one-line summary of each;
// the bad rows skipped per file. Warnings about bad rows also go to stderr as the reader meets
// them. Exit code 0; 2 when the input cannot be opened or a calibration file found next to it is
// malformed (the rest is still printed).
//
// Inputs: an EuRoC/ASL folder (DIR with mav0/, or mav0 itself), or a ROS1 bag (its topics are
// listed first, then the sequence read from the chosen image and IMU topics).
// The sections themselves are in data/dataset_info.h (tested in tests/data).
#include <algorithm>
#include <cctype>
#include <filesystem>
#include <iostream>
#include <memory>
#include <string>
#include <vector>

#include "tptio/app/command.h"
#include "tptio/core/error.h"
#include "tptio/core/log.h"
#include "tptio/data/dataset_info.h"
#include "tptio/data/sequence.h"
#include "tptio/results/trajectory_io.h"

namespace tptio::app {
namespace {

namespace fs = std::filesystem;

struct InfoArgs {
  std::string path;
  bool check_images = false;
  std::string image_topic, imu_topic;
};

// Trajectory-like files in `dir` (e.g. groundtruth_tum.txt as OpenVINS ships it).
void addTrajectoryCandidates(const fs::path& dir, std::vector<std::string>& out) {
  std::error_code ec;
  for (const auto& e : fs::directory_iterator(dir, ec)) {
    std::error_code ec2;
    if (!e.is_regular_file(ec2)) continue;
    std::string lower = e.path().filename().string();
    std::transform(lower.begin(), lower.end(), lower.begin(), [](unsigned char c) { return std::tolower(c); });
    const std::string ext = e.path().extension().string();
    if ((ext == ".txt" || ext == ".csv" || ext == ".tum") &&
        (lower.find("groundtruth") != std::string::npos || lower.find("ground_truth") != std::string::npos ||
         lower.rfind("gt", 0) == 0)) {
      const std::string p = e.path().string();
      if (std::find(out.begin(), out.end(), p) == out.end()) out.push_back(p);
    }
  }
}

void describeTrajectoryFiles(const Sequence& seq, std::ostream& os) {
  std::vector<std::string> files;
  if (const auto* euroc = dynamic_cast<const EurocSequence*>(&seq)) {
    const fs::path mav0 = fs::absolute(euroc->dataset().mav0()).lexically_normal();
    addTrajectoryCandidates(mav0.parent_path(), files);
    addTrajectoryCandidates(mav0, files);
  } else {
    const fs::path bag = fs::absolute(seq.source()).lexically_normal();
    addTrajectoryCandidates(bag.parent_path(), files);
  }
  std::sort(files.begin(), files.end());
  for (const auto& f : files) {
    try {
      results::TrajectoryReadReport rep;
      const Trajectory t = results::readTrajectory(f, &rep);
      TimeSpan s;
      if (!t.empty()) s = TimeSpan{t.front().t, t.back().t, false};
      const TimeSpan ov = s.overlap(seq.frameSpan());
      os << "  trajectory file " << f << ": " << t.size() << " poses, " << rep.describe() << "\n"
         << "    time span: " << formatSpan(s) << "; overlap with the frames: "
         << (ov.empty ? std::string("none") : formatSpan(ov)) << "\n";
    } catch (const InputError& e) {
      os << "  trajectory file " << f << ": not readable as a trajectory (" << e.what() << ")\n";
    }
  }
}

int runInfo(const InfoArgs& a) {
  std::ostream& os = std::cout;
  std::error_code ec;
  if (!fs::exists(a.path, ec)) throw InputError(a.path + ": no such file or folder");
  const bool is_bag = !fs::is_directory(a.path, ec);
  if (is_bag) {
    // The topic list first: it is what a user needs when the topics must be named.
    describeBagTopics(a.path, os);
  }
  SequenceOptions opt;
  opt.image_topic = a.image_topic;
  opt.imu_topic = a.imu_topic;
  const std::unique_ptr<Sequence> seq = openSequence(a.path, opt);
  DatasetInfoOptions info;
  info.check_images = a.check_images;
  describeStreams(*seq, info, os);
  describeGroundTruth(*seq, os);
  describeTrajectoryFiles(*seq, os);
  return describeCalibration(*seq, os) ? kExitOk : kExitBadInput;
}

}  // namespace

void addInfo(CLI::App& app, Registry& reg) {
  auto args = std::make_shared<InfoArgs>();
  auto* sub = app.add_subcommand(
      "info", "describe a dataset: frames, image format, IMU rate, time spans, ground truth, calibration");
  sub->add_option("DATASET", args->path, "EuRoC/ASL folder (containing mav0/, or mav0 itself) or ROS1 bag")
      ->required();
  sub->add_flag("--check-images", args->check_images,
                "load every image (one at a time) and report unreadable ones and size/depth changes");
  sub->add_option("--image-topic", args->image_topic, "bag: camera topic (default: the only image topic)");
  sub->add_option("--imu-topic", args->imu_topic, "bag: IMU topic (default: the only sensor_msgs/Imu topic)");
  sub->footer(
      "Example: tptio info ../shared/data/euroc_v1_01_excerpt\n"
      "Calibration is looked up as camchain.yaml / camchain-*.yaml and imu.yaml / imu-*.yaml next to\n"
      "mav0 or inside it (for a bag: next to it), then mav0/cam0/sensor.yaml, mav0/imu0/sensor.yaml.");
  reg.push_back({sub, [args] { return runInfo(*args); }});
}

}  // namespace tptio::app
