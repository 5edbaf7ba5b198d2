#pragma once
// Ceres factors of the sliding-window estimator (paper Section III-D, Eqs. 3-5).
//
// Parameter blocks
//  * pose  [7]: t_w_b (x y z), q_w_b (x y z w, Eigen's memory order) -- T_w_b of the IMU frame
//    in the gravity-aligned world. Also used for the camera extrinsic T_i_c (camera -> IMU).
//  * speed-bias [9]: v_w (m/s), b_a (m/s^2), b_g (rad/s).
//  * inverse depth [1]: 1 / z of a feature in its anchor (first-observing) camera frame.
//  * time offset [1]: td, seconds, correction of the camera clock (t_imu = t_frame + td).
//
// Tangent convention of PoseManifold: right perturbation [δt; δθ] with
//   Plus(x, δ) = (t + δt, q · Exp(δθ)).
// The analytic factors below give Jacobians with respect to this tangent vector in the first 6
// columns of each 7-column pose block (the 7th column is zero), and PoseManifold::PlusJacobian
// is the matching [I6; 0] selector, so Ceres' product J_ambient · PlusJacobian is exactly the
// tangent Jacobian. Consequence: do not attach AutoDiff/NumericDiff cost functions to
// PoseManifold blocks (use EigenQuaternionManifold blocks for those, as the SfM does).
#include <ceres/ceres.h>

#include <memory>
#include <unordered_map>
#include <vector>

#include "tptio/backend/preintegration.h"

namespace tptio::backend {

constexpr int kPoseSize = 7;
constexpr int kPoseTangent = 6;
constexpr int kSpeedBiasSize = 9;

class PoseManifold final : public ceres::Manifold {
 public:
  int AmbientSize() const override { return 7; }
  int TangentSize() const override { return 6; }
  bool Plus(const double* x, const double* delta, double* x_plus_delta) const override;
  bool PlusJacobian(const double* x, double* jacobian) const override;
  bool Minus(const double* y, const double* x, double* y_minus_x) const override;
  bool MinusJacobian(const double* x, double* jacobian) const override;
};

/// Pose block <-> (p, q).
inline void poseToArray(const Vec3& p, const Quat& q, double* a) {
  a[0] = p.x(); a[1] = p.y(); a[2] = p.z();
  a[3] = q.x(); a[4] = q.y(); a[5] = q.z(); a[6] = q.w();
}
inline Vec3 arrayPosition(const double* a) { return Vec3(a[0], a[1], a[2]); }
inline Quat arrayQuat(const double* a) { return Quat(a[6], a[3], a[4], a[5]).normalized(); }

/// The 15-dimensional IMU preintegration factor between frames i and j (paper Eq. 4), with
/// blocks (pose_i, speedbias_i, pose_j, speedbias_j). Residual order as Preintegration's error
/// state, whitened by the inverse square root of the preintegration covariance.
class ImuFactor final : public ceres::SizedCostFunction<15, 7, 9, 7, 9> {
 public:
  /// `pre` must outlive the factor and must not change while the factor is in use.
  ImuFactor(const Preintegration* pre, const Vec3& g_w);
  bool Evaluate(double const* const* parameters, double* residuals,
                double** jacobians) const override;

 private:
  const Preintegration* pre_;
  Vec3 g_w_;
  Mat15 sqrt_info_;
};

/// Reprojection factor (paper Eq. 3) of a feature anchored in camera frame i with inverse depth
/// λ, observed in frame j; residual on the normalized image plane (z = 1) of camera j, scaled by
/// sqrt_info = focal / sigma_px so that one unit is one standard deviation.
/// Blocks: (pose_i, pose_j, T_i_c, inverse depth, td). The time offset shifts each observation
/// along its image-plane velocity: x(td) = x - td * v.
class ReprojectionFactor final : public ceres::SizedCostFunction<2, 7, 7, 7, 1, 1> {
 public:
  /// td_i, td_j: the time shifts (s) at which the states of frames i and j were placed,
  /// relative to their image stamps (VINS-Fusion): the observation is moved by (td - td_k) vel_k,
  /// i.e. only by the part of the offset estimate the state times do not already account for.
  ReprojectionFactor(const Vec2& xy_i, const Vec2& xy_j, const Vec2& vel_i, const Vec2& vel_j,
                     double sqrt_info, double td_i = 0.0, double td_j = 0.0);
  bool Evaluate(double const* const* parameters, double* residuals,
                double** jacobians) const override;

 private:
  Vec3 xi_, xj_, vi_, vj_;
  double sqrt_info_;
  double td_i_, td_j_;
};

/// Prior on the first state of the window at initialization: pose (position, tilt, yaw) and
/// speed-bias, each with its standard deviation. Fixes the gauge (position, yaw) and keeps the
/// weakly observable tilt/accelerometer-bias direction in place. Blocks (pose, speedbias).
/// Rotation residual: R_w_b0 · Log(q0^-1 q), i.e. the rotation error in the world frame, so
/// that roll/pitch (x, y) and yaw (z) get their own sigmas.
struct StatePriorSigmas {
  double position = 1e-3;   ///< m
  double tilt = 0.01;       ///< rad (roll, pitch)
  double yaw = 1e-3;        ///< rad
  double velocity = 0.1;    ///< m/s
  double accel_bias = 0.1;  ///< m/s^2
  double gyro_bias = 0.01;  ///< rad/s
};
class StatePriorFactor final : public ceres::SizedCostFunction<15, 7, 9> {
 public:
  StatePriorFactor(const double* pose0, const double* speedbias0, const StatePriorSigmas& sigmas);
  bool Evaluate(double const* const* parameters, double* residuals,
                double** jacobians) const override;

