#pragma once
// Trajectory evaluation as evo and OpenVINS (ov_eval) define it.
//
//  1. Association (evo's associate_trajectories, made injective): every estimated pose takes
//     the ground-truth pose nearest in time when |dt| <= max_dt; when two estimates want the
//     same gt pose, the closer one gets it (each gt pose is used at most once).
//  2. Alignment of the estimate onto the ground truth, T_gt_est = (R, t, s), from the
//     associated positions (Umeyama 1991, as ov_eval AlignUtils::align_umeyama):
//       se3    -- rotation + translation;       sim3 -- plus scale;
//       posyaw -- yaw about the world z axis (gravity) + translation: the 4 DoF a VIO cannot
//                 observe. Closed form: yaw = atan2(H01 - H10, H00 + H11) with
//                 H = sum (p_est - mean)(p_gt - mean)^T (ov_eval get_best_yaw);
//       none   -- identity.
//     Aligned estimate: p' = s R p_est + t, R' = R R_est.
//  3. ATE per associated pose: translation |p_gt - p'| (m) and rotation angle of
//     R_gt^T R' (deg); statistics rmse/mean/median/std/min/max (std is the population std,
//     median the midpoint average, as numpy). ate_percent_of_length = 100 * rmse / path length,
//     path length = sum of |p_gt[k+1] - p_gt[k]| over the associated gt poses.
//  4. RPE over distances (KITTI / ov_eval): for each segment length d and every associated
//     start pose i, the end pose j is the first one whose gt path length from i is >= d.
//     Error E = (T_gt_i^-1 T_gt_j)^-1 (T'_i^-1 T'_j) on the aligned estimate; reported: |t_E| (m)
//     and the angle of R_E (deg). Default lengths 8,16,24,32,40 m (ov_eval); when the path is
//     shorter than 80 m (so 40 m would exceed half of it) they become 10,20,30,40,50 % of the
//     path length, rounded to 2 significant digits.
//  5. Per-frame RPE (evo_rpe defaults: delta = 1 frame, all consecutive associated pairs), same
//     error definition.
#include <string>
#include <vector>

#include "tptio/core/types.h"

namespace tptio::results {

enum class Alignment { PosYaw, SE3, Sim3, None };
const char* toString(Alignment a);
/// "posyaw" / "se3" / "sim3" / "none" (case-insensitive); throws InputError otherwise.
Alignment parseAlignment(const std::string& name);

struct EvalOptions {
  Alignment alignment = Alignment::PosYaw;
  double max_dt_s = 0.01;              ///< association tolerance (evo's default)
  std::vector<double> segment_lengths_m;  ///< empty: defaults (see above)
  std::size_t min_associated = 3;      ///< fewer associated poses -> InputError
};

/// Summary statistics of a list of errors (numpy definitions). All NaN when count == 0.
struct ErrorStats {
  std::size_t count = 0;
  double rmse = 0, mean = 0, median = 0, std = 0, min = 0, max = 0;
};
ErrorStats computeStats(std::vector<double> values);

/// Index pairs (est, gt) of associated poses, in increasing time.
struct Association {
  std::vector<std::size_t> est_index;
  std::vector<std::size_t> gt_index;
  std::size_t size() const { return est_index.size(); }
};
Association associate(const Trajectory& gt, const Trajectory& est, double max_dt_s);

/// Similarity T_gt_est: p_gt ~= s * R * p_est + t.
struct AlignmentResult {
  Alignment method = Alignment::PosYaw;
  Mat3 R = Mat3::Identity();
  Vec3 t = Vec3::Zero();
  double s = 1.0;
  /// Singular values of the position cross-covariance (a tiny 2nd one means the positions are
  /// (nearly) collinear and the rotation about that line is not determined).
  Vec3 singular_values = Vec3::Zero();
  bool degenerate = false;
};
/// Umeyama-style alignment of the est positions onto the gt positions (equal-length lists).
AlignmentResult alignPositions(const std::vector<Vec3>& est, const std::vector<Vec3>& gt, Alignment method);

/// Aligned estimate pose: (s R p + t, R R_est).
SE3 applyAlignment(const AlignmentResult& a, const SE3& T_est);

/// Sum of consecutive position distances.
double pathLength(const std::vector<Vec3>& positions);

/// The default segment lengths for a gt path of this length (see the header comment).
std::vector<double> defaultSegmentLengths(double path_length_m);

struct RpeSegment {
  double length_m = 0;  ///< nominal segment length d
  ErrorStats trans_m;
  ErrorStats rot_deg;
  /// KITTI-style drift: 100 * mean translation error / d.
  double trans_mean_percent = 0;
};

struct EvalResult {
  Alignment alignment = Alignment::PosYaw;
  AlignmentResult align;
  double max_dt_s = 0.01;
  std::size_t gt_poses = 0, est_poses = 0, associated_poses = 0;
  double duration_s = 0;      ///< time span of the associated poses
  double path_length_m = 0;   ///< of the associated gt poses
  ErrorStats ate_trans_m;     ///< ATE translation
  ErrorStats ate_rot_deg;     ///< ATE rotation
  double ate_percent_of_length = 0;  ///< 100 * ate_trans_m.rmse / path_length_m (NaN if 0 length)
  std::vector<RpeSegment> rpe;  ///< one per segment length (count may be 0)
  bool segments_default = true;
  ErrorStats rpe_frame_trans_m;  ///< per-frame (delta 1) RPE translation
  ErrorStats rpe_frame_rot_deg;
  std::vector<std::string> warnings;

  /// Per associated pose, for plots: time, ATE translation (m), ATE rotation (deg).
  std::vector<Timestamp> times;
  std::vector<double> ate_trans_per_pose, ate_rot_per_pose;
};

/// Associates, aligns and computes ATE/RPE. Throws InputError when fewer than
/// options.min_associated poses associate (the message suggests checking the time bases).
EvalResult evaluate(const Trajectory& gt, const Trajectory& est, const EvalOptions& options = {});

/// JSON object (no trailing newline) with the fields documented in docs: ate_rmse_m,
/// ate_rmse_deg, ate_percent_of_length, path_length_m, rpe[], rpe_per_frame, alignment, ...
std::string toJson(const EvalResult& r);
/// Human-readable multi-line table.
std::string formatTable(const EvalResult& r);

}  // namespace tptio::results
