#include <gtest/gtest.h>

#include "synthetic.h"
#include "tptio/backend/preintegration.h"

using namespace tptio;
using namespace tptio::backend;
using tptio::testing::AnalyticTrajectory;
using tptio::testing::makeImu;

namespace {
Preintegration integrateAll(const std::vector<ImuSample>& imu, const Vec3& ba, const Vec3& bg,
                            const ImuNoise& noise) {
  Preintegration pre(imu.front(), ba, bg, noise);
  for (size_t k = 1; k < imu.size(); ++k) pre.push(imu[k]);
  return pre;
}
// Ground-truth deltas between t0 and t1.
void trueDeltas(const AnalyticTrajectory& tr, double t0, double t1, Vec3* a, Vec3* b, Quat* q) {
  const double T = t1 - t0;
  const Vec3 g(0, 0, -tr.g);
  const Quat qi = tr.q(t0);
  *a = qi.conjugate() * (tr.pos(t1) - tr.pos(t0) - tr.vel(t0) * T - 0.5 * g * T * T);
  *b = qi.conjugate() * (tr.vel(t1) - tr.vel(t0) - g * T);
  *q = qi.conjugate() * tr.q(t1);
}
}  // namespace

TEST(Preintegration, ExactImuMatchesGroundTruthDelta) {
  AnalyticTrajectory tr;
  const double t0 = 1.0, t1 = 2.0;
  const auto imu = makeImu(tr, t0, t1, 200.0);
  const Preintegration pre = integrateAll(imu, Vec3::Zero(), Vec3::Zero(), ImuNoise{});
  Vec3 a, b;
  Quat q;
  trueDeltas(tr, t0, t1, &a, &b, &q);
  EXPECT_NEAR(pre.dt(), 1.0, 1e-12);
  EXPECT_LT((pre.alpha() - a).norm(), 2e-5);
  EXPECT_LT((pre.beta() - b).norm(), 2e-5);
  EXPECT_LT(so3::log(pre.gamma().conjugate() * q).norm(), 1e-5);
  // The residual of the true states is ~0 and predict() reproduces the state at t1.
  const Vec3 g(0, 0, -tr.g);
  const Vec15 r = pre.residual(tr.pos(t0), tr.q(t0), tr.vel(t0), Vec3::Zero(), Vec3::Zero(),
                               tr.pos(t1), tr.q(t1), tr.vel(t1), Vec3::Zero(), Vec3::Zero(), g);
  EXPECT_LT(r.norm(), 3e-5);
  Vec3 P, V;
  Quat Q;
  pre.predict(tr.pos(t0), tr.q(t0), tr.vel(t0), Vec3::Zero(), Vec3::Zero(), g, &P, &Q, &V);
  EXPECT_LT((P - tr.pos(t1)).norm(), 3e-5);
  EXPECT_LT((V - tr.vel(t1)).norm(), 3e-5);
}

TEST(Preintegration, KnownBiasIsRemoved) {
  AnalyticTrajectory tr;
  const Vec3 ba(0.1, -0.05, 0.2), bg(0.01, -0.02, 0.015);
  const auto imu = makeImu(tr, 0.0, 1.5, 200.0, nullptr, nullptr, ba, bg);
  const Preintegration pre = integrateAll(imu, ba, bg, ImuNoise{});
  Vec3 a, b;
  Quat q;
  trueDeltas(tr, 0.0, 1.5, &a, &b, &q);
  EXPECT_LT((pre.alpha() - a).norm(), 5e-5);
  EXPECT_LT((pre.beta() - b).norm(), 5e-5);
  // First-order correction from a wrong linearization bias is close to the exact result.
  const Preintegration off = integrateAll(imu, ba + Vec3(0.02, 0.01, -0.02), bg + Vec3(1e-3, -2e-3, 1e-3), ImuNoise{});
  EXPECT_LT((off.correctedAlpha(ba, bg) - a).norm(), 2e-4);
  EXPECT_LT((off.correctedBeta(ba, bg) - b).norm(), 2e-4);
  EXPECT_LT(so3::log(off.correctedGamma(bg).conjugate() * q).norm(), 1e-5);
}

TEST(Preintegration, BiasJacobiansMatchNumeric) {
  AnalyticTrajectory tr;
  const auto imu = makeImu(tr, 0.0, 1.0, 200.0);
  const Vec3 ba(0.05, 0.02, -0.03), bg(0.002, -0.001, 0.003);
  const Preintegration pre = integrateAll(imu, ba, bg, ImuNoise{});
  const double h = 1e-6;
  for (int k = 0; k < 3; ++k) {
    Vec3 d = Vec3::Zero();
    d[k] = h;
    const Preintegration pa = integrateAll(imu, ba + d, bg, ImuNoise{});
    const Preintegration ma = integrateAll(imu, ba - d, bg, ImuNoise{});
    const Preintegration pg = integrateAll(imu, ba, bg + d, ImuNoise{});
    const Preintegration mg = integrateAll(imu, ba, bg - d, ImuNoise{});
    const Vec3 dp_dba = (pa.alpha() - ma.alpha()) / (2 * h);
    const Vec3 dv_dba = (pa.beta() - ma.beta()) / (2 * h);
    const Vec3 dp_dbg = (pg.alpha() - mg.alpha()) / (2 * h);
    const Vec3 dv_dbg = (pg.beta() - mg.beta()) / (2 * h);
    const Vec3 dq_dbg = so3::log(mg.gamma().conjugate() * pg.gamma()) / (2 * h);
    const Mat15& J = pre.jacobian();
    EXPECT_LT((J.block<3, 3>(kP, kBa).col(k) - dp_dba).norm(), 1e-5 * (1 + dp_dba.norm()));
    EXPECT_LT((J.block<3, 3>(kV, kBa).col(k) - dv_dba).norm(), 1e-5 * (1 + dv_dba.norm()));
    EXPECT_LT((J.block<3, 3>(kP, kBg).col(k) - dp_dbg).norm(), 2e-3 * (1 + dp_dbg.norm()));
    EXPECT_LT((J.block<3, 3>(kV, kBg).col(k) - dv_dbg).norm(), 2e-3 * (1 + dv_dbg.norm()));
    EXPECT_LT((J.block<3, 3>(kR, kBg).col(k) - dq_dbg).norm(), 1e-4 * (1 + dq_dbg.norm()));
  }
}

