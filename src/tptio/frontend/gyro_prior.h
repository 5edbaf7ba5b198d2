#pragma once
// The IMU prior of the tracker: the camera rotation between two frames from the gyro, and the
// prediction of a feature through that rotation (the infinite homography K R K^-1, here through
// the distorted camera model: unproject, rotate, project).
#include <optional>
#include <vector>

#include "tptio/camera/camera.h"
#include "tptio/core/lie.h"
#include "tptio/core/time.h"
#include "tptio/core/types.h"

namespace tptio {

/// Orientation change of the IMU from t0 to t1, R_i0_i1 (maps IMU-frame vectors at t1 into the
/// IMU frame at t0), integrating (gyro - bias) with the midpoint rule on the piecewise-linear
/// interpolation of the samples (held constant before the first / after the last sample).
/// `samples` must be time ordered; empty gives identity.
Mat3 integrateGyro(const std::vector<ImuSample>& samples, Timestamp t0, Timestamp t1,
                   const Vec3& gyro_bias);

/// Camera rotation R_c1_c0 (maps camera-frame vectors at t0 into the camera frame at t1) from the
/// IMU rotation and the extrinsic T_c_i: R_c1_c0 = R_c_i R_i0_i1^T R_c_i^T.
Mat3 cameraRotationFromGyro(const std::vector<ImuSample>& samples, Timestamp t0, Timestamp t1,
                            const Vec3& gyro_bias, const SE3& T_c_i);

/// Where a pixel of frame 0 appears in frame 1 if the camera only rotated by R_c1_c0 (exact for
/// pure rotation and for points at infinity). `angle` (optional): the in-plane rotation of a small
/// patch around the pixel, in radians (image x toward image y). nullopt when the pixel cannot be
/// unprojected or the rotated ray falls behind the camera.
/// `jacobian` (optional): d uv1 / d uv0 there (central differences over +-2 px; the identity
/// where a neighbour does not map): how a small patch is rotated, scaled and sheared -- under a
/// large rotation, or toward the distorted edge, far from a rotation.
std::optional<Vec2> predictWithRotation(const CameraModel& camera, const Mat3& R_c1_c0, const Vec2& uv0,
                                        double* angle = nullptr, Mat2* jacobian = nullptr);

}  // namespace tptio
