// Dynamic (moving-start) initialization on weakly excited motion: walking down a hall at a
// steady pace, where only the head bob's accelerations make the scale observable.
#include <gtest/gtest.h>

#include "synthetic.h"
#include "tptio/backend/estimator.h"

using namespace tptio;
using namespace tptio::backend;
using namespace tptio::testing;

namespace {

struct InitRun {
  bool initialized = false;
  double init_t = -1.0;
  double speed_ratio_at_init = 0.0;  ///< |v| estimated / true at the first valid frame
  double speed_ratio_end = 0.0;      ///< same at the last frame
  int resets = 0;
};

// A hall walk: 1.6 m/s forward, a 1.5 cm head bob at 1.8 Hz, small sway and turns.
AnalyticTrajectory hallWalk() {
  AnalyticTrajectory tr;
  tr.cruise = Vec3(1.6, 0.0, 0.0);
  tr.speed = 0.05;
  tr.rot = 0.15;
  tr.bob = 0.015;
  return tr;
}

InitRun runInit(const AnalyticTrajectory& tr, double duration, double pixel_noise, EstimatorConfig cfg) {
  SyntheticCamera cam;
  SyntheticScene scene(2500, 5);
  ImuNoise noise;
  cfg.imu_noise = noise;
  Estimator est(cfg, cam.model(), cam.T_c_i);
  std::mt19937 rng(3);
  const auto imu = makeImu(tr, 0.0, duration + 0.1, 200.0, &noise, &rng, Vec3(0.02, -0.03, 0.03),
                           Vec3(0.002, -0.001, 0.0015));
  InitRun res;
  size_t next_imu = 0;
  for (int k = 0; k * (1.0 / 30.0) < duration; ++k) {
    const double t = 0.05 + k / 30.0;
    const Timestamp ts = fromSeconds(t);
    while (next_imu < imu.size() && imu[next_imu].t <= ts + fromSeconds(0.006)) est.addImu(imu[next_imu++]);
    const FrameResult r = est.addFrame(scene.frame(ts, SE3(tr.q(t), tr.pos(t)), cam, pixel_noise));
    if (r.reset) ++res.resets;
    if (!r.valid) continue;
    const double ratio = r.state.v_w.norm() / tr.vel(t).norm();
    if (!res.initialized) {
      res.initialized = true;
      res.init_t = t;
      res.speed_ratio_at_init = ratio;
    }
    res.speed_ratio_end = ratio;
  }
  return res;
}

}  // namespace

// A steady walk (1.6 m/s, 1.5 cm bob) leaves the scale to tiny accelerations: the linear
// alignment's relative std is ~1 and its scale far off (ungated, this walk initializes at 0.7 s
// with a wrong speed). With the gate the estimator refuses such windows and waits for one whose
// alignment determines the scale better.
// (The linear alignment on the SfM positions alone over the 11-frame window, as before
// init_window_size, init_bearing_alignment and the refinement.)
TEST(DynamicInit, UnderExcitedWindowIsRefusedAndALaterOneAccepted) {
  EstimatorConfig linear_only;
  linear_only.init_refine_iterations = 0;
  linear_only.init_window_size = 10;
  linear_only.init_bearing_alignment = false;
  const InitRun ungated = runInit(hallWalk(), 3.0, 1.0, linear_only);
  ASSERT_TRUE(ungated.initialized);
  EXPECT_LT(ungated.init_t, 1.0);
  EXPECT_GT(std::abs(ungated.speed_ratio_at_init - 1.0), 0.1);  // what the gate is for
  EstimatorConfig cfg = linear_only;
  cfg.init_max_scale_rel_std = 0.3;
  const InitRun gated = runInit(hallWalk(), 3.0, 1.0, cfg);
  ASSERT_TRUE(gated.initialized);  // a later window passes the gate
  EXPECT_GT(gated.init_t, ungated.init_t + 1.0);
  EXPECT_EQ(gated.resets, 0);
}

// The visual-inertial BA refinement of the init window (init_refine_iterations, on by default) on
// a walk with real accelerations: the speed at initialization is closer to the truth than the
// alignment's (0.93 vs 0.75 of the true speed). On the steady walk above neither holds the scale
// from the 0.6-s first window (pixel noise 0.5 / 1 px: alignment 0.09 / 0.36, refined 0.40 / 1.51);
// with the gate (first window at 2.5-2.9 s) the refined one is 0.95 / 1.03, the alignment 0.40.
TEST(DynamicInit, RefinementImprovesTheScaleOfAnExcitedWalk) {
  AnalyticTrajectory excited;
  excited.bob = 0.03;
  EstimatorConfig linear_only;
  linear_only.init_refine_iterations = 0;
  const InitRun plain = runInit(excited, 2.0, 0.5, linear_only);
  const InitRun refined = runInit(excited, 2.0, 0.5, EstimatorConfig{});  // refinement on by default
  ASSERT_TRUE(plain.initialized);
  ASSERT_TRUE(refined.initialized);
  std::printf("speed ratio at init: alignment %.3f, refined %.3f\n", plain.speed_ratio_at_init, refined.speed_ratio_at_init);
  EXPECT_LT(std::abs(refined.speed_ratio_at_init - 1.0), std::abs(plain.speed_ratio_at_init - 1.0));
}

// The steady walk of the gate test (1.6 m/s, 1.5 cm bob, 1 px noise) with the defaults: the
// 31-frame window, the bearing alignment and the refinement start the estimator near the true
// speed at about 1 s. Before them (11 frames, SfM-position alignment) it started at 0.36x
// (refined: 1.51x); the 31 frames with the SfM-position alignment as the refinement's start: 0.33x.
TEST(DynamicInit, SteadyWalkStartsNearTheTrueSpeed) {
  const InitRun run = runInit(hallWalk(), 3.0, 1.0, EstimatorConfig{});
  ASSERT_TRUE(run.initialized);
  std::printf("steady walk: initialized at %.2f s, speed ratio at init %.3f, at the end %.3f\n", run.init_t,
              run.speed_ratio_at_init, run.speed_ratio_end);
  EXPECT_LT(run.init_t, 1.5);
  EXPECT_NEAR(run.speed_ratio_at_init, 1.0, 0.1);
  EXPECT_NEAR(run.speed_ratio_end, 1.0, 0.05);
  EXPECT_EQ(run.resets, 0);
}
