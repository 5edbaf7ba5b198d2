#pragma once
// SO(3) / SE(3) on Eigen.
//
// Conventions (used everywhere in tptio):
//  * Quaternions are Hamilton quaternions as Eigen implements them: q = w + xi + yj + zk,
//    q1 * q2 composes rotations like R1 * R2, and a quaternion stored to text is written
//    either "qw qx qy qz" (EuRoC) or "qx qy qz qw" (TUM) -- the writer says which.
//  * A transform T_a_b maps coordinates in frame b into frame a: p_a = T_a_b * p_b.
//    Composition: T_a_c = T_a_b * T_b_c. The same rule holds for rotations R_a_b.
//  * Tangent vectors are [rho; phi] for SE(3) (translation first, rotation second), and
//    perturbations are right-multiplied unless a function says otherwise:
//    R * Exp(delta), T * Exp(delta).
#include <Eigen/Core>
#include <Eigen/Geometry>

namespace tptio {

using Vec2 = Eigen::Vector2d;
using Vec3 = Eigen::Vector3d;
using Vec6 = Eigen::Matrix<double, 6, 1>;
using Mat2 = Eigen::Matrix2d;
using Mat3 = Eigen::Matrix3d;
using Mat6 = Eigen::Matrix<double, 6, 6>;
using Quat = Eigen::Quaterniond;

/// Skew-symmetric matrix: hat(a) * b == a.cross(b).
inline Mat3 hat(const Vec3& v) {
  Mat3 m;
  m << 0.0, -v.z(), v.y(), v.z(), 0.0, -v.x(), -v.y(), v.x(), 0.0;
  return m;
}
inline Vec3 vee(const Mat3& m) { return Vec3(m(2, 1), m(0, 2), m(1, 0)); }

namespace so3 {

/// Exp: rotation vector (axis * angle, rad) -> rotation matrix (Rodrigues).
Mat3 exp(const Vec3& phi);
/// Exp as a unit quaternion (Hamilton, w >= 0 for |phi| < pi).
Quat expQuat(const Vec3& phi);
/// Log: rotation -> rotation vector with |phi| <= pi. Stable near 0 and near pi.
Vec3 log(const Mat3& R);
Vec3 log(const Quat& q);
/// Right Jacobian: Exp(phi + d) ~= Exp(phi) * Exp(Jr(phi) d).
Mat3 rightJacobian(const Vec3& phi);
Mat3 rightJacobianInverse(const Vec3& phi);
/// Left Jacobian: Exp(phi + d) ~= Exp(Jl(phi) d) * Exp(phi); Jl(phi) = Jr(-phi).
Mat3 leftJacobian(const Vec3& phi);
Mat3 leftJacobianInverse(const Vec3& phi);
/// Re-orthonormalize a nearly orthonormal matrix (nearest rotation, via SVD).
Mat3 normalize(const Mat3& R);

}  // namespace so3

/// Rigid transform T_a_b (rotation q_a_b, translation t_a_b = origin of b expressed in a).
struct SE3 {
  Quat q = Quat::Identity();
  Vec3 t = Vec3::Zero();

  SE3() = default;
  SE3(const Quat& q_in, const Vec3& t_in) : q(q_in.normalized()), t(t_in) {}
  SE3(const Mat3& R, const Vec3& t_in) : q(Quat(R).normalized()), t(t_in) {}
  static SE3 Identity() { return SE3(); }
  /// From a 4x4 homogeneous matrix (rotation part re-orthonormalized).
  static SE3 fromMatrix(const Eigen::Matrix4d& T);

  Mat3 R() const { return q.toRotationMatrix(); }
  Eigen::Matrix4d matrix() const;
  SE3 inverse() const {
    const Quat qi = q.conjugate();
    return SE3(qi, -(qi * t));
  }
  SE3 operator*(const SE3& o) const { return SE3(q * o.q, t + q * o.t); }
  Vec3 operator*(const Vec3& p) const { return q * p + t; }
};

namespace se3 {
/// Exp of [rho; phi]: R = Exp(phi), t = Jl(phi) * rho.
SE3 exp(const Vec6& xi);
Vec6 log(const SE3& T);
/// Adjoint: T * Exp(xi) * T^-1 == Exp(Ad(T) xi), for xi = [rho; phi].
Mat6 adjoint(const SE3& T);
}  // namespace se3

}  // namespace tptio
