#include <gtest/gtest.h>

#include "synthetic.h"
#include "tptio/backend/initialization.h"

using namespace tptio;
using namespace tptio::backend;
using namespace tptio::testing;

namespace {
// A window of frames over [t0, t0 + span] with exact IMU preintegrations and tracked features.
struct Window {
  std::vector<double> t;
  FeatureTable features;
  std::vector<std::unique_ptr<Preintegration>> pre;
};
Window makeWindow(const AnalyticTrajectory& tr, const SyntheticCamera& cam, double t0, int n, double dt,
                  double pixel_noise, const Vec3& bg) {
  Window w;
  SyntheticScene scene(1500, 3);
  const auto imu = makeImu(tr, t0, t0 + (n - 1) * dt + 0.01, 200.0, nullptr, nullptr, Vec3::Zero(), bg);
  size_t next = 0;
  for (int k = 0; k < n; ++k) {
    const double t = t0 + k * dt;
    w.t.push_back(t);
    const FrameFeatures f = scene.frame(fromSeconds(t), SE3(tr.q(t), tr.pos(t)), cam, pixel_noise);
    w.features.addFrame(k, f.t, fromSeconds(k ? w.t[k - 1] : t), f);
    if (k == 0) {
      w.pre.emplace_back();
      while (next < imu.size() && imu[next].t <= f.t) ++next;
      continue;
    }
    ImuSample a = imu[next - 1];
    a.t = fromSeconds(w.t[k - 1]);
    auto p = std::make_unique<Preintegration>(a, Vec3::Zero(), Vec3::Zero(), ImuNoise{});
    while (next < imu.size() && imu[next].t <= f.t) p->push(imu[next++]);
    w.pre.push_back(std::move(p));
  }
  return w;
}

/// Visual SfM of the window's n frames with the gyro rotations (as the estimator runs it).
bool sfmOfWindow(const Window& w, int n, const SE3& T_i_c, SfmResult* sfm, std::string* why) {
  std::vector<Mat3> R_b0_bk(n, Mat3::Identity());
  for (int k = 1; k < n; ++k) R_b0_bk[k] = R_b0_bk[k - 1] * w.pre[k]->gamma().toRotationMatrix();
  SfmOptions opt;
  opt.min_parallax = 20.0 / 460.0;
  return solveSfm(w.features, n, R_b0_bk, T_i_c, opt, sfm, why);
}

/// pre[k] integrates frame k-1 -> k (pre[0] unused), as alignVisualInertial takes them.
std::vector<const Preintegration*> preintegrations(const Window& w) {
  std::vector<const Preintegration*> pres(w.pre.size(), nullptr);
  for (size_t k = 1; k < w.pre.size(); ++k) pres[k] = w.pre[k].get();
  return pres;
}
}  // namespace

TEST(Initialization, SfmRecoversCameraMotionUpToScale) {
  AnalyticTrajectory tr;
  tr.bob = 0.03;  // walking gait: accelerations make the scale observable
  SyntheticCamera cam;
  const int n = 11;
  Window w = makeWindow(tr, cam, 1.0, n, 0.2, 0.3, Vec3::Zero());
  SfmResult sfm;
  std::string why;
  const SE3 T_i_c = cam.T_c_i.inverse();
  ASSERT_TRUE(sfmOfWindow(w, n, T_i_c, &sfm, &why)) << why;
  // Truth: camera poses relative to frame l.
  const SE3 T_w_cl = SE3(tr.q(w.t[sfm.l]), tr.pos(w.t[sfm.l])) * T_i_c;
  std::vector<Vec3> p_true(n);
  for (int k = 0; k < n; ++k) {
    const SE3 T_l_ck = T_w_cl.inverse() * (SE3(tr.q(w.t[k]), tr.pos(w.t[k])) * T_i_c);
    p_true[k] = T_l_ck.t;
    EXPECT_LT(so3::log(Quat(sfm.R_l_c[k]).conjugate() * T_l_ck.q).norm(), 5e-3) << k;
  }
  const double s = p_true[n - 1].norm() / sfm.p_l_c[n - 1].norm();
  for (int k = 0; k < n; ++k) EXPECT_LT((s * sfm.p_l_c[k] - p_true[k]).norm(), 0.02) << k;

  const auto pres = preintegrations(w);
  AlignmentResult al;
  ASSERT_TRUE(alignVisualInertial(pres, sfm, T_i_c, 9.81, Vec3::Zero(), &al, &why)) << why;
  EXPECT_NEAR(al.scale, s, 0.1 * s);
  for (int k = 0; k < n; ++k) {
    // Compare velocity in the body frame and gravity direction (roll/pitch) with the truth.
    const Vec3 vb_true = tr.q(w.t[k]).conjugate() * tr.vel(w.t[k]);
    const Vec3 vb = al.q_w_b[k].conjugate() * al.v_w[k];
    EXPECT_LT((vb - vb_true).norm(), 0.1) << k;
    const Vec3 up_true = tr.q(w.t[k]).conjugate() * Vec3::UnitZ();
    const Vec3 up = al.q_w_b[k].conjugate() * Vec3::UnitZ();
    EXPECT_LT((up - up_true).norm(), 0.02) << k;
  }
}

