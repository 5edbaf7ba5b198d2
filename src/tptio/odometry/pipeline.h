#pragma once
// The odometry pipeline: frontend (tracking) -> backend (sliding-window estimator), over a
// recorded Sequence.
//  * replay (default): one thread, every frame processed in order; deterministic.
//  * real-time (PipelineConfig::realtime): a frontend thread reads and tracks frames at their
//    recorded rate and a backend thread estimates; between them a bounded queue. When the
//    backend falls behind and the queue is full, the oldest waiting frame is dropped (its IMU
//    samples are prepended to the next frame's, so the inertial stream stays complete).
// Poses: FrameRecord::state.T_w_b is the IMU frame in the gravity-aligned world (z up).
#include <functional>
#include <memory>
#include <vector>

#include "tptio/backend/estimator.h"
#include "tptio/data/sequence.h"
#include "tptio/frontend/frontend.h"
#include "tptio/odometry/config.h"

namespace tptio::odometry {

struct FrameRecord {
  Timestamp t = 0;       ///< IMU clock
  Timestamp t_file = 0;  ///< as recorded
  bool valid = false;    ///< the estimator has a state (initialized)
  NavState state;
  bool frozen = false;   ///< frontend saw a repeated (NUC) frame
  bool imu_only = false;
  bool keyframe = false;
  bool reset = false;
  int features = 0;       ///< from the frontend
  int features_used = 0;  ///< in the optimization
  double time_offset_s = 0;  ///< estimator's camera-IMU time offset after this frame (s)
  backend::EstimatorStatus status = backend::EstimatorStatus::Initializing;
  double load_ms = 0, frontend_ms = 0, backend_ms = 0, total_ms = 0;
  double latency_ms = 0;  ///< real-time mode: frame available -> estimate (includes queueing)
  FrontendTimings frontend_stages;  ///< the frontend's own stage times of this frame (ms)
  // Valid only during the on_frame call (never kept by the pipeline; copy what outlives it):
  const cv::Mat* image = nullptr;                 ///< the frame as loaded (CV_16UC1 / CV_8UC1)
  const FrameFeatures* frame_features = nullptr;  ///< the frontend's output for it
};

struct RunStats {
  long frames = 0;    ///< frames handed to the estimator
  long valid = 0;
  long frozen = 0;
  long dropped = 0;   ///< real-time mode: dropped by the queue policy
  long skipped = 0;   ///< unreadable images
  int resets = 0;
  int initializations = 0;
  double wall_s = 0;
};

/// Frontend + estimator for one camera; process() handles one frame.
class Odometry {
 public:
  Odometry(const OdometryConfig& config, const CameraCalibration& camera, const ImuCalibration& imu);
  /// imu_since_last: samples after the previous frame up to t (inclusive).
  FrameRecord process(Timestamp t, const cv::Mat& image, const std::vector<ImuSample>& imu_since_last);
  /// The two halves of process(), for pipelined use: tracking with a given gyro bias (touches
  /// only the frontend) ...
  FrameFeatures track(Timestamp t, const cv::Mat& image, const std::vector<ImuSample>& imu_since_last,
                      const Vec3& gyro_bias);
  /// ... and the estimator's update with that frame's features (touches only the estimator).
  FrameRecord estimate(const FrameFeatures& features, const std::vector<ImuSample>& imu_since_last);
  /// The frontend's output of the last process() call.
  const FrameFeatures& lastFeatures() const { return last_features_; }
  Frontend& frontend() { return *frontend_; }
  backend::Estimator& estimator() { return *estimator_; }

 private:
  OdometryConfig cfg_;
  std::unique_ptr<Frontend> frontend_;
  std::unique_ptr<backend::Estimator> estimator_;
  FrameFeatures last_features_;
};

/// "" when the frontends take `image` (one channel of unsigned 8 or 16 bit or 32-bit float),
/// else what is wrong, e.g. "signed 16-bit pixels (expected unsigned 8/16-bit or 32-bit float)".
std::string imageTypeProblem(const cv::Mat& image);

/// The record of a frame from the frontend's and the estimator's outputs (times left at 0).
FrameRecord recordOf(Timestamp t, const FrameFeatures& features, const backend::FrameResult& result,
                     backend::EstimatorStatus status);

/// Runs the whole sequence; on_frame is called for every processed frame in order (from the
/// backend thread in real-time mode). `stop` (optional) is polled; true ends the run cleanly.
/// An exception from on_frame or from a stage ends the run and is rethrown here (real-time
/// mode: after both threads stopped); every on_frame call before it has completed.
RunStats runSequence(const Sequence& seq, const OdometryConfig& config, const CameraCalibration& camera,
                     const ImuCalibration& imu, const std::function<void(const FrameRecord&)>& on_frame,
                     const std::function<bool()>& stop = {});

}  // namespace tptio::odometry
