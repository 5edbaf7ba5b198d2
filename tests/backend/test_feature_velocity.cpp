// Image velocities of the window's observations (FeatureTable::addFrame): the time-offset
// correction of the reprojection factor, x(td) = x - td v, needs the velocity at the frame time.
#include <gtest/gtest.h>

#include <random>

#include "tptio/backend/feature_table.h"
#include "tptio/core/lie.h"

using namespace tptio;
using namespace tptio::backend;

namespace {

// A camera rotating about a fixed axis with constant angular acceleration (the start of a fast
// handheld pan: 2 rad/s, +40 rad/s^2) while translating at constant velocity, in front of static
// points 1.5-6 m away. Times in seconds; the frame of interest is at t = 0.
struct AcceleratingCamera {
  Vec3 axis = Vec3(0.3, 1.0, 0.2).normalized();
  double w0 = 2.0, alpha = 40.0;  // rad/s, rad/s^2
  Vec3 v_w = Vec3(0.4, -0.1, 0.2);  // m/s
  double angle(double t) const { return w0 * t + 0.5 * alpha * t * t; }
  Mat3 R_w_c(double t) const { return so3::exp(angle(t) * axis); }
  Vec3 p_w_c(double t) const { return v_w * t; }
  /// Angular rate in the camera frame: with a fixed axis, R' = R hat(theta' a).
  Vec3 omega_c(double t) const { return (w0 + alpha * t) * axis; }
  bool project(const Vec3& p_w, double t, Vec2* xy) const {
    const Vec3 p_c = R_w_c(t).transpose() * (p_w - p_w_c(t));
    if (p_c.z() < 0.1) return false;
    *xy = p_c.head<2>() / p_c.z();
    return true;
  }
};

std::vector<Vec3> pointsInView(const AcceleratingCamera& cam, int n, std::uint32_t seed) {
  std::mt19937 rng(seed);
  std::uniform_real_distribution<double> U(-0.5, 0.5), Z(1.5, 6.0);
  std::vector<Vec3> pts;
  for (int i = 0; i < n; ++i) {
    const double z = Z(rng);
    pts.push_back(cam.R_w_c(0.0) * Vec3(U(rng) * z, U(rng) * z * 0.8, z));
  }
  return pts;
}

// Mean error of the velocities FeatureTable gives the observations of the frame at t = 0, with
// and without the gyro's FrameMotion, against the true instantaneous image velocity.
struct VelocityErrors {
  double gyro = 0, backward = 0, true_speed = 0, anchor_gyro = 0;
  int n = 0;
};

VelocityErrors measure(const AcceleratingCamera& cam, double dt) {
  const auto pts = pointsInView(cam, 60, 5);
  FrameFeatures prev, cur;
  prev.t = fromSeconds(-dt);
  cur.t = 0;
  std::vector<Vec2> v_true, v_true_prev;
  for (std::size_t i = 0; i < pts.size(); ++i) {
    Vec2 a, b, ap = Vec2::Zero(), am = Vec2::Zero(), bp = Vec2::Zero(), bm = Vec2::Zero();
    const double h = 1e-6;
    if (!cam.project(pts[i], -dt, &a) || !cam.project(pts[i], 0.0, &b)) continue;
    cam.project(pts[i], h, &bp);
    cam.project(pts[i], -h, &bm);
    cam.project(pts[i], -dt + h, &ap);
    cam.project(pts[i], -dt - h, &am);
    FeatureObservation o;
    o.id = static_cast<std::int64_t>(i);
    o.xy = a;
    prev.features.push_back(o);
    o.xy = b;
    cur.features.push_back(o);
    v_true.push_back((bp - bm) / (2 * h));
    v_true_prev.push_back((ap - am) / (2 * h));
  }
  FrameMotion m_prev, m_cur;
  m_prev.omega_c = cam.omega_c(-dt);
  m_cur.omega_c = cam.omega_c(0.0);
  m_cur.R_c_cprev = cam.R_w_c(0.0).transpose() * cam.R_w_c(-dt);

  FeatureTable with_gyro, backward;
  with_gyro.addFrame(0, prev.t, prev.t, prev, &m_prev);
  EXPECT_EQ(with_gyro.addFrame(1, cur.t, prev.t, cur, &m_cur), static_cast<int>(cur.features.size()));
  backward.addFrame(0, prev.t, prev.t, prev);
  backward.addFrame(1, cur.t, prev.t, cur);
  VelocityErrors e;
  for (std::size_t k = 0; k < cur.features.size(); ++k) {
    const auto id = cur.features[k].id;
    const auto& tg = with_gyro.tracks().at(id);
    const auto& tb = backward.tracks().at(id);
    e.gyro += (tg.at(1)->vel - v_true[k]).norm();
    e.backward += (tb.at(1)->vel - v_true[k]).norm();
    e.anchor_gyro += (tg.at(0)->vel - v_true_prev[k]).norm();
    e.true_speed += v_true[k].norm();
    ++e.n;
  }
  e.gyro /= e.n;
  e.backward /= e.n;
  e.anchor_gyro /= e.n;
  e.true_speed /= e.n;
  return e;
}

}  // namespace

