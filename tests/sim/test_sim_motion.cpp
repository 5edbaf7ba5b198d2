// Trajectory and IMU tests: analytic derivatives vs numeric ones, and integrating the noise-free
// IMU stream reproduces the ground truth (which fails for any wrong frame or gravity convention).
#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>

#include "tptio/sim/imu.h"
#include "tptio/sim/scenario.h"
#include "tptio/sim/trajectory.h"

using namespace tptio;
using namespace tptio::sim;

namespace {

struct Integrated {
  SE3 T;
  Vec3 v;
};

/// RK4 on (R, p, v) with the IMU measurements linearly interpolated between samples.
/// rotate_accel = false / gravity_sign = -1 emulate wrong conventions.
Integrated integrate(const std::vector<ImuSample>& imu, const NavState& start, double gravity,
                     bool rotate_accel = true, double gravity_sign = 1.0) {
  Quat q = start.T_w_b.q;
  Vec3 p = start.T_w_b.t, v = start.v_w;
  const Vec3 g(0, 0, -gravity * gravity_sign);
  for (size_t k = 0; k + 1 < imu.size(); ++k) {
    const double dt = toSeconds(imu[k + 1].t - imu[k].t);
    auto w_at = [&](double s) { return (1 - s) * imu[k].gyro + s * imu[k + 1].gyro; };
    auto a_at = [&](double s) { return (1 - s) * imu[k].accel + s * imu[k + 1].accel; };
    // State derivative: q' = q * (0, w/2), p' = v, v' = R a + g.
    struct D {
      Eigen::Vector4d dq;
      Vec3 dp, dv;
    };
    auto deriv = [&](const Quat& qq, const Vec3& vv, double s) {
      const Quat wq(0, 0.5 * w_at(s).x(), 0.5 * w_at(s).y(), 0.5 * w_at(s).z());
      const Quat dq = qq * wq;
      const Vec3 acc = rotate_accel ? Vec3(qq.normalized() * a_at(s)) : a_at(s);
      return D{dq.coeffs(), vv, acc + g};
    };
    auto addq = [](const Quat& a, const Eigen::Vector4d& d, double h) {
      Quat r;
      r.coeffs() = a.coeffs() + h * d;
      return r;
    };
    const D k1 = deriv(q, v, 0.0);
    const D k2 = deriv(addq(q, k1.dq, 0.5 * dt), v + 0.5 * dt * k1.dv, 0.5);
    const D k3 = deriv(addq(q, k2.dq, 0.5 * dt), v + 0.5 * dt * k2.dv, 0.5);
    const D k4 = deriv(addq(q, k3.dq, dt), v + dt * k3.dv, 1.0);
    q.coeffs() += dt / 6.0 * (k1.dq + 2 * k2.dq + 2 * k3.dq + k4.dq);
    q.normalize();
    p += dt / 6.0 * (k1.dp + 2 * k2.dp + 2 * k3.dp + k4.dp);
    v += dt / 6.0 * (k1.dv + 2 * k2.dv + 2 * k3.dv + k4.dv);
  }
  return {SE3(q, p), v};
}

}  // namespace

TEST(BSpline, DerivativesMatchNumeric) {
  const UniformBSpline s = UniformBSpline::approximating(0.0, 0.4, {0, 1, 3, 2, 2, -1, 0.5, 4});
  for (double t = 0.05; t < s.tEnd() - 0.05; t += 0.037) {
    double f, df, ddf;
    s.eval(t, &f, &df, &ddf);
    const double h = 1e-5;
    EXPECT_NEAR(df, (s(t + h) - s(t - h)) / (2 * h), 1e-6);
    double dfp, dfm;
    s.eval(t + h, nullptr, &dfp);
    s.eval(t - h, nullptr, &dfm);
    EXPECT_NEAR(ddf, (dfp - dfm) / (2 * h), 1e-4);
  }
}

TEST(BSpline, InterpolatingPassesThroughSamples) {
  const std::vector<double> samples = {0.3, -1.0, 2.0, 2.5, 0.0, 1.0};
  const UniformBSpline s = UniformBSpline::interpolating(1.0, 0.5, samples);
  for (size_t j = 0; j < samples.size(); ++j) EXPECT_NEAR(s(1.0 + 0.5 * j), samples[j], 1e-10);
}

