// Online camera-IMU time offset under fast, quickly changing rotation: the images show the scene
// of td_true before their stamps (a lagging camera), the estimator must find td_true.
#include <gtest/gtest.h>

#include <cmath>
#include <array>
#include <random>

#include "synthetic.h"
#include "tptio/backend/estimator.h"

using namespace tptio;
using namespace tptio::backend;
using namespace tptio::testing;

namespace {

// Static for 1.5 s (static initialization), then handheld pans and tilts: ZYX Euler angles
// a (1 - cos(w u)) of 4-6 rad/s (peak rates 1.2-1.6 rad/s per axis, angular accelerations
// 6-7 rad/s^2, reversals every ~0.6 s) over a slow sway of the position.
struct FastRotation {
  double g = 9.81, t_static = 1.5;
  Vec3 amp = Vec3(0.2, 0.25, 0.4), w = Vec3(6.0, 5.0, 4.0);
  Vec3 p0 = Vec3(1.0, 0.0, 1.0), sway = Vec3(0.3, 0.2, 0.05), ws = Vec3(1.0, 0.8, 1.5);
  double u(double t) const { return std::max(0.0, t - t_static); }
  Vec3 pos(double t) const {
    const Vec3 c(std::cos(ws.x() * u(t)), std::cos(ws.y() * u(t)), std::cos(ws.z() * u(t)));
    return p0 + sway.cwiseProduct(Vec3::Ones() - c);
  }
  Vec3 acc(double t) const {
    if (t <= t_static) return Vec3::Zero();
    const Vec3 c(std::cos(ws.x() * u(t)), std::cos(ws.y() * u(t)), std::cos(ws.z() * u(t)));
    return sway.cwiseProduct(ws).cwiseProduct(ws).cwiseProduct(c);
  }
  Vec3 euler(double t) const {
    const Vec3 c(std::cos(w.x() * u(t)), std::cos(w.y() * u(t)), std::cos(w.z() * u(t)));
    return amp.cwiseProduct(Vec3::Ones() - c);
  }
  Vec3 eulerRate(double t) const {
    const Vec3 s(std::sin(w.x() * u(t)), std::sin(w.y() * u(t)), std::sin(w.z() * u(t)));
    return amp.cwiseProduct(w).cwiseProduct(s);
  }
  Quat q(double t) const { return quatFromEulerZYX(euler(t)); }
  Vec3 omega(double t) const { return bodyRateZYX(euler(t), eulerRate(t)); }
  ImuSample imu(double t) const { return imuSample(t, q(t), omega(t), acc(t), g); }
};

struct OffsetRun {
  double td = 0.0;     // final estimate, s
  double rms = 1e9;    // position error after aligning the first valid pose (translation + yaw)
  int valid = 0, frames = 0, resets = 0;
};

OffsetRun runWithOffset(double td_true, EstimatorConfig cfg, double duration = 8.0) {
  const FastRotation tr;
  SyntheticCamera cam;
  SyntheticScene scene(1500, 11);
  ImuNoise noise;
  cfg.imu_noise = noise;
  cfg.estimate_time_offset = true;
  Estimator est(cfg, cam.model(), cam.T_c_i);
  std::mt19937 rng(7);
  std::normal_distribution<double> N(0.0, 1.0);
  const double rate = 200.0;
  std::vector<ImuSample> imu;
  for (int k = 0; k <= static_cast<int>((duration + 0.2) * rate); ++k) {
    ImuSample s = tr.imu(k / rate);
    s.gyro += noise.gyro_noise_density * std::sqrt(rate) * Vec3(N(rng), N(rng), N(rng));
    s.accel += noise.accel_noise_density * std::sqrt(rate) * Vec3(N(rng), N(rng), N(rng));
    imu.push_back(s);
  }
  OffsetRun res;
  std::size_t next_imu = 0;
  bool aligned = false;
  SE3 T_align;
  double sq = 0.0;
  for (int k = 0; k / 30.0 < duration; ++k) {
    const double t = 0.1 + k / 30.0;
    const Timestamp ts = fromSeconds(t);
    while (next_imu < imu.size() && imu[next_imu].t <= ts) est.addImu(imu[next_imu++]);
    // The image stamped t shows the scene at t + td_true.
    const double t_scene = t + td_true;
    FrameFeatures f = scene.frame(ts, SE3(tr.q(t_scene), tr.pos(t_scene)), cam, 0.3);
    const FrameResult r = est.addFrame(f);
    ++res.frames;
    if (r.reset) ++res.resets;
    if (!r.valid) continue;
    const double t_state = toSeconds(r.state.t);
    const SE3 T_gt(tr.q(t_state), tr.pos(t_state));
    if (!aligned) {
      T_align = alignYawTranslation(T_gt, r.state.T_w_b);
      aligned = true;
    }
    const double e = (T_align * r.state.T_w_b.t - T_gt.t).norm();
    sq += e * e;
    ++res.valid;
  }
  res.td = est.timeOffset();
  if (res.valid) res.rms = std::sqrt(sq / res.valid);
  return res;
}

}  // namespace