TEST(FeatureVelocity, RotationalImageVelocityMatchesNumericDerivative) {
  std::mt19937 rng(3);
  std::uniform_real_distribution<double> U(-1.0, 1.0);
  for (int i = 0; i < 20; ++i) {
    const Vec3 omega(3 * U(rng), 3 * U(rng), 3 * U(rng));
    const Vec3 p_c0(U(rng), 0.8 * U(rng), 2.0 + U(rng));
    // The camera rotates as R_c0_c(t) = Exp(omega t): p_c(t) = Exp(omega t)^T p_c0.
    auto xy = [&](double t) {
      const Vec3 p = so3::exp(omega * t).transpose() * p_c0;
      return Vec2(p.head<2>() / p.z());
    };
    const double h = 1e-6;
    const Vec2 numeric = (xy(h) - xy(-h)) / (2 * h);
    const Vec2 analytic = rotationalImageVelocity(xy(0.0), omega);
    EXPECT_LT((analytic - numeric).norm(), 1e-6 * (1.0 + numeric.norm())) << "case " << i;
  }
}

// Under angular acceleration the backward difference is the velocity of half a frame earlier
// (error ~ alpha dt / 2 per unit of image radius); the gyro rate at the frame time plus the
// rotation-compensated translational flow is the instantaneous velocity up to the (small) change
// of the translational flow over the frame.
TEST(FeatureVelocity, GyroVelocityIsUnbiasedUnderAngularAcceleration) {
  const AcceleratingCamera cam;
  const VelocityErrors e = measure(cam, 1.0 / 30.0);
  ASSERT_GE(e.n, 30);
  // alpha dt / 2 = 0.67 rad/s against 2 rad/s: the backward difference is ~30 % off.
  EXPECT_GT(e.backward, 0.2 * e.true_speed);
  EXPECT_LT(e.gyro, 0.01 * e.true_speed);
  EXPECT_LT(e.gyro, 0.05 * e.backward);
  // A new track's first observation gets the gyro rotation at its own time plus the
  // translational flow of the first pair.
  EXPECT_LT(e.anchor_gyro, 0.02 * e.true_speed);
}

// At constant angular rate and no translation both are exact up to second-order terms; the gyro
// velocity stays exact when the motion is pure rotation (no depth needed).
TEST(FeatureVelocity, PureRotationIsExactAndConstantRateAgreesWithBackwardDifference) {
  AcceleratingCamera cam;
  cam.alpha = 0.0;
  cam.v_w.setZero();
  const VelocityErrors e = measure(cam, 1.0 / 30.0);
  ASSERT_GE(e.n, 30);
  EXPECT_LT(e.gyro, 1e-9 + 1e-6 * e.true_speed);
  EXPECT_LT(e.backward, 0.05 * e.true_speed);
}
