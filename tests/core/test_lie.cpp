#include <gtest/gtest.h>

#include <random>

#include "tptio/core/lie.h"

using namespace tptio;

namespace {
Vec3 randomVec(std::mt19937& rng, double scale) {
  std::uniform_real_distribution<double> u(-1.0, 1.0);
  return scale * Vec3(u(rng), u(rng), u(rng));
}
}  // namespace

TEST(So3, ExpLogRoundTrip) {
  std::mt19937 rng(1);
  for (double scale : {1e-9, 1e-4, 0.3, 1.5, 3.0}) {
    for (int i = 0; i < 50; ++i) {
      Vec3 phi = randomVec(rng, scale);
      if (phi.norm() > M_PI - 1e-3) phi *= (M_PI - 1e-3) / phi.norm();
      EXPECT_LT((so3::log(so3::exp(phi)) - phi).norm(), 1e-9) << phi.transpose();
    }
  }
}

TEST(So3, ExpMatchesAngleAxis) {
  const Vec3 axis = Vec3(1, 2, 3).normalized();
  const double angle = 0.7;
  const Mat3 R = Eigen::AngleAxisd(angle, axis).toRotationMatrix();
  EXPECT_LT((so3::exp(angle * axis) - R).norm(), 1e-12);
}

TEST(So3, LogNearPi) {
  const Vec3 axis = Vec3(0.3, -0.4, 0.5).normalized();
  const Vec3 phi = (M_PI - 1e-7) * axis;
  const Vec3 back = so3::log(so3::exp(phi));
  // Near pi the sign of the axis is ambiguous only at exactly pi.
  EXPECT_LT((back - phi).norm(), 1e-6);
}

TEST(So3, HatVee) {
  const Vec3 a(1, -2, 3), b(-0.5, 4, 2);
  EXPECT_LT((hat(a) * b - a.cross(b)).norm(), 1e-15);
  EXPECT_LT((vee(hat(a)) - a).norm(), 1e-15);
}

TEST(So3, RightJacobianNumeric) {
  std::mt19937 rng(2);
  const double h = 1e-6;
  for (double scale : {1e-6, 0.1, 1.0, 2.5}) {
    const Vec3 phi = randomVec(rng, scale);
    const Mat3 Jr = so3::rightJacobian(phi);
    const Mat3 Jl = so3::leftJacobian(phi);
    Mat3 Jr_num, Jl_num;
    for (int k = 0; k < 3; ++k) {
      Vec3 d = Vec3::Zero();
      d[k] = h;
      // Exp(phi + d) = Exp(phi) Exp(Jr d)  =>  Jr d = Log(Exp(phi)^T Exp(phi + d))
      const Mat3 Rp = so3::exp(phi + d), Rm = so3::exp(phi - d);
      Jr_num.col(k) = (so3::log(so3::exp(phi).transpose() * Rp) -
                       so3::log(so3::exp(phi).transpose() * Rm)) / (2 * h);
      Jl_num.col(k) = (so3::log(Rp * so3::exp(phi).transpose()) -
                       so3::log(Rm * so3::exp(phi).transpose())) / (2 * h);
    }
    EXPECT_LT((Jr - Jr_num).norm(), 1e-7) << "scale " << scale;
    EXPECT_LT((Jl - Jl_num).norm(), 1e-7) << "scale " << scale;
    EXPECT_LT((so3::rightJacobianInverse(phi) * Jr - Mat3::Identity()).norm(), 1e-9);
    EXPECT_LT((so3::leftJacobianInverse(phi) * Jl - Mat3::Identity()).norm(), 1e-9);
  }
}

TEST(So3, NormalizeGivesRotation) {
  Mat3 R = so3::exp(Vec3(0.2, 0.3, -0.1));
  R(0, 1) += 1e-3;
  const Mat3 Rn = so3::normalize(R);
  EXPECT_LT((Rn * Rn.transpose() - Mat3::Identity()).norm(), 1e-12);
  EXPECT_NEAR(Rn.determinant(), 1.0, 1e-12);
}

TEST(Se3, ExpLogRoundTripAndCompose) {
  std::mt19937 rng(3);
  for (int i = 0; i < 50; ++i) {
    Vec6 xi;
    xi.head<3>() = randomVec(rng, 2.0);
    xi.tail<3>() = randomVec(rng, 1.2);
    const SE3 T = se3::exp(xi);
    EXPECT_LT((se3::log(T) - xi).norm(), 1e-9);
    const SE3 I = T * T.inverse();
    EXPECT_LT(I.t.norm(), 1e-12);
    EXPECT_LT(so3::log(I.q).norm(), 1e-12);
    const Vec3 p = randomVec(rng, 5.0);
    EXPECT_LT(((T.matrix() * p.homogeneous()).head<3>() - T * p).norm(), 1e-12);
  }
}

TEST(Se3, ExpNumericallyMatchesMatrixExponential) {
  // Closed form against a 4x4 matrix exponential by a long Taylor series.
  Vec6 xi;
  xi << 0.4, -0.2, 0.9, 0.3, -0.5, 0.2;
  Eigen::Matrix4d X = Eigen::Matrix4d::Zero();
  X.topLeftCorner<3, 3>() = hat(xi.tail<3>());
  X.topRightCorner<3, 1>() = xi.head<3>();
  Eigen::Matrix4d E = Eigen::Matrix4d::Identity(), term = Eigen::Matrix4d::Identity();
  for (int k = 1; k < 30; ++k) {
    term = term * X / k;
    E += term;
  }
  EXPECT_LT((se3::exp(xi).matrix() - E).norm(), 1e-12);
}

TEST(Se3, Adjoint) {
  const SE3 T = se3::exp((Vec6() << 1, 2, 3, 0.1, -0.2, 0.3).finished());
  const Vec6 xi = (Vec6() << -0.3, 0.2, 0.5, 0.05, 0.1, -0.02).finished();
  const SE3 lhs = T * se3::exp(xi) * T.inverse();
  const SE3 rhs = se3::exp(se3::adjoint(T) * xi);
  EXPECT_LT((lhs.matrix() - rhs.matrix()).norm(), 1e-12);
}

TEST(Se3, FrameConventionTab) {
  // T_a_b maps b-coordinates into a: the origin of b is at T_a_b.t in a.
  const SE3 T_a_b(so3::exp(Vec3(0, 0, M_PI / 2)), Vec3(1, 0, 0));
  const Vec3 p_b(1, 0, 0);
  EXPECT_LT((T_a_b * p_b - Vec3(1, 1, 0)).norm(), 1e-12);
  const SE3 T_b_c(Quat::Identity(), Vec3(0, 2, 0));
  EXPECT_LT(((T_a_b * T_b_c) * Vec3::Zero() - Vec3(-1, 0, 0)).norm(), 1e-12);
}