TEST(Initialization, StationaryDetection) {
  AnalyticTrajectory tr;
  tr.static_until = 2.0;
  ImuNoise noise;
  std::mt19937 rng(1);
  const auto imu = makeImu(tr, 0.0, 4.0, 200.0, &noise, &rng, Vec3(0.02, 0, 0), Vec3(0.003, -0.002, 0.001));
  std::deque<ImuSample> q(imu.begin(), imu.end());
  const auto still = detectStationary(q, fromSeconds(1.9), 1.0, 0.1, 0.02, 9.81);
  EXPECT_TRUE(still.stationary);
  EXPECT_LT((still.mean_gyro - Vec3(0.003, -0.002, 0.001)).norm(), 5e-4);
  const Quat q_w_b = gravityAlignedRotation(still.mean_accel);
  EXPECT_LT(((q_w_b * Vec3::UnitZ()) - (removeYaw(tr.q(0.0)) * Vec3::UnitZ())).norm(), 0.01);
  EXPECT_FALSE(detectStationary(q, fromSeconds(3.9), 1.0, 0.1, 0.02, 9.81).stationary);
}

// At rest the reading is R_w_b^T (0, 0, g) + b: its excess over g along itself is the bias along
// gravity; the part across it is a tilt and comes out zero.
TEST(Initialization, StaticAccelBiasIsTheReadingsExcessAlongGravity) {
  const Quat q_w_b(Eigen::AngleAxisd(0.2, Vec3(1, 2, 0).normalized()));
  const Vec3 b(0.03, -0.02, 0.05);
  const double g = 9.81;
  const Vec3 f_b = q_w_b.conjugate() * Vec3(0, 0, g) + b;
  const Vec3 ba = staticAccelBias(f_b, g);
  const Vec3 up = f_b.normalized();
  // Second order: the reading is longer than g + b_up by about |b_perp|^2 / 2g.
  EXPECT_NEAR(ba.dot(up), b.dot(q_w_b.conjugate() * Vec3::UnitZ()), b.squaredNorm() / g);
  EXPECT_LT((ba - ba.dot(up) * up).norm(), 1e-12);
  // With it, the reading minus the bias has exactly the magnitude g along the same direction.
  EXPECT_NEAR((f_b - ba).norm(), g, 1e-9);
  EXPECT_LT(((f_b - ba).normalized() - up).norm(), 1e-12);
  EXPECT_EQ(staticAccelBias(Vec3::Zero(), g), Vec3::Zero());
}