TEST(Preintegration, CovarianceIsConsistentOverMonteCarlo) {
  AnalyticTrajectory tr;
  ImuNoise noise;  // inflated so that discretization error is negligible against the noise
  noise.accel_noise_density = 2e-2;
  noise.gyro_noise_density = 2e-3;
  noise.accel_random_walk = 3e-2;
  noise.gyro_random_walk = 2e-4;
  const double t0 = 0.5, t1 = 1.5;
  Vec3 a, b;
  Quat q;
  trueDeltas(tr, t0, t1, &a, &b, &q);
  std::mt19937 rng(42);
  const int runs = 300;
  double nees_sum = 0.0;
  Eigen::Matrix<double, 15, 1> sq_sum = Eigen::Matrix<double, 15, 1>::Zero();
  Mat15 P;
  for (int run = 0; run < runs; ++run) {
    const Vec3 ba0(0.05, -0.02, 0.03), bg0(0.003, 0.001, -0.002);
    std::vector<Vec3> bas, bgs;
    const auto imu = makeImu(tr, t0, t1, 200.0, &noise, &rng, ba0, bg0, &bas, &bgs);
    const Preintegration pre = integrateAll(imu, ba0, bg0, noise);
    Vec15 e;
    e.segment<3>(kP) = a - pre.alpha();
    e.segment<3>(kR) = so3::log(pre.gamma().conjugate() * q);
    e.segment<3>(kV) = b - pre.beta();
    e.segment<3>(kBa) = bas.back() - ba0;
    e.segment<3>(kBg) = bgs.back() - bg0;
    P = pre.covariance();
    nees_sum += e.dot(P.ldlt().solve(e));
    sq_sum += e.cwiseAbs2();
  }
  const double nees = nees_sum / runs;
  EXPECT_GT(nees, 13.0);
  EXPECT_LT(nees, 17.0);
  // Per-component variances agree with the diagonal (within Monte Carlo error, ~±25%).
  for (int i = 0; i < 15; ++i) {
    const double ratio = sq_sum[i] / runs / P(i, i);
    EXPECT_GT(ratio, 0.7) << "component " << i;
    EXPECT_LT(ratio, 1.35) << "component " << i;
  }
}

TEST(Preintegration, RepropagateEqualsFreshIntegration) {
  AnalyticTrajectory tr;
  const auto imu = makeImu(tr, 0.0, 0.5, 200.0);
  Preintegration pre = integrateAll(imu, Vec3::Zero(), Vec3::Zero(), ImuNoise{});
  const Vec3 ba(0.3, 0.1, -0.2), bg(0.05, 0.0, -0.02);
  pre.repropagate(ba, bg);
  const Preintegration fresh = integrateAll(imu, ba, bg, ImuNoise{});
  EXPECT_LT((pre.alpha() - fresh.alpha()).norm(), 1e-12);
  EXPECT_LT((pre.covariance() - fresh.covariance()).norm(), 1e-15);
  EXPECT_THROW(pre.push(imu.front()), std::invalid_argument);
}

// A dropout (one 0.3 s sample interval) must not be as certain as 0.3 s of 200 Hz data: over a
// gap the interval's mean measurement carries gap_accel_sigma / gap_gyro_sigma, so the velocity
// and rotation covariances grow by about (dt sigma)^2 -- closed form for a single interval.
TEST(Preintegration, ImuGapInflatesTheCovariance) {
  ImuNoise noise;
  ImuSample a, b;
  a.t = 0;
  b.t = fromSeconds(0.3);
  a.accel = b.accel = Vec3::Zero();  // no coupling of the gyro noise into the velocity
  Preintegration gap(a, Vec3::Zero(), Vec3::Zero(), noise);
  gap.push(b);
  ImuNoise no_gap_model = noise;
  no_gap_model.gap_dt = 0.0;  // disabled
  Preintegration plain(a, Vec3::Zero(), Vec3::Zero(), no_gap_model);
  plain.push(b);
  const double dt = 0.3;
  const double var_v = noise.accel_noise_density * noise.accel_noise_density * dt +
                       dt * dt * noise.gap_accel_sigma * noise.gap_accel_sigma;
  const double var_r = noise.gyro_noise_density * noise.gyro_noise_density * dt +
                       dt * dt * noise.gap_gyro_sigma * noise.gap_gyro_sigma;
  EXPECT_NEAR(gap.covariance()(6, 6), var_v, 1e-9 * var_v);    // kV block, x
  EXPECT_NEAR(gap.covariance()(3, 3), var_r, 1e-9 * var_r);    // kR block, x
  EXPECT_NEAR(plain.covariance()(6, 6), noise.accel_noise_density * noise.accel_noise_density * dt, 1e-12);
  // Ordinary 200 Hz sampling is untouched.
  ImuSample c = a;
  c.t = fromSeconds(0.005);
  Preintegration fine(a, Vec3::Zero(), Vec3::Zero(), noise);
  fine.push(c);
  EXPECT_NEAR(fine.covariance()(6, 6), noise.accel_noise_density * noise.accel_noise_density * 0.005, 1e-15);
}
