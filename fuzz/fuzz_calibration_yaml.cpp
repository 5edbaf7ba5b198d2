// libFuzzer harness: the calibration YAML readers (data/calibration.h, data/yaml_util.h).
//
// Each input is read as a Kalibr camchain.yaml, a Kalibr imu.yaml, an EuRoC camera sensor.yaml
// and an EuRoC IMU sensor.yaml. A calibration that loads is also summarized (as `tptio info`
// does) and written back with the writers; reading the written file must succeed: the writers
// promise files that the readers (and Kalibr) accept.
#include <cstddef>
#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <string>

#include "fuzz_support.h"
#include "tptio/data/calibration.h"
#include "tptio/data/dataset_info.h"

namespace {

namespace fs = std::filesystem;
using tptio::fuzz::expectOnlyInputError;
using tptio::fuzz::scratch;

// A file that the writers produced from a calibration the readers accepted must read back.
template <typename F>
void mustRead(const char* what, F&& f) {
  try {
    f();
  } catch (const std::exception& e) {
    std::fprintf(stderr, "FINDING: %s: the written file does not read back: %s\n", what, e.what());
    std::abort();
  }
}

}  // namespace

extern "C" int LLVMFuzzerInitialize(int*, char***) {
  tptio::fuzz::quietLogs();
  return 0;
}

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  const fs::path in = scratch() / "input.yaml";
  const std::string path = in.string();
  const std::string written = (scratch() / "written.yaml").string();
  tptio::fuzz::writeFile(in, data, size);

  expectOnlyInputError("loadCamchain", [&] {
    const tptio::CameraCalibration c = tptio::loadCamchain(path);
    (void)tptio::summarizeCamera(c);
    tptio::writeCamchain(written, c);
    mustRead("writeCamchain", [&] { (void)tptio::loadCamchain(written); });
  });
  expectOnlyInputError("loadImuYaml", [&] {
    const tptio::ImuCalibration c = tptio::loadImuYaml(path);
    (void)tptio::summarizeImu(c);
    tptio::writeImuYaml(written, c);
    mustRead("writeImuYaml", [&] { (void)tptio::loadImuYaml(written); });
  });
  expectOnlyInputError("loadEurocCameraYaml", [&] {
    const tptio::CameraCalibration c = tptio::loadEurocCameraYaml(path);
    (void)tptio::summarizeCamera(c);
    tptio::writeCamchain(written, c);
    mustRead("writeCamchain (from sensor.yaml)", [&] { (void)tptio::loadCamchain(written); });
  });
  expectOnlyInputError("loadEurocImuYaml", [&] {
    const tptio::ImuCalibration c = tptio::loadEurocImuYaml(path);
    (void)tptio::summarizeImu(c);
  });
  return 0;
}
