// libFuzzer harness: the trajectory readers of the results module (results/trajectory_io.h):
// the auto-detecting TUM / EuRoC csv reader (readTrajectory, readTrajectoryStates), the EuRoC
// ground-truth reader (readEurocGroundTruth) and the exact seconds -> ns parser used for TUM
// timestamps (parseSecondsToNs, given each whitespace/comma separated token of the first line).
#include <cstddef>
#include <cstdint>
#include <string>

#include "fuzz_support.h"
#include "tptio/results/trajectory_io.h"

extern "C" int LLVMFuzzerInitialize(int*, char***) {
  tptio::fuzz::quietLogs();
  return 0;
}

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  namespace r = tptio::results;
  const std::string path = (tptio::fuzz::scratch() / "trajectory.txt").string();
  tptio::fuzz::writeFile(path, data, size);

  tptio::fuzz::expectOnlyInputError("readTrajectory", [&] {
    r::TrajectoryReadReport report;
    const tptio::Trajectory traj = r::readTrajectory(path, &report);
    (void)report.describe();
    for (const auto& p : traj) (void)r::formatSeconds(p.t);
  });
  tptio::fuzz::expectOnlyInputError("readTrajectoryStates", [&] {
    bool has_vb = false;
    (void)r::readTrajectoryStates(path, &has_vb);
  });
  tptio::fuzz::expectOnlyInputError("readEurocGroundTruth", [&] {
    bool has_vb = false;
    (void)r::readEurocGroundTruth(path, &has_vb);
  });

  const std::string text(reinterpret_cast<const char*>(data), size);
  const std::string first_line = text.substr(0, text.find('\n'));
  std::size_t b = 0;
  while (b < first_line.size()) {
    const std::size_t e = first_line.find_first_of(" \t,", b);
    const std::string token = first_line.substr(b, e == std::string::npos ? std::string::npos : e - b);
    tptio::Timestamp ns = 0;
    if (!token.empty() && r::parseSecondsToNs(token, &ns)) (void)r::formatSeconds(ns);
    if (e == std::string::npos) break;
    b = e + 1;
  }
  return 0;
}
