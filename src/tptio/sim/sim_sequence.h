#pragma once
// The simulator as a Sequence held in memory: frames are rendered when the pipeline loads them
// (nothing is written to disk, nothing cached), so arbitrarily long sequences can be streamed
// into the odometry (`tptio bench soak`). The IMU stream and ground truth are computed up front
// (IMU sample + ground-truth state + merged-stream entry per 5 ms: ~89 MB for 30 minutes at
// 200 Hz with 30 Hz frames, measured by `tptio bench soak`).
//
//   sim::SimSequence seq(sim::scenarioConfig("demo"));
//   odometry::runSequence(seq, cfg, seq.cameraCalibration(), seq.imuCalibration(), on_frame);
//
// Clocks as in the EuRoC folder writeDataset() produces: FrameRef::t = camera time +
// timeshift_cam_imu (IMU clock), FrameRef::t_file the camera time; ground truth T_w_b of the IMU
// frame in the gravity-aligned world, at the IMU rate.
#include <memory>
#include <mutex>
#include <string>
#include <vector>

#include "tptio/data/sequence.h"
#include "tptio/sim/simulator.h"

namespace tptio::sim {

class SimSequence final : public Sequence {
 public:
  /// Builds the simulator (throws InputError for a bad configuration) and its IMU stream.
  explicit SimSequence(const SimConfig& config);
  ~SimSequence() override;

  std::string kind() const override { return "sim"; }
  const std::string& source() const override { return name_; }
  std::string describe() const override;
  const std::vector<ImuSample>& imu() const override { return imu_->samples; }
  const std::vector<FrameRef>& frames() const override { return frames_; }
  const std::vector<NavState>& groundTruth() const override { return imu_->truth; }
  const std::vector<Measurement>& stream() const override { return stream_; }
  /// Renders frame i (CV_16UC1 raw counts). Serialized by a mutex (the simulator is not
  /// thread-safe); in-order access is the fast path (NUC freezes reuse the last exposure).
  LoadedImage loadFrame(std::size_t i) const override;
  CalibrationFiles calibrationFiles() const override { return {}; }

  /// The simulated sensors, exactly (what camchain.yaml / imu.yaml would say).
  CameraCalibration cameraCalibration() const { return sim_->cam0Calibration(); }
  ImuCalibration imuCalibration() const { return sim_->imuCalibration(); }
  Simulator& simulator() { return *sim_; }

 private:
  std::string name_;
  std::unique_ptr<Simulator> sim_;
  const ImuData* imu_ = nullptr;
  std::vector<FrameRef> frames_;
  std::vector<Measurement> stream_;
  mutable std::mutex mu_;
};

}  // namespace tptio::sim
