#pragma once
// Estimator initialization (no state of its own: every function works on copies, so a failed
// attempt leaves nothing behind).
//  * static: the IMU is stationary -> gravity direction (roll, pitch) and gyro bias.
//  * dynamic: visual structure from motion over the window (rotations seeded by the gyro,
//    translation by a linear known-rotation epipolar solve with RANSAC, PnP, triangulation,
//    bundle adjustment), then visual-inertial alignment (gyro bias, velocities, gravity, scale)
//    with gravity refinement on its 2-dof tangent (VINS-Mono).
#include <deque>
#include <map>
#include <string>
#include <vector>

#include "tptio/backend/feature_table.h"
#include "tptio/backend/preintegration.h"

namespace tptio::backend {

struct StationarityResult {
  bool stationary = false;
  Vec3 mean_accel = Vec3::Zero();
  Vec3 mean_gyro = Vec3::Zero();
  double accel_std = 0.0;  ///< max over axes, m/s^2
  double gyro_std = 0.0;   ///< max over axes, rad/s
  int samples = 0;         ///< IMU samples in the window
};

/// Tests the IMU samples in [t_end - window_s, t_end]; needs at least 80% of the window covered.
StationarityResult detectStationary(const std::deque<ImuSample>& imu, Timestamp t_end,
                                    double window_s, double max_accel_std, double max_gyro_std,
                                    double gravity);

/// R_w_b with the body's measured specific force (at rest) mapped to +z, yaw set to zero.
Quat gravityAlignedRotation(const Vec3& specific_force_b);
/// The accelerometer bias that a rest reading determines: its component along the reading,
/// (|f_b| - gravity) f_b / |f_b| (b = f_b - R_w_b^T (0, 0, g) with R_w_b from
/// gravityAlignedRotation). The components across it are a tilt and come out zero.
Vec3 staticAccelBias(const Vec3& specific_force_b, double gravity);
/// The same rotation with its yaw removed (z-up world).
Quat removeYaw(const Quat& q_w_b);
double yawOf(const Mat3& R);

struct SfmOptions {
  double min_parallax = 30.0 / 460.0;  ///< normalized units (pixels / focal)
  int min_tracks = 30;                 ///< correspondences between the two base frames
  double ransac_threshold = 4.0 / 460.0;  ///< epipolar distance, normalized units
  double reproj_threshold = 3.0 / 460.0;  ///< after BA, normalized units
  int ransac_iterations = 200;
};

/// Camera poses T_l_ck (frame l = the SfM reference) and points in frame l, scale arbitrary.
struct SfmResult {
  int l = 0;
  std::vector<Mat3> R_l_c;
  std::vector<Vec3> p_l_c;
  std::map<std::int64_t, Vec3> points_l;
};

/// `R_b0_bk[k]`: body rotations from the gyro (frame 0 = identity), used as initial guess.
bool solveSfm(const FeatureTable& features, int num_frames, const std::vector<Mat3>& R_b0_bk,
              const SE3& T_i_c, const SfmOptions& opt, SfmResult* out, std::string* why);

struct AlignmentResult {
  Vec3 bg = Vec3::Zero();
  double scale = 1.0;
  std::vector<Quat> q_w_b;  ///< gravity-aligned world, yaw of frame 0 = 0
  std::vector<Vec3> p_w_b;  ///< frame 0 at the origin
  std::vector<Vec3> v_w;
  Vec3 gravity_error = Vec3::Zero();  ///< of the unconstrained solve, for logging
  /// Relative standard deviation of the scale from the linear system (gravity refined): residual
  /// variance times the scale's entry of the inverse normal matrix. Large when the window's
  /// accelerations barely constrain the scale (steady walking, constant speed).
  double scale_rel_std = 0.0;
};

/// pre[k] integrates frame k-1 -> k (pre[0] unused). Works on copies of the preintegrations.
bool alignVisualInertial(const std::vector<const Preintegration*>& pre, const SfmResult& sfm,
                         const SE3& T_i_c, double gravity, const Vec3& bg_prior,
                         AlignmentResult* out, std::string* why);

/// Linear visual-inertial alignment on the features' bearings (OpenVINS' dynamic initializer):
/// the unknowns are the velocity of body frame 0, gravity in body frame 0 and the SfM's points
/// (metric, in body frame 0); the body positions come from the preintegration, so there is no
/// scale unknown and the SfM positions, whose noise shrinks the scale of alignVisualInertial,
/// are not used (only its rotations and its points as the inlier set). Gravity refined on its
/// 2-dof tangent; the rows are reweighted by the inverse depth of a first solve. `scale` is the
/// metric path over the SfM's, for logging; `scale_rel_std` is 0 (not computed).
bool alignWithBearings(const std::vector<const Preintegration*>& pre, const SfmResult& sfm,
                       const FeatureTable& features, const SE3& T_i_c, double gravity,
                       const Vec3& bg_prior, AlignmentResult* out, std::string* why);

/// Largest angle (rad) between the first observation's ray and the others', in the world frame:
/// the parallax of a track seen from cameras R_w_c at normalized points xy.
double maxRayAngle(const std::vector<Mat3>& R_w_c, const std::vector<Vec2>& xy);

/// Linear (DLT) triangulation of a point from camera poses T_w_c and normalized observations.
/// Returns false when the rays are too close to parallel or the point is behind a camera.
bool triangulate(const std::vector<Mat3>& R_w_c, const std::vector<Vec3>& p_w_c,
                 const std::vector<Vec2>& xy, Vec3* p_w, double min_angle_rad = 0.0);

}  // namespace tptio::backend
