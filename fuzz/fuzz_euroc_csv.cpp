// libFuzzer harness: the EuRoC/ASL csv readers (EurocDataset / EurocSequence).
//
// Each input is tried as each of the three csv files of a dataset folder in turn, the other two
// being small valid files: mav0/imu0/data.csv, mav0/cam0/data.csv (the image files named in the
// seed corpus exist, empty, so that camera rows pass the file check) and
// mav0/state_groundtruth_estimate0/data.csv. On success the derived figures that `tptio info`
// prints (spans, rates, largest IMU gap, the stream description) are computed as well.
#include <cstddef>
#include <cstdint>
#include <sstream>
#include <string>

#include "fuzz_support.h"
#include "tptio/data/dataset.h"
#include "tptio/data/dataset_info.h"
#include "tptio/data/sequence.h"

namespace {

namespace fs = std::filesystem;
using tptio::fuzz::scratch;
using tptio::fuzz::writeFile;

const char* const kImuCsv =
    "#timestamp [ns],w_RS_S_x [rad s^-1],w_RS_S_y [rad s^-1],w_RS_S_z [rad s^-1],a_RS_S_x [m s^-2],"
    "a_RS_S_y [m s^-2],a_RS_S_z [m s^-2]\n"
    "1600000000000000000,0.01,-0.02,0.003,0.1,-0.2,9.81\n"
    "1600000000005000000,0.011,-0.021,0.0031,0.11,-0.19,9.8\n"
    "1600000000010000000,0.012,-0.022,0.0032,0.12,-0.18,9.79\n";
const char* const kCamCsv =
    "#timestamp [ns],filename\n"
    "1600000000000000000,1600000000000000000.png\n"
    "1600000000100000000,1600000000100000000.png\n";

// Image names used by the seed corpus (cam0 data.csv rows) and the fixed camera csv.
const char* const kImageNames[] = {"1600000000000000000.png", "1600000000100000000.png", "1600000000200000000.png",
                                   "1600000000300000000.png", "1600000000400000000.png", "1600000000500000000.png"};

fs::path makeDataset(const std::string& name) {
  const fs::path dir = scratch() / name;
  writeFile(dir / "mav0/imu0/data.csv", kImuCsv);
  writeFile(dir / "mav0/cam0/data.csv", kCamCsv);
  for (const char* image : kImageNames) writeFile(dir / "mav0/cam0/data" / image, "");
  return dir;
}

void readAndDescribe(const fs::path& dir, const char* what) {
  tptio::fuzz::expectOnlyInputError(what, [&] {
    const tptio::EurocSequence seq(dir.string());
    std::ostringstream os;
    tptio::describeStreams(seq, {}, os);
    tptio::describeGroundTruth(seq, os);
    (void)seq.groundTruthSpan().seconds();
    (void)seq.dataset().imuStats().summary();
    (void)seq.dataset().frameStats().summary();
    (void)seq.dataset().groundTruthStats().summary();
  });
}

fs::path g_imu_dir, g_cam_dir, g_gt_dir;

}  // namespace

extern "C" int LLVMFuzzerInitialize(int*, char***) {
  tptio::fuzz::quietLogs();
  g_imu_dir = makeDataset("imu");
  g_cam_dir = makeDataset("cam");
  g_gt_dir = makeDataset("gt");
  return 0;
}

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  writeFile(g_imu_dir / "mav0/imu0/data.csv", data, size);
  readAndDescribe(g_imu_dir, "EurocSequence (input as imu0/data.csv)");
  writeFile(g_cam_dir / "mav0/cam0/data.csv", data, size);
  readAndDescribe(g_cam_dir, "EurocSequence (input as cam0/data.csv)");
  writeFile(g_gt_dir / "mav0/state_groundtruth_estimate0/data.csv", data, size);
  readAndDescribe(g_gt_dir, "EurocSequence (input as state_groundtruth_estimate0/data.csv)");
  return 0;
}