TEST(Trajectory, AnalyticDerivativesMatchNumeric) {
  for (const char* name : {"demo", "drone_aggressive", "fast_rotation"}) {
    const BodyTrajectory traj = buildMotion(scenarioConfig(name));
    for (double t = 2.5; t < 15.0; t += 0.731) {
      const MotionState s = traj.at(t);
      const double h = 1e-5;
      const MotionState sp = traj.at(t + h), sm = traj.at(t - h);
      EXPECT_LT((s.v_w - (sp.T_w_b.t - sm.T_w_b.t) / (2 * h)).norm(), 1e-5) << name << " t=" << t;
      EXPECT_LT((s.a_w - (sp.v_w - sm.v_w) / (2 * h)).norm(), 1e-3) << name << " t=" << t;
      // Body angular rate: R(t)^T R(t + h) = Exp(omega_b h).
      const Vec3 w_num = so3::log(Mat3(sm.T_w_b.R().transpose() * sp.T_w_b.R())) / (2 * h);
      EXPECT_LT((s.omega_b - w_num).norm(), 1e-5) << name << " t=" << t;
    }
  }
}

TEST(Trajectory, StaticStartIsStatic) {
  const BodyTrajectory traj = buildMotion(scenarioConfig("demo"));
  for (double t = 0.0; t < 1.5; t += 0.05) {
    const MotionState s = traj.at(t);
    EXPECT_LT(s.v_w.norm(), 1e-12);
    EXPECT_LT(s.omega_b.norm(), 1e-12);
    EXPECT_LT(s.a_w.norm(), 1e-12);
  }
  // ... and then it moves with walking speed.
  double vmax = 0;
  for (double t = 3; t < 15; t += 0.1) vmax = std::max(vmax, traj.at(t).v_w.norm());
  EXPECT_GT(vmax, 0.5);
  EXPECT_LT(vmax, 1.5);
}

TEST(Imu, StaticReadsGravityUp) {
  const BodyTrajectory traj = buildMotion(scenarioConfig("drone_aggressive"));  // level at rest
  const ImuSample m = idealImu(traj, 0.5, 9.81);
  EXPECT_NEAR(m.accel.z(), 9.81, 1e-9);  // specific force points up in a level body frame
  EXPECT_NEAR(m.accel.head<2>().norm(), 0.0, 1e-9);
  EXPECT_NEAR(m.gyro.norm(), 0.0, 1e-12);
}

TEST(Imu, IntegratingNoiseFreeImuReproducesGroundTruth) {
  for (const char* name : {"demo", "drone_aggressive", "fast_rotation"}) {
    SimConfig cfg = scenarioConfig(name);
    cfg.imu.noise = false;
    const BodyTrajectory traj = buildMotion(cfg);
    const ImuStream s = simulateImu(traj, cfg.epoch_ns, 1.0, 11.0, cfg.imu, 7);
    ASSERT_EQ(s.samples.size(), 2001u);
    const Integrated r = integrate(s.samples, s.truth.front(), cfg.imu.gravity);
    const NavState& gt = s.truth.back();
    const double dp = (r.T.t - gt.T_w_b.t).norm();
    const double dr = so3::log(Mat3(r.T.R().transpose() * gt.T_w_b.R())).norm() * 180.0 / M_PI;
    EXPECT_LT(dp, 0.01) << name;  // 1 cm after 10 s
    EXPECT_LT(dr, 0.02) << name;  // degrees
    EXPECT_LT((r.v - gt.v_w).norm(), 0.003) << name;
    // The same bound rejects wrong conventions: specific force not rotated, gravity flipped.
    const Integrated bad1 = integrate(s.samples, s.truth.front(), cfg.imu.gravity, false);
    const Integrated bad2 = integrate(s.samples, s.truth.front(), cfg.imu.gravity, true, -1.0);
    EXPECT_GT((bad1.T.t - gt.T_w_b.t).norm(), 0.5) << name;
    EXPECT_GT((bad2.T.t - gt.T_w_b.t).norm(), 0.5) << name;
  }
}