// A 15 ms lag (above offset_state_threshold_s: the states move to image time + estimate) and a
// 6 ms one (below: the whole offset is corrected along the image velocities, where a velocity of
// half a frame earlier is most wrong).
TEST(TimeOffset, OnlineEstimateFindsTheLagUnderFastRotation) {
  for (const double td_true : {-0.015, -0.006}) {
    const OffsetRun r = runWithOffset(td_true, EstimatorConfig{});
    EXPECT_EQ(r.resets, 0) << "td_true " << td_true;
    EXPECT_GT(r.valid, r.frames * 3 / 4) << "td_true " << td_true;
    EXPECT_NEAR(r.td, td_true, 0.0015) << "td_true " << td_true;
    // Near-pure rotation 8-10 m from the walls: the position drifts by tens of cm whatever the
    // offset model (td_true = 0 alike); this only catches a diverged run.
    EXPECT_LT(r.rms, 1.5) << "td_true " << td_true;
  }
}

namespace {
// r = (a x + c td - y) / sigma on two scalar blocks (x, td).
struct LinearResidual final : public ceres::SizedCostFunction<1, 1, 1> {
  double a, c, y, sigma;
  LinearResidual(double a_, double c_, double y_, double s_) : a(a_), c(c_), y(y_), sigma(s_) {}
  bool Evaluate(double const* const* p, double* r, double** J) const override {
    r[0] = (a * p[0][0] + c * p[1][0] - y) / sigma;
    if (J && J[0]) J[0][0] = a / sigma;
    if (J && J[1]) J[1][0] = c / sigma;
    return true;
  }
};
}  // namespace

// The random walk on a prior block: in covariance form P' = P + diag(0, q) on (x, td), with
// the prior's minimizer unchanged (the step has zero mean).
TEST(TimeOffset, RandomWalkOnThePriorAddsVarianceToTheBlockOnly) {
  std::vector<double> x = {0.3}, td = {-0.01}, z = {1.0};
  MarginalizationInfo info;
  const std::vector<std::array<double, 4>> obs = {{1.0, 2.0, 0.5, 0.1}, {1.0, -1.0, 0.2, 0.2}, {0.5, 3.0, 0.1, 0.05}};
  for (const auto& o : obs) {
    ResidualBlockInfo rb;
    rb.cost = std::make_shared<LinearResidual>(o[0], o[1], o[2], o[3]);
    rb.blocks = {x.data(), td.data()};
    info.add(rb);
  }
  {  // a block that is marginalized out, coupled to x
    ResidualBlockInfo rb;
    rb.cost = std::make_shared<LinearResidual>(1.0, -1.0, 0.0, 0.3);
    rb.blocks = {z.data(), x.data()};
    rb.drop = {0};
    info.add(rb);
  }
  ASSERT_TRUE(info.marginalize());
  ASSERT_EQ(info.keptBlocks().size(), 2u);
  const int it = info.keptBlocks()[0] == td.data() ? 0 : 1;
  auto minimizer = [](const MarginalizationInfo& m) {  // argmin ||r0 + J0 dx||
    return Eigen::VectorXd(-(m.jacobian().transpose() * m.jacobian()).ldlt().solve(m.jacobian().transpose() * m.residual()));
  };
  const Eigen::MatrixXd P = info.information().inverse();
  const Eigen::VectorXd dx = minimizer(info);
  const double q = 0.004 * 0.004;
  MarginalizationInfo walked = info;
  EXPECT_FALSE(walked.addRandomWalk(z.data(), q));  // not a kept block
  ASSERT_TRUE(walked.addRandomWalk(td.data(), q));
  Eigen::MatrixXd P_expected = P;
  P_expected(it, it) += q;
  const Eigen::MatrixXd P_walked = walked.information().inverse();
  EXPECT_LT((P_walked - P_expected).norm(), 1e-9 * P_expected.norm()) << P_walked << "\n" << P_expected;
  EXPECT_LT((minimizer(walked) - dx).norm(), 1e-9);
  EXPECT_GT(P_walked(it, it), P(it, it));
}

// A prior on the offset at initialization (time_offset_prior_sigma, around the calibration's 0)
// steadies the first frames of motion but must not hold the estimate: the random walk lets it
// fade, and a 15 ms lag (3 sigma of a 5 ms prior) is still found.
TEST(TimeOffset, InitialPriorFadesAndTheLagIsStillFound) {
  EstimatorConfig cfg;
  cfg.time_offset_prior_sigma = 0.005;
  const OffsetRun r = runWithOffset(-0.015, cfg);
  EXPECT_EQ(r.resets, 0);
  EXPECT_GT(r.valid, r.frames * 3 / 4);
  EXPECT_NEAR(r.td, -0.015, 0.0015);
  EXPECT_LT(r.rms, 1.5);
  // The prior is applied: one far tighter than the data (under fast rotation one frame's
  // features carry ~1e7 s^-2 of information on td), without the random walk, holds the estimate
  // near the calibration's value.
  cfg.time_offset_prior_sigma = 1e-5;
  cfg.time_offset_random_walk = 0.0;
  const OffsetRun held = runWithOffset(-0.015, cfg);
  EXPECT_GT(held.td, -0.005) << "a 0.01 ms prior without random walk should hold td near 0";
}

// time_offset_min_features: solves with fewer tracks hold the offset. With 2 (no single track
// sets it) the lag is still found, since the solves under motion hold dozens of tracks; with more
// tracks than the window ever holds, the offset stays at the calibration's value.
TEST(TimeOffset, SmallSolvesHoldTheOffset) {
  EstimatorConfig cfg;
  cfg.time_offset_min_features = 2;
  const OffsetRun found = runWithOffset(-0.015, cfg);
  EXPECT_EQ(found.resets, 0);
  EXPECT_NEAR(found.td, -0.015, 0.0015);
  cfg.time_offset_min_features = 100000;
  const OffsetRun held = runWithOffset(-0.015, cfg);
  EXPECT_EQ(held.td, 0.0);
}
