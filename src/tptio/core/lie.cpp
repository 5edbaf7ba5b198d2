#include "tptio/core/lie.h"

#include <Eigen/SVD>
#include <cmath>

namespace tptio {
namespace so3 {
namespace {
constexpr double kSmallAngle = 1e-8;
}

Mat3 exp(const Vec3& phi) { return expQuat(phi).toRotationMatrix(); }

Quat expQuat(const Vec3& phi) {
  const double theta2 = phi.squaredNorm();
  const double theta = std::sqrt(theta2);
  double w, k;
  if (theta < 1e-5) {
    // Taylor: cos(t/2) ~ 1 - t^2/8, sin(t/2)/t ~ 1/2 - t^2/48.
    w = 1.0 - theta2 / 8.0;
    k = 0.5 - theta2 / 48.0;
  } else {
    w = std::cos(0.5 * theta);
    k = std::sin(0.5 * theta) / theta;
  }
  Quat q(w, k * phi.x(), k * phi.y(), k * phi.z());
  return q.normalized();
}

Vec3 log(const Quat& q_in) {
  Quat q = q_in.normalized();
  if (q.w() < 0.0) q.coeffs() = -q.coeffs();  // shortest rotation, angle in [0, pi]
  const Vec3 v = q.vec();
  const double s = v.norm();
  if (s < kSmallAngle) {
    // theta ~ 2 s, phi = 2 v / w (first order, w ~ 1).
    return 2.0 * v / q.w();
  }
  const double theta = 2.0 * std::atan2(s, q.w());
  return (theta / s) * v;
}

Vec3 log(const Mat3& R) { return log(Quat(R)); }

Mat3 rightJacobian(const Vec3& phi) {
  const double t2 = phi.squaredNorm();
  const Mat3 W = hat(phi);
  if (t2 < 1e-10) return Mat3::Identity() - 0.5 * W + W * W / 6.0;
  const double t = std::sqrt(t2);
  return Mat3::Identity() - (1.0 - std::cos(t)) / t2 * W + (t - std::sin(t)) / (t2 * t) * W * W;
}

Mat3 rightJacobianInverse(const Vec3& phi) {
  const double t2 = phi.squaredNorm();
  const Mat3 W = hat(phi);
  if (t2 < 1e-10) return Mat3::Identity() + 0.5 * W + W * W / 12.0;
  const double t = std::sqrt(t2);
  return Mat3::Identity() + 0.5 * W +
         (1.0 / t2 - (1.0 + std::cos(t)) / (2.0 * t * std::sin(t))) * W * W;
}

Mat3 leftJacobian(const Vec3& phi) { return rightJacobian(-phi); }
Mat3 leftJacobianInverse(const Vec3& phi) { return rightJacobianInverse(-phi); }

Mat3 normalize(const Mat3& R) {
  Eigen::JacobiSVD<Mat3> svd(R, Eigen::ComputeFullU | Eigen::ComputeFullV);
  Mat3 U = svd.matrixU();
  const Mat3 V = svd.matrixV();
  if ((U * V.transpose()).determinant() < 0.0) U.col(2) *= -1.0;
  return U * V.transpose();
}

}  // namespace so3

SE3 SE3::fromMatrix(const Eigen::Matrix4d& T) {
  return SE3(so3::normalize(T.topLeftCorner<3, 3>()), Vec3(T.topRightCorner<3, 1>()));
}

Eigen::Matrix4d SE3::matrix() const {
  Eigen::Matrix4d T = Eigen::Matrix4d::Identity();
  T.topLeftCorner<3, 3>() = R();
  T.topRightCorner<3, 1>() = t;
  return T;
}

namespace se3 {

SE3 exp(const Vec6& xi) {
  const Vec3 rho = xi.head<3>();
  const Vec3 phi = xi.tail<3>();
  return SE3(so3::expQuat(phi), so3::leftJacobian(phi) * rho);
}

Vec6 log(const SE3& T) {
  const Vec3 phi = so3::log(T.q);
  Vec6 xi;
  xi.head<3>() = so3::leftJacobianInverse(phi) * T.t;
  xi.tail<3>() = phi;
  return xi;
}

Mat6 adjoint(const SE3& T) {
  Mat6 A = Mat6::Zero();
  const Mat3 R = T.R();
  A.topLeftCorner<3, 3>() = R;
  A.topRightCorner<3, 3>() = hat(T.t) * R;
  A.bottomRightCorner<3, 3>() = R;
  return A;
}

}  // namespace se3
}  // namespace tptio