TEST(Imu, NoiseAndBiasWalkMatchKalibrUnits) {
  SimConfig cfg = scenarioConfig("demo");
  cfg.imu.gyro_bias_sigma = 0;
  cfg.imu.accel_bias_sigma = 0;
  const BodyTrajectory traj = buildMotion(cfg);
  ImuConfig clean = cfg.imu;
  clean.noise = false;
  const ImuStream ref = simulateImu(traj, cfg.epoch_ns, 0.0, 1.5, clean, 1);
  // Static part (t < 1.5 s) plus more: measure white noise on [0, 1.5] s repeatedly over seeds.
  double sg = 0, sa = 0;
  long n = 0;
  double bias_var_g = 0;
  const int seeds = 40;
  for (int seed = 1; seed <= seeds; ++seed) {
    const ImuStream s = simulateImu(traj, cfg.epoch_ns, 0.0, 1.5, cfg.imu, seed);
    for (size_t k = 0; k < s.samples.size(); ++k) {
      const Vec3 eg = s.samples[k].gyro - s.truth[k].bias_gyro - ref.samples[k].gyro;
      const Vec3 ea = s.samples[k].accel - s.truth[k].bias_accel - ref.samples[k].accel;
      sg += eg.squaredNorm();
      sa += ea.squaredNorm();
      n += 3;
    }
    bias_var_g += s.truth.back().bias_gyro.squaredNorm() / 3.0;
  }
  const double dt = 1.0 / cfg.imu.rate_hz;
  EXPECT_NEAR(std::sqrt(sg / n), cfg.imu.gyro_noise_density / std::sqrt(dt), 0.03 * cfg.imu.gyro_noise_density / std::sqrt(dt));
  EXPECT_NEAR(std::sqrt(sa / n), cfg.imu.accel_noise_density / std::sqrt(dt), 0.03 * cfg.imu.accel_noise_density / std::sqrt(dt));
  // Bias random walk after 1.5 s: std = sigma_bg * sqrt(1.5).
  const double expected = cfg.imu.gyro_random_walk * std::sqrt(1.5);
  EXPECT_NEAR(std::sqrt(bias_var_g / seeds), expected, 0.25 * expected);
}

TEST(Trajectory, InterpolatedPosesFollowTheInput) {
  // Poses of a smooth analytic motion at 100 Hz -> spline at 0.05 s -> compare.
  Trajectory poses;
  // The body's x axis points up, as EuRoC's IMU: pitch -90 deg, singular for plain Euler angles.
  const Mat3 x_up = eulerToRotation(0.0, -M_PI / 2, 0.0);
  auto pose = [&](double t) {
    const Vec3 p(std::sin(0.5 * t), 0.3 * t, 1.0 + 0.1 * std::cos(t));
    return SE3(Mat3(eulerToRotation(0.4 * t, 0.1 * std::sin(t), 0.05 * t) * x_up), p);
  };
  for (int i = 0; i <= 1000; ++i) poses.push_back({1000000000LL * 100 + i * 10000000LL, pose(i * 0.01)});
  Timestamp t0;
  const BodyTrajectory traj = interpolatePoses(poses, 0.05, &t0);
  EXPECT_EQ(t0, poses.front().t);
  for (double t = 0.5; t < 9.5; t += 0.173) {
    const MotionState s = traj.at(t);
    const SE3 ref = pose(t);
    EXPECT_LT((s.T_w_b.t - ref.t).norm(), 1e-3);
    EXPECT_LT(so3::log(Mat3(s.T_w_b.R().transpose() * ref.R())).norm(), 1e-3);
    // Body rate matches the numeric derivative of the interpolated attitude.
    const double h = 1e-5;
    const Vec3 w_num = so3::log(Mat3(traj.at(t - h).T_w_b.R().transpose() * traj.at(t + h).T_w_b.R())) / (2 * h);
    EXPECT_LT((s.omega_b - w_num).norm(), 1e-5);
  }
}
