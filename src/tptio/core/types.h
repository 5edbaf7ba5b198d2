#pragma once
// Plain measurement and state types shared by all modules.
#include <cstdint>
#include <vector>

#include "tptio/core/lie.h"
#include "tptio/core/time.h"

namespace tptio {

/// One IMU sample in the IMU frame: angular rate (rad/s) and specific force (m/s^2).
struct ImuSample {
  Timestamp t = 0;
  Vec3 gyro = Vec3::Zero();
  Vec3 accel = Vec3::Zero();
};

/// A pose with a time: T_w_b maps the body (IMU) frame into the world frame unless the
/// owner documents another pair of frames.
struct StampedPose {
  Timestamp t = 0;
  SE3 T_w_b;
};

/// Full navigation state of the IMU frame in a gravity-aligned world frame (z up).
struct NavState {
  Timestamp t = 0;
  SE3 T_w_b;
  Vec3 v_w = Vec3::Zero();     ///< velocity of the IMU in the world, m/s
  Vec3 bias_gyro = Vec3::Zero();   ///< rad/s
  Vec3 bias_accel = Vec3::Zero();  ///< m/s^2
};

using Trajectory = std::vector<StampedPose>;

}  // namespace tptio

namespace tptio {

/// One tracked feature in one frame, as the frontend hands it to the backend.
struct FeatureObservation {
  std::int64_t id = -1;  ///< track id, unique over the run
  Vec2 uv = Vec2::Zero();  ///< pixel in the raw (distorted) image
  Vec2 xy = Vec2::Zero();  ///< undistorted normalized image coordinates (Z = 1 plane)
  int track_length = 1;    ///< frames this id has been seen in, including this one
};

/// Everything the frontend produced for one camera frame.
struct FrameFeatures {
  Timestamp t = 0;  ///< image timestamp in the IMU clock (camera time + timeshift_cam_imu)
  std::vector<FeatureObservation> features;
  bool frozen = false;  ///< frame repeats the previous one (NUC/FFC freeze): no visual update
};

}  // namespace tptio
