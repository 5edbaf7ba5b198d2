// The estimator alone on a simulator scenario's trajectory and IMU, with ideal tracks: the floor
// under what the frontend's tracks cost (results log, session 29: lab_loop rendered without noise
// or lag loses 0.47 % of the path through its tracks; with ideal ones the estimator gets 0.013 %).
#include <gtest/gtest.h>

#include <cmath>
#include <random>

#include "tptio/backend/estimator.h"
#include "tptio/results/eval.h"
#include "tptio/sim/imu.h"
#include "tptio/sim/scenario.h"

using namespace tptio;

namespace {

struct IdealRun {
  results::EvalResult eval;
  int resets = 0;
  double max_speed_ratio_error = 0.0;  ///< over 2 s windows after the first 2 s of poses
};

// Landmarks at random pixels and depths (2-12 m) in the view, each tracked while in the image for
// a random (exponential, mean 60 frames) life; `pixel_noise` px on each observation; the IMU as
// the simulator makes it (noise and biases as the scenario's, seed 1).
IdealRun runIdeal(const std::string& scenario, double duration_s, double pixel_noise) {
  sim::SimConfig cfg = sim::scenarioConfig(scenario);
  const sim::BodyTrajectory traj = sim::buildMotion(cfg);
  const CameraModel cam = sim::buildCamera(cfg.camera);
  const SE3 T_c_i = cfg.camera.T_c_i;
  const double t0 = 0.0;  // sequence time 0, as the simulator renders
  const sim::ImuStream imu = sim::simulateImu(traj, cfg.epoch_ns, t0, t0 + duration_s + 0.1, cfg.imu, 1);
  backend::EstimatorConfig ecfg;
  ecfg.gravity = cfg.imu.gravity;
  ecfg.imu_noise.gyro_noise_density = cfg.imu.gyro_noise_density;
  ecfg.imu_noise.gyro_random_walk = cfg.imu.gyro_random_walk;
  ecfg.imu_noise.accel_noise_density = cfg.imu.accel_noise_density;
  ecfg.imu_noise.accel_random_walk = cfg.imu.accel_random_walk;
  backend::Estimator est(ecfg, cam, T_c_i);

  std::mt19937 rng(7);
  std::uniform_real_distribution<double> U(0.0, 1.0);
  std::normal_distribution<double> N(0.0, 1.0);
  struct Landmark {
    Vec3 p_w;
    std::int64_t id;
    int life;
  };
  std::vector<Landmark> live;
  std::int64_t next_id = 0;
  Trajectory gt, out;
  std::vector<std::pair<double, double>> speeds;  // (estimated, true) per valid frame
  IdealRun run;
  std::size_t k_imu = 0;
  const double period = 1.0 / cfg.camera.rate_hz;
  for (int k = 0; k * period < duration_s; ++k) {
    const double t = t0 + k * period;
    const Timestamp ts = cfg.epoch_ns + static_cast<Timestamp>(std::llround((t - t0) * 1e9));
    while (k_imu < imu.samples.size() && imu.samples[k_imu].t <= ts + 6'000'000) est.addImu(imu.samples[k_imu++]);
    const sim::MotionState s = traj.at(t);
    const SE3 T_c_w = T_c_i * s.T_w_b.inverse();
    std::vector<Landmark> kept;
    for (auto& l : live) {
      const Vec3 p_c = T_c_w * l.p_w;
      Vec2 uv;
      if (l.life-- > 0 && p_c.z() > 0.3 && cam.project(p_c, &uv) && cam.inImage(uv, 8)) kept.push_back(l);
    }
    live = std::move(kept);
    while (live.size() < 150) {
      const double z = 2.0 + 10.0 * U(rng);
      const Vec3 p_c((U(rng) - 0.5) * z, (U(rng) - 0.5) * 0.8 * z, z);
      Vec2 uv;
      if (!cam.project(p_c, &uv) || !cam.inImage(uv, 8)) continue;
      live.push_back({s.T_w_b * (T_c_i.inverse() * p_c), next_id++, static_cast<int>(-60.0 * std::log(1.0 - U(rng) + 1e-12))});
    }
    FrameFeatures f;
    f.t = ts;
    for (const auto& l : live) {
      const Vec3 p_c = T_c_w * l.p_w;
      FeatureObservation o;
      o.id = l.id;
      o.xy = p_c.head<2>() / p_c.z() + Vec2(N(rng), N(rng)) * (pixel_noise / cam.fx());
      cam.project(p_c, &o.uv);
      f.features.push_back(o);
    }
    const backend::FrameResult r = est.addFrame(f);
    run.resets += r.reset;
    if (!r.valid) continue;
    gt.push_back({ts, s.T_w_b});
    out.push_back({ts, r.state.T_w_b});
    speeds.emplace_back(r.state.v_w.norm(), s.v_w.norm());
  }
  run.eval = results::evaluate(gt, out);
  // Speed ratio over 2 s windows (60 frames), skipping the first window.
  for (std::size_t a = 60; a + 60 <= speeds.size(); a += 60) {
    double se = 0, sg = 0;
    for (std::size_t i = a; i < a + 60; ++i) se += speeds[i].first, sg += speeds[i].second;
    if (sg > 60 * 0.3) run.max_speed_ratio_error = std::max(run.max_speed_ratio_error, std::abs(se / sg - 1.0));
  }
  return run;
}

}  // namespace

// lab_loop's walk (static start, 1.6 m/s, head bob), 20 s, the scenario's noisy IMU, 0.1 px
// tracks. The suite's rendered runs of the same walk lose 0.1-0.3 % of the path, mostly to their
// tracks; the estimator alone must do an order of magnitude better, with the speed within 1 %.
TEST(EstimatorIdealTracks, LabLoopWalkKeepsItsScale) {
  const IdealRun r = runIdeal("lab_loop", 20.0, 0.1);
  EXPECT_EQ(r.resets, 0);
  ASSERT_GT(r.eval.associated_poses, 500u);
  EXPECT_GT(r.eval.path_length_m, 25.0);
  std::printf("lab_loop ideal tracks: ATE %.4f m (%.4f %% of %.1f m), worst speed error %.2f %%\n", r.eval.ate_trans_m.rmse,
              r.eval.ate_percent_of_length, r.eval.path_length_m, 100 * r.max_speed_ratio_error);
  EXPECT_LT(r.eval.ate_percent_of_length, 0.05);
  EXPECT_LT(r.max_speed_ratio_error, 0.01);
}

// lab_loop_moving_start: the walk already under way at the first frame, so the dynamic
// initialization (SfM + visual-inertial alignment) must find the scale.
TEST(EstimatorIdealTracks, MovingStartFindsTheScale) {
  const IdealRun r = runIdeal("lab_loop_moving_start", 20.0, 0.1);
  EXPECT_EQ(r.resets, 0);
  ASSERT_GT(r.eval.associated_poses, 400u);
  std::printf("lab_loop_moving_start ideal tracks: ATE %.4f m (%.4f %% of %.1f m), worst speed error %.2f %%\n",
              r.eval.ate_trans_m.rmse, r.eval.ate_percent_of_length, r.eval.path_length_m, 100 * r.max_speed_ratio_error);
  EXPECT_LT(r.eval.ate_percent_of_length, 0.1);
  EXPECT_LT(r.max_speed_ratio_error, 0.01);
}