// The alignment's scale uncertainty tells a well excited window (smooth motion with
// accelerations of ~0.5 m/s^2 plus a head bob) from a steady walk at constant speed, where the
// scale rests on a sub-centimetre bob against noisy visual positions.
TEST(Initialization, AlignmentScaleStdSeparatesExcitedFromSteadyMotion) {
  SyntheticCamera cam;
  const SE3 T_i_c = cam.T_c_i.inverse();
  auto align = [&](const AnalyticTrajectory& tr, double* rel_err, double* rel_std) {
    const int n = 11;
    Window w = makeWindow(tr, cam, 1.0, n, 0.2, 0.3, Vec3::Zero());
    SfmResult sfm;
    std::string why;
    ASSERT_TRUE(sfmOfWindow(w, n, T_i_c, &sfm, &why)) << why;
    const SE3 T_w_cl = SE3(tr.q(w.t[sfm.l]), tr.pos(w.t[sfm.l])) * T_i_c;
    const SE3 T_l_cn = T_w_cl.inverse() * (SE3(tr.q(w.t[n - 1]), tr.pos(w.t[n - 1])) * T_i_c);
    const double s_true = T_l_cn.t.norm() / sfm.p_l_c[n - 1].norm();
    const auto pres = preintegrations(w);
    AlignmentResult al;
    ASSERT_TRUE(alignVisualInertial(pres, sfm, T_i_c, 9.81, Vec3::Zero(), &al, &why)) << why;
    *rel_err = std::abs(al.scale / s_true - 1.0);
    *rel_std = al.scale_rel_std;
  };
  AnalyticTrajectory excited;
  excited.bob = 0.03;
  double err_excited = 0, std_excited = 0;
  align(excited, &err_excited, &std_excited);
  AnalyticTrajectory steady;
  steady.cruise = Vec3(1.6, 0.0, 0.0);
  steady.speed = 0.02;
  steady.rot = 0.1;
  steady.bob = 0.004;
  double err_steady = 0, std_steady = 0;
  align(steady, &err_steady, &std_steady);
  EXPECT_LT(std_excited, 0.08);
  EXPECT_LT(err_excited, 3.0 * std_excited + 0.01);
  EXPECT_GT(std_steady, 3.0 * std_excited);
  EXPECT_GT(std_steady, 0.1);
}

// The bearing alignment (no scale unknown: positions from the preintegration) on the walking
// window of SfmRecoversCameraMotionUpToScale: with exact bearings and IMU its linear system is
// consistent, so velocity and gravity come out exact. Noise shrinks it too (0.3 px: speed 0.88x,
// an algebraic error); the refinement of the window (init_refine_iterations) removes that.
TEST(Initialization, BearingAlignmentRecoversVelocityAndGravity) {
  AnalyticTrajectory tr;
  tr.bob = 0.03;
  SyntheticCamera cam;
  const int n = 11;
  const SE3 T_i_c = cam.T_c_i.inverse();
  for (double noise : {0.0, 0.3}) {
    Window w = makeWindow(tr, cam, 1.0, n, 0.2, noise, Vec3::Zero());
    SfmResult sfm;
    std::string why;
    ASSERT_TRUE(sfmOfWindow(w, n, T_i_c, &sfm, &why)) << why;
    const auto pres = preintegrations(w);
    AlignmentResult al;
    ASSERT_TRUE(alignWithBearings(pres, sfm, w.features, T_i_c, 9.81, Vec3::Zero(), &al, &why)) << why;
    double max_dv = 0.0, max_dup = 0.0, speed_ratio = 0.0;
    for (int k = 0; k < n; ++k) {
      const Vec3 vb_true = tr.q(w.t[k]).conjugate() * tr.vel(w.t[k]);
      const Vec3 vb = al.q_w_b[k].conjugate() * al.v_w[k];
      max_dv = std::max(max_dv, (vb - vb_true).norm());
      const Vec3 up_true = tr.q(w.t[k]).conjugate() * Vec3::UnitZ();
      max_dup = std::max(max_dup, (al.q_w_b[k].conjugate() * Vec3::UnitZ() - up_true).norm());
      speed_ratio += vb.norm() / vb_true.norm() / n;
    }
    std::printf("bearing alignment, %.1f px: max velocity error %.4f m/s, max up error %.5f, mean speed ratio %.3f\n",
                noise, max_dv, max_dup, speed_ratio);
    EXPECT_LT(max_dv, noise == 0.0 ? 0.01 : 0.2);
    EXPECT_LT(max_dup, noise == 0.0 ? 2e-3 : 0.02);
  }
}
