#include <gtest/gtest.h>

#include "tptio/camera/camera.h"
#include "tptio/core/error.h"

using namespace tptio;

namespace {
std::vector<CameraModel> cameras() {
  return {
      CameraModel(640, 512, 420.0, 421.0, 319.5, 255.5, Distortion::None, {}),
      // EuRoC cam0 radtan
      CameraModel(752, 480, 458.654, 457.296, 367.215, 248.375, Distortion::RadTan,
                  {-0.28340811, 0.07395907, 0.00019359, 1.76187114e-05}),
      // A thermal lens with mild barrel distortion
      CameraModel(640, 512, 400.0, 400.0, 322.0, 250.0, Distortion::RadTan, {-0.12, 0.03, 1e-4, -2e-4}),
      // Kalibr equidistant (fisheye-like)
      CameraModel(640, 512, 280.0, 281.0, 320.3, 254.1, Distortion::Equidistant,
                  {-0.013, 0.02, -0.01, 0.002}),
  };
}
}  // namespace

TEST(Camera, RoundTripOverWholeImage) {
  for (const auto& cam : cameras()) {
    double worst = 0;
    for (int v = 0; v < cam.height(); v += 8) {
      for (int u = 0; u < cam.width(); u += 8) {
        const Vec2 uv(u + 0.25, v + 0.75);
        const auto bearing = cam.unproject(uv);
        ASSERT_TRUE(bearing.has_value()) << distortionName(cam.distortion()) << " at " << u << "," << v;
        EXPECT_NEAR(bearing->norm(), 1.0, 1e-12);
        Vec2 back;
        ASSERT_TRUE(cam.project(*bearing * 3.7, &back));
        worst = std::max(worst, (back - uv).norm());
      }
    }
    EXPECT_LT(worst, 1e-6) << distortionName(cam.distortion());
  }
}

TEST(Camera, ProjectJacobianMatchesNumeric) {
  const double h = 1e-6;
  for (const auto& cam : cameras()) {
    for (const Vec3& p : {Vec3(0.1, -0.2, 2.0), Vec3(-0.9, 0.6, 1.5), Vec3(0.0, 0.0, 1.0),
                         Vec3(1.0, 0.9, 1.6)}) {
      Vec2 uv;
      CameraModel::Mat23 J;
      ASSERT_TRUE(cam.project(p, &uv, &J));
      CameraModel::Mat23 Jn;
      for (int k = 0; k < 3; ++k) {
        Vec3 d = Vec3::Zero();
        d[k] = h;
        Vec2 a, b;
        cam.project(p + d, &a);
        cam.project(p - d, &b);
        Jn.col(k) = (a - b) / (2 * h);
      }
      EXPECT_LT((J - Jn).norm(), 1e-4 * (1.0 + J.norm())) << distortionName(cam.distortion());
    }
  }
}

TEST(Camera, DistortJacobianMatchesNumeric) {
  const double h = 1e-7;
  for (const auto& cam : cameras()) {
    for (const Vec2& xy : {Vec2(0.3, -0.2), Vec2(-0.6, 0.4), Vec2(1e-4, 2e-4)}) {
      Eigen::Matrix2d J;
      cam.distort(xy, &J);
      Eigen::Matrix2d Jn;
      for (int k = 0; k < 2; ++k) {
        Vec2 d = Vec2::Zero();
        d[k] = h;
        Jn.col(k) = (cam.distort(xy + d) - cam.distort(xy - d)) / (2 * h);
      }
      EXPECT_LT((J - Jn).norm(), 1e-6) << distortionName(cam.distortion());
    }
  }
}

TEST(Camera, PinholeClosedForm) {
  const CameraModel cam(640, 480, 500, 510, 320, 240, Distortion::None, {});
  Vec2 uv;
  ASSERT_TRUE(cam.project(Vec3(0.2, -0.1, 2.0), &uv));
  EXPECT_NEAR(uv.x(), 320 + 500 * 0.1, 1e-12);
  EXPECT_NEAR(uv.y(), 240 - 510 * 0.05, 1e-12);
  EXPECT_FALSE(cam.project(Vec3(0, 0, -1), &uv));
}

TEST(Camera, EquidistantClosedForm) {
  // With k = 0 the equidistant model is r_d = theta.
  const CameraModel cam(640, 480, 300, 300, 320, 240, Distortion::Equidistant, {0, 0, 0, 0});
  Vec2 uv;
  ASSERT_TRUE(cam.project(Vec3(1.0, 0.0, 1.0), &uv));
  EXPECT_NEAR(uv.x(), 320 + 300 * M_PI / 4, 1e-9);
}

TEST(Camera, ScaledMatchesDownsampling) {
  const auto cam = cameras()[2];
  const CameraModel half = cam.scaled(0.5);
  Vec2 full, h;
  ASSERT_TRUE(cam.project(Vec3(0.3, 0.1, 2.0), &full));
  ASSERT_TRUE(half.project(Vec3(0.3, 0.1, 2.0), &h));
  EXPECT_NEAR(h.x(), (full.x() + 0.5) * 0.5 - 0.5, 1e-12);
  EXPECT_EQ(half.width(), 320);
}

TEST(Camera, BadParametersThrow) {
  EXPECT_THROW(CameraModel(0, 480, 1, 1, 0, 0, Distortion::None, {}), InputError);
  EXPECT_THROW(CameraModel(640, 480, 1, 1, 0, 0, Distortion::RadTan, {0.1, 0.2}), InputError);
  EXPECT_THROW(parseDistortion("polynomial"), InputError);
  EXPECT_EQ(parseDistortion("radial-tangential"), Distortion::RadTan);
}
