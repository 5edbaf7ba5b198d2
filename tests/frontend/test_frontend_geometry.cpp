// Gyro prior (integration, infinite-homography prediction) and outlier rejection.
#include <gtest/gtest.h>

#include <random>

#include "tptio/frontend/gyro_prior.h"
#include "tptio/frontend/outlier_rejection.h"

namespace tptio {
namespace {

std::vector<ImuSample> constantRate(const Vec3& w, Timestamp t0, Timestamp t1, Timestamp dt) {
  std::vector<ImuSample> s;
  for (Timestamp t = t0; t <= t1; t += dt) {
    ImuSample x;
    x.t = t;
    x.gyro = w;
    s.push_back(x);
  }
  return s;
}

TEST(GyroPrior, ConstantRateIntegratesToExp) {
  const Vec3 w(0.3, -0.8, 1.1), bias(0.01, 0.02, -0.03);
  const auto s = constantRate(w + bias, 0, 200'000'000, 5'000'000);
  // Interval not aligned with the samples.
  const Mat3 R = integrateGyro(s, 12'345'678, 112'345'678, bias);
  EXPECT_LT((R - so3::exp(w * 0.1)).norm(), 1e-9);
  // Reversed interval gives the inverse.
  EXPECT_LT((integrateGyro(s, 112'345'678, 12'345'678, bias) - R.transpose()).norm(), 1e-9);
  EXPECT_TRUE(integrateGyro({}, 0, 10, bias).isIdentity());
}

TEST(GyroPrior, CameraRotationUsesTheExtrinsic) {
  // IMU rotates about its z axis; the camera's x axis is the IMU's z axis.
  const Vec3 w(0, 0, 0.5);
  const auto s = constantRate(w, 0, 100'000'000, 5'000'000);
  Mat3 R_c_i;
  R_c_i << 0, 0, 1, 1, 0, 0, 0, 1, 0;  // c_x = i_z, c_y = i_x, c_z = i_y
  const SE3 T_c_i(R_c_i, Vec3(0.1, 0, 0));
  const Mat3 R_c1_c0 = cameraRotationFromGyro(s, 0, 100'000'000, Vec3::Zero(), T_c_i);
  // Camera rotates about its own x axis by 0.05 rad; points rotate the other way.
  EXPECT_LT((R_c1_c0 - so3::exp(Vec3(-0.05, 0, 0))).norm(), 1e-9);
}

TEST(GyroPrior, PredictionMatchesProjectionOfRotatedPoints) {
  const CameraModel cam(640, 512, 420, 418, 321, 255, Distortion::RadTan, {-0.3, 0.09, 0.001, -0.0005});
  const Mat3 R = so3::exp(Vec3(0.05, -0.12, 0.2));
  std::mt19937 rng(3);
  std::uniform_real_distribution<double> u(40, 600), v(40, 470);
  for (int k = 0; k < 50; ++k) {
    const Vec2 uv0(u(rng), v(rng));
    // A point far away along the ray (pure rotation: depth does not matter).
    const Vec3 p0 = *cam.unproject(uv0) * 37.0;
    Vec2 expect;
    if (!cam.project(R * p0, &expect) || !cam.inImage(expect)) continue;
    double angle = 0;
    const auto got = predictWithRotation(cam, R, uv0, &angle);
    ASSERT_TRUE(got.has_value());
    EXPECT_LT((*got - expect).norm(), 1e-6);
    // In-plane rotation near the center is close to the roll angle (0.2 rad about z).
    if ((uv0 - Vec2(321, 255)).norm() < 60) {
      EXPECT_NEAR(angle, 0.2, 0.05);
    }
  }
}

TEST(GyroPrior, ShapeIsTheLocalJacobianOfTheRotationsHomography) {
  // Pinhole: uv1 = pi(H [uv0; 1]) with H = K R K^-1, so d uv1 / d uv0 = (H_2x2 - uv1 h_3^T) / w in
  // closed form. A 35 deg turn: far from a rotation at the edges.
  const CameraModel pin(640, 512, 420, 418, 321, 255, Distortion::None, {});
  Mat3 K;
  K << 420, 0, 321, 0, 418, 255, 0, 0, 1;
  const Mat3 R = so3::exp(Vec3(0.1, 0.6, 0.05));
  const Mat3 H = K * R * K.inverse();
  int checked = 0;
  for (double u = 40; u < 620; u += 60)
    for (double v = 40; v < 500; v += 60) {
      const Vec3 x = H * Vec3(u, v, 1);
      if (x.z() <= 0) continue;
      const Vec2 uv1 = x.head<2>() / x.z();
      Mat2 expect;
      for (int c = 0; c < 2; ++c) expect.col(c) = (H.block<2, 1>(0, c) - uv1 * H(2, c)) / x.z();
      Mat2 J;
      const auto got = predictWithRotation(pin, R, Vec2(u, v), nullptr, &J);
      if (!got) continue;
      EXPECT_LT((J - expect).norm(), 2e-3 * expect.norm()) << "at " << u << ", " << v;
      ++checked;
    }
  EXPECT_GT(checked, 40);
  // Distorted: against a fine numeric derivative of the prediction itself; and the angle agrees
  // with the Jacobian's first column.
  const CameraModel cam(640, 512, 420, 418, 321, 255, Distortion::RadTan, {-0.3, 0.09, 0.001, -0.0005});
  for (const Vec2& uv0 : {Vec2(60, 70), Vec2(320, 250), Vec2(590, 440)}) {
    Mat2 J, fine;
    double angle = 0;
    const auto p = predictWithRotation(cam, so3::exp(Vec3(0.05, -0.3, 0.1)), uv0, &angle, &J);
    ASSERT_TRUE(p.has_value());
    const double h = 0.01;
    for (int c = 0; c < 2; ++c) {
      const Vec2 d = Vec2::Unit(c) * h;
      fine.col(c) = (*predictWithRotation(cam, so3::exp(Vec3(0.05, -0.3, 0.1)), uv0 + d) -
                     *predictWithRotation(cam, so3::exp(Vec3(0.05, -0.3, 0.1)), uv0 - d)) / (2 * h);
    }
    EXPECT_LT((J - fine).norm(), 5e-3) << uv0.transpose();
    EXPECT_NEAR(angle, std::atan2(J(1, 0), J(0, 0)), 0.01);
  }
}

struct Scene {
  std::vector<Vec3> f0, f1;
  std::vector<int> wrong;
};
Scene makeScene(const Mat3& R_c1_c0, const Vec3& t_c1_c0, int n, double outlier_fraction, unsigned seed) {
  std::mt19937 rng(seed);
  std::uniform_real_distribution<double> xy(-0.6, 0.6), depth(2.0, 12.0), unit(0, 1);
  std::normal_distribution<double> noise(0.0, 0.3 / 500.0);
  Scene s;
  for (int i = 0; i < n; ++i) {
    const Vec3 p0 = Vec3(xy(rng), xy(rng), 1.0) * depth(rng);
    const Vec3 p1 = R_c1_c0 * p0 + t_c1_c0;
    Vec3 f1 = p1 / p1.z();
    f1.x() += noise(rng);
    f1.y() += noise(rng);
    if (unit(rng) < outlier_fraction) {
      // A wrong match: some other place in the image, at least 5 px (at f = 500) off the true
      // epipolar line (a shift along the line is geometrically undetectable).
      const Vec3 f0 = p0.normalized();
      for (int tries = 0; tries < 100; ++tries) {
        Vec3 g = f1;
        g.x() += (unit(rng) < 0.5 ? -1 : 1) * (0.02 + 0.05 * unit(rng));
        g.y() += (unit(rng) < 0.5 ? -1 : 1) * (0.02 + 0.05 * unit(rng));
        if (t_c1_c0.norm() == 0 || epipolarAngularError(f0, g.normalized(), R_c1_c0, t_c1_c0) > 5.0 / 500.0) {
          f1 = g;
          break;
        }
      }
      s.wrong.push_back(i);
    }
    s.f0.push_back(p0.normalized());
    s.f1.push_back(f1.normalized());
  }
  return s;
}

TEST(OutlierRejection, TwoPointRansacRemovesInjectedWrongTracks) {
  const Mat3 R = so3::exp(Vec3(0.02, -0.04, 0.01));
  const Vec3 t(0.15, -0.05, 0.08);
  const Scene s = makeScene(R, t, 150, 0.2, 5);
  ASSERT_GT(s.wrong.size(), 15u);
  RansacConfig rc;
  rc.threshold = 1.5 / 500.0;
  Vec3 t_est;
  const auto inl = ransacTranslationKnownRotation(s.f0, s.f1, R, rc, &t_est);
  for (int i : s.wrong) EXPECT_EQ(inl[i], 0) << "wrong match " << i << " kept";
  int good_kept = 0;
  for (std::size_t i = 0; i < inl.size(); ++i) good_kept += inl[i];
  EXPECT_GE(good_kept, 0.95 * (150 - s.wrong.size()));
  EXPECT_GT(std::abs(t_est.dot(t.normalized())), 0.99);
}

TEST(OutlierRejection, TwoPointRansacKeepsEverythingUnderPureRotation) {
  const Mat3 R = so3::exp(Vec3(0.1, 0.05, -0.02));
  const Scene s = makeScene(R, Vec3::Zero(), 100, 0.0, 6);
  const auto inl = ransacTranslationKnownRotation(s.f0, s.f1, R, RansacConfig{});
  int kept = 0;
  for (auto k : inl) kept += k;
  EXPECT_GE(kept, 97);
}

TEST(OutlierRejection, EssentialRansacRemovesInjectedWrongTracks) {
  const Mat3 R = so3::exp(Vec3(0.02, -0.04, 0.01));
  const Scene s = makeScene(R, Vec3(0.2, 0.03, 0.05), 150, 0.2, 8);
  std::vector<Vec2> a, b;
  for (std::size_t i = 0; i < s.f0.size(); ++i) {
    a.push_back(s.f0[i].hnormalized());
    b.push_back(s.f1[i].hnormalized());
  }
  RansacConfig rc;
  rc.threshold = 1.5 / 500.0;
  const auto inl = ransacEssential(a, b, rc);
  for (int i : s.wrong) EXPECT_EQ(inl[i], 0);
  int good_kept = 0;
  for (auto k : inl) good_kept += k;
  EXPECT_GE(good_kept, 0.9 * (150 - s.wrong.size()));
}

}  // namespace
}  // namespace tptio