 private:
  Vec3 p0_;
  Quat q0_;
  Eigen::Matrix<double, 9, 1> sb0_;
  Eigen::Matrix<double, 15, 1> w_;  ///< 1 / sigma per residual
};

/// Gaussian prior on one scalar parameter: r = (x - mean) / sigma.
class ScalarPriorFactor final : public ceres::SizedCostFunction<1, 1> {
 public:
  ScalarPriorFactor(double mean, double sigma) : mean_(mean), w_(1.0 / sigma) {}
  bool Evaluate(double const* const* p, double* residuals, double** jacobians) const override {
    residuals[0] = w_ * (p[0][0] - mean_);
    if (jacobians && jacobians[0]) jacobians[0][0] = w_;
    return true;
  }

 private:
  double mean_;
  double w_;
};

/// One residual block of the problem being marginalized (VINS-style): the factor, its loss, its
/// parameter block addresses and which of them are dropped.
struct ResidualBlockInfo {
  std::shared_ptr<ceres::CostFunction> cost;
  std::shared_ptr<ceres::LossFunction> loss;  ///< may be null
  std::vector<double*> blocks;
  std::vector<int> drop;  ///< indices into `blocks` that are marginalized out
};

/// Marginalization by Schur complement into a linear Gaussian prior on the remaining blocks:
/// cost = || r0 + J0 · (x ⊟ x0) ||², with x0 the values at marginalization time.
/// Block tangent sizes: 7 -> 6 (PoseManifold), otherwise the ambient size.
class MarginalizationInfo {
 public:
  void add(ResidualBlockInfo block);
  /// Evaluates all blocks at the current values, forms H and b, eliminates the dropped blocks.
  /// Returns false when nothing remains.
  bool marginalize();

  const std::vector<double*>& keptBlocks() const { return kept_; }
  const std::vector<int>& keptSizes() const { return kept_size_; }
  const std::vector<int>& keptTangentSizes() const { return kept_tangent_; }
  const std::vector<std::vector<double>>& linearizationPoint() const { return x0_; }
  const Eigen::MatrixXd& jacobian() const { return J0_; }
  const Eigen::VectorXd& residual() const { return r0_; }
  /// Information matrix H = J0^T J0 and gradient b = J0^T r0 of the prior (for tests).
  Eigen::MatrixXd information() const { return J0_.transpose() * J0_; }
  /// Re-addresses kept blocks (after the window slides); blocks not in the map keep theirs.
  void remap(const std::unordered_map<double*, double*>& shift);
  /// Lets the kept 1-dimensional block `block` drift: adds a random-walk step of `variance`
  /// (x_new = x_old + n, n ~ N(0, variance)) and marginalizes x_old, so the prior's variance of
  /// that block grows by `variance` and its correlations with the others shrink accordingly
  /// (H' = H - h h^T / (H_bb + w) on the others, with w = 1 / variance). Returns false when the
  /// block is not a kept 1-d block.
  bool addRandomWalk(const double* block, double variance);
  /// Scales the prior's tangent coordinates: H <- D H D, b <- D b with D = diag(d) (d has the
  /// kept tangent size). d_i < 1 inflates coordinate i's std by 1/d_i and keeps its
  /// correlations: a forgetting factor on part of the state, for a prior known to be
  /// overconfident (see EstimatorConfig::post_init_prior_weight). False on a size mismatch.
  bool scaleCoordinates(const Eigen::VectorXd& d);

 private:
  /// J0_, r0_ of the quadratic prior dx^T H dx + 2 b^T dx (symmetrized; pivoted LDL^T, pivots
  /// <= 1e-8 dropped): J0^T J0 = H, J0^T r0 = b.
  void setLinearPrior(Eigen::MatrixXd H, const Eigen::VectorXd& b);
  std::vector<ResidualBlockInfo> blocks_;
  std::vector<double*> kept_;
  std::vector<int> kept_size_, kept_tangent_;
  std::vector<std::vector<double>> x0_;
  Eigen::MatrixXd J0_;
  Eigen::VectorXd r0_;
};

/// The prior left by marginalization, as a Ceres cost function over the kept blocks.
class MarginalizationFactor final : public ceres::CostFunction {
 public:
  explicit MarginalizationFactor(std::shared_ptr<const MarginalizationInfo> info);
  bool Evaluate(double const* const* parameters, double* residuals,
                double** jacobians) const override;

 private:
  std::shared_ptr<const MarginalizationInfo> info_;
};

/// Tangent size of a block of ambient size `size` (see MarginalizationInfo).
inline int tangentSize(int size) { return size == kPoseSize ? kPoseTangent : size; }

}  // namespace tptio::backend
