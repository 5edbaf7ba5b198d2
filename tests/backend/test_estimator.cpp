#include <gtest/gtest.h>

#include <cstdio>
#include <map>

#include "synthetic.h"
#include "tptio/backend/estimator.h"

using namespace tptio;
using namespace tptio::backend;
using namespace tptio::testing;

namespace {

struct RunResult {
  int frames = 0, valid = 0, resets = 0, keyframes = 0;
  double mean_features = 0.0;
  double first_valid_t = -1.0;
  double rms = 0.0, max_err = 0.0, path = 0.0;
  Vec3 final_bg = Vec3::Zero();
  double max_ba_error = 0.0;  // largest |estimated - true accelerometer bias|, m/s^2
  int bias_jumps = 0;         // frames that were given an accelerometer bias jump
  double final_ba_error = 0.0;  // |estimated - true accelerometer bias| at the end, m/s^2
};

struct RunOptions {
  double duration = 12.0;
  double pixel_noise = 0.5;
  bool imu_noise = true;
  double freeze_from = -1.0, freeze_to = -1.0;  // frames in [from, to) are frozen
  Vec3 bg = Vec3(0.004, -0.003, 0.002);
  Vec3 ba = Vec3(0.03, -0.02, 0.04);
  int scene_points = 1500;
  double ba_step_at = -1.0;  // from this time on the accelerometer reads ba_step more (s; < 0: never)
  Vec3 ba_step = Vec3::Zero();
  // From this time on, every second point's observations lie: they expand about the image
  // centre by `slide_rate` per second since then (tracks that slide off their point in forward
  // motion, as corners on depth edges do; s < 0: never).
  double slide_from = -1.0;
  double slide_rate = 0.0;
  int slide_every = 2;
  // Every `age_slide_every`-th track slides off its point as it ages: its observations expand
  // about the image centre by `age_slide_rate` per second of the track's age (0: none).
  double age_slide_rate = 0.0;
  int age_slide_every = 3;
};

// Runs the estimator on the analytic trajectory and compares each valid state with the ground
// truth after aligning the first valid pose (translation + yaw: the unobservable gauge).
AnalyticTrajectory walk() {
  AnalyticTrajectory tr;
  tr.bob = 0.03;
  return tr;
}

RunResult run(const AnalyticTrajectory& tr, const RunOptions& opt, EstimatorConfig cfg = {}) {
  SyntheticCamera cam;
  SyntheticScene scene(opt.scene_points, 11);
  ImuNoise noise;
  cfg.imu_noise = noise;
  Estimator est(cfg, cam.model(), cam.T_c_i);
  std::mt19937 rng(99);
  const double rate = 200.0;
  auto imu = makeImu(tr, 0.0, opt.duration + 0.1, rate, opt.imu_noise ? &noise : nullptr,
                     opt.imu_noise ? &rng : nullptr, opt.ba, opt.bg);
  if (opt.ba_step_at >= 0.0)
    for (auto& s : imu)
      if (s.t >= fromSeconds(opt.ba_step_at)) s.accel += opt.ba_step;
  RunResult res;
  size_t next_imu = 0;
  bool aligned = false;
  SE3 T_align;
  double sq = 0.0;
  Vec3 last_p = tr.pos(0.0);
  std::map<std::int64_t, double> born;  // track id -> time of its first observation
  for (int k = 0; k * (1.0 / 30.0) < opt.duration; ++k) {
    const double t = 0.05 + k / 30.0;
    const Timestamp ts = fromSeconds(t);
    while (next_imu < imu.size() && imu[next_imu].t <= ts + fromSeconds(0.006)) est.addImu(imu[next_imu++]);
    FrameFeatures f = scene.frame(ts, SE3(tr.q(t), tr.pos(t)), cam, opt.pixel_noise);
    if (opt.slide_from >= 0.0 && t >= opt.slide_from)
      for (auto& o : f.features)
        if (o.id % opt.slide_every == 0) o.xy *= 1.0 + opt.slide_rate * (t - opt.slide_from);
    if (opt.age_slide_rate > 0.0)
      for (auto& o : f.features) {
        const double t0 = born.emplace(o.id, t).first->second;
        if (o.id % opt.age_slide_every == 0) o.xy *= 1.0 + opt.age_slide_rate * (t - t0);
      }
    if (t >= opt.freeze_from && t < opt.freeze_to) {
      f.frozen = true;
      f.features.clear();
    }
    res.mean_features += static_cast<double>(f.features.size());
    const FrameResult r = est.addFrame(f);
    ++res.frames;
    res.keyframes += r.keyframe;
    res.path += (tr.pos(t) - last_p).norm();
    last_p = tr.pos(t);
    if (r.reset) ++res.resets;
    res.bias_jumps += r.accel_bias_jump;
    if (!r.valid) continue;
    const SE3 T_gt(tr.q(t), tr.pos(t));
    if (!aligned) {
      T_align = alignYawTranslation(T_gt, r.state.T_w_b);
      aligned = true;
      res.first_valid_t = t;
    }
    const Vec3 p = T_align * r.state.T_w_b.t;
    const double e = (p - T_gt.t).norm();
    sq += e * e;
    res.max_err = std::max(res.max_err, e);
    ++res.valid;
    res.final_bg = r.state.bias_gyro;
    const Vec3 ba_true = opt.ba + (opt.ba_step_at >= 0.0 && t >= opt.ba_step_at ? opt.ba_step : Vec3::Zero());
    res.final_ba_error = (r.state.bias_accel - ba_true).norm();
    res.max_ba_error = std::max(res.max_ba_error, (r.state.bias_accel - opt.ba).norm());
  }
  res.rms = res.valid ? std::sqrt(sq / res.valid) : 1e9;
  res.mean_features /= std::max(1, res.frames);
  return res;
}

}  // namespace

TEST(Estimator, MovingStartInitializesAndTracks) {
  AnalyticTrajectory tr = walk();
  const RunResult r = run(tr, RunOptions{});
  EXPECT_EQ(r.resets, 0);
  EXPECT_GT(r.first_valid_t, 0.0);
  EXPECT_LT(r.first_valid_t, 3.0);
  EXPECT_GT(r.valid, r.frames * 3 / 4);
  // ~10 m path, 0.5 px noise at f = 230 px, tactical IMU: the window reaches a few % of the
  // path (see the report: accuracy here is limited by the weak tilt/bias direction).
  EXPECT_LT(r.rms, 0.35) << "path " << r.path;
  EXPECT_LT(r.max_err, 0.7);
  EXPECT_LT((r.final_bg - RunOptions{}.bg).norm(), 5e-3);
}

// A scene with fewer features than keyframe_min_tracks (a nearly isothermal hall): the old rule
// (fewer than 20 continued tracks: keyframe) made every frame a keyframe, so the window covered
// only 10 frames; with the ratio rule frames are keyframes by parallax and the window spans
// seconds.
TEST(Estimator, SparseSceneDoesNotMakeEveryFrameAKeyframe) {
  AnalyticTrajectory tr = walk();
  tr.static_until = 2.0;
  RunOptions opt;
  opt.scene_points = 110;
  EstimatorConfig old_rule;
  old_rule.keyframe_min_track_ratio = 1e9;
  const RunResult r = run(tr, opt), o = run(tr, opt, old_rule);
  ASSERT_LT(r.mean_features, 20.0);
  ASSERT_GT(r.mean_features, 8.0);
  EXPECT_GT(o.keyframes, 0.8 * o.frames) << "old rule";
  EXPECT_LT(r.keyframes, 0.5 * r.frames) << r.keyframes << " of " << r.frames << ", " << r.mean_features
                                         << " features per frame";
  EXPECT_EQ(r.resets, 0);
  EXPECT_GT(r.valid, r.frames * 3 / 4);
  EXPECT_LT(r.rms, 0.35) << "path " << r.path << ", old rule " << o.rms;
  std::printf("sparse scene: %.1f features per frame; keyframes %d (ratio rule) vs %d (old rule) of %d; rms %.3f vs %.3f m\n",
              r.mean_features, r.keyframes, o.keyframes, r.frames, r.rms, o.rms);
}

TEST(Estimator, StaticStartInitializesFromImu) {
  AnalyticTrajectory tr = walk();
  tr.static_until = 2.0;
  tr.ramp = 1.0;
  const RunResult r = run(tr, RunOptions{});
  EXPECT_EQ(r.resets, 0);
  EXPECT_GT(r.first_valid_t, 0.75);
  EXPECT_LT(r.first_valid_t, 2.0);  // before the motion starts: static initialization
  EXPECT_LT(r.rms, 0.35) << "path " << r.path;
}

// A static start reads the accelerometer bias along gravity from the rest reading (its
// magnitude minus g). Without it the bias waits for vision to find it, and a start with few
// features (mine_tunnel: 9-13 corners) never does: the vertical velocity drifts at the bias.
TEST(Estimator, StaticStartSetsTheAccelBiasAlongGravity) {
  AnalyticTrajectory tr = walk();
  tr.static_until = 3.0;
  const Vec3 ba(0.03, -0.02, 0.06);
  SyntheticCamera cam;
  SyntheticScene scene(1500, 11);
  ImuNoise noise;
  for (const bool on : {true, false}) {
    EstimatorConfig cfg;
    cfg.imu_noise = noise;
    cfg.static_init_accel_bias = on;
    Estimator est(cfg, cam.model(), cam.T_c_i);
    std::mt19937 rng(5);
    const auto imu = makeImu(tr, 0.0, 2.0, 200.0, &noise, &rng, ba, Vec3(0.004, -0.003, 0.002));
    size_t next_imu = 0;
    bool done = false;
    for (int k = 0; k < 55 && !done; ++k) {
      const double t = 0.05 + k / 30.0;
      const Timestamp ts = fromSeconds(t);
      while (next_imu < imu.size() && imu[next_imu].t <= ts + fromSeconds(0.006)) est.addImu(imu[next_imu++]);
      const FrameResult r = est.addFrame(scene.frame(ts, SE3(tr.q(t), tr.pos(t)), cam, 0.5));
      if (!r.valid) continue;
      done = true;
      const Vec3 up_b = tr.q(t).conjugate() * Vec3::UnitZ();
      const double along = r.state.bias_accel.dot(up_b);
      if (on)
        EXPECT_NEAR(along, ba.dot(up_b), 0.005) << "at initialization, t = " << t;
      else
        EXPECT_NEAR(along, 0.0, 0.005) << "the bias is left at zero";
    }
    EXPECT_TRUE(done) << "no static initialization";
  }
}

// Pans in place (the camera 5 cm off the rotation axis; floor, ceiling and walls 3-11 m away): few tracks get the
// 0.5 deg to triangulate, so without the low-parallax tracks the solve has almost no visual
// term and the position drifts on the IMU; with them (at an assumed depth) the tracks hold it.
TEST(Estimator, PureRotationIsHeldByLowParallaxTracks) {
  AnalyticTrajectory tr;
  tr.static_until = 1.5;
  tr.speed = 0.0;
  tr.rot = 8.0;
  tr.rot_axes = Vec3(0.15, 0.15, 1.0);  // pans: yaw up to ~1.4 rad/s, roll and pitch within 0.2 rad
  RunOptions opt;
  opt.duration = 8.0;
  EstimatorConfig off;
  off.low_parallax_min_rotation_deg = 0.0;
  const RunResult on = run(tr, opt), o = run(tr, opt, off);
  std::printf("pure rotation, 8 s: max position error %.3f m with the low-parallax tracks, %.3f m without\n",
              on.max_err, o.max_err);
  EXPECT_EQ(on.resets, 0);
  EXPECT_GT(on.valid, on.frames * 3 / 4);
  // Measured: 0.13 m with, 1.22 m without (ImuNoise defaults: EuRoC's ADIS16448; 0.5 px noise at f = 230 px).
  EXPECT_LT(on.max_err, 0.4 * o.max_err);
  EXPECT_LT(on.max_err, 0.25);
}

TEST(Estimator, VisualOutagePropagatesOnImuAndResumes) {
  AnalyticTrajectory tr = walk();
  RunOptions opt;
  opt.freeze_from = 6.0;
  opt.freeze_to = 6.5;  // a NUC freeze of 0.5 s
  const RunResult r = run(tr, opt);
  EXPECT_EQ(r.resets, 0);
  EXPECT_GT(r.valid, r.frames * 3 / 4);
  EXPECT_LT(r.rms, 0.35);
}

// A static start, then every second track slides off its point as the walk begins (they expand
// about the image centre by 20 % per second, as corners on depth edges do in forward motion;
// ThermalPoint's weak detections in corridor_smoke_light did that). The solve follows them into a
// wrong accelerometer bias (0.43 m/s^2 within a second, 0.77 by 5 s), well under the absolute limit
// (max_accel_bias, 1.5 m/s^2): only the rate check sees it.
TEST(Estimator, AccelBiasMovingFasterThanABiasCanIsAFailure) {
  AnalyticTrajectory tr = walk();
  tr.static_until = 2.0;
  RunOptions opt;
  opt.duration = 6.0;
  opt.slide_from = 2.0;
  opt.slide_rate = 0.2;
  EstimatorConfig off;
  off.max_accel_bias_change = 0.0;
  off.accel_bias_jump_test = false;  // the rate check alone (a freed bias follows the sliding tracks too)
  const RunResult dragged = run(tr, opt, off);
  EXPECT_EQ(dragged.resets, 0);
  EXPECT_GT(dragged.max_ba_error, 0.3) << "the sliding tracks no longer drag the bias: the test shows nothing";
  EstimatorConfig on = off;
  on.max_accel_bias_change = 0.25;
  const RunResult caught = run(tr, opt, on);
  EXPECT_GE(caught.resets, 1);
  // The same walk with honest tracks: no reset.
  opt.slide_from = -1.0;
  const RunResult honest = run(tr, opt, on);
  EXPECT_EQ(honest.resets, 0);
  EXPECT_LT(honest.max_ba_error, 0.1);
}

// Precise tracks (0.1 px), a third of which slide off their points as they age (1.5 % per second
// about the image centre, as corners on depth edges do in forward motion). pixel_sigma (1.5 px)
// is set for noisy scenes, so the loss at 1.5 px lets the sliders pull the solve; the adaptive
// scale sees the precise majority in the residuals' median and tightens the loss.
TEST(Estimator, AdaptiveLossScaleHoldsBackSlidingTracksAmongPreciseOnes) {
  const AnalyticTrajectory tr = walk();
  RunOptions opt;
  opt.pixel_noise = 0.1;
  opt.age_slide_rate = 0.015;
  EstimatorConfig fixed, adaptive;
  fixed.robust_scale_adaptive_min = 0.0;
  adaptive.robust_scale_adaptive_min = 0.5;
  const RunResult a = run(tr, opt, fixed), b = run(tr, opt, adaptive);
  EXPECT_EQ(a.resets, 0);
  EXPECT_EQ(b.resets, 0);
  EXPECT_LT(b.rms, 0.8 * a.rms) << "fixed " << a.rms << " m, adaptive " << b.rms << " m";
  // Honest noisy tracks (1 px, as pixel_sigma expects): the scale stays, the result too.
  opt.pixel_noise = 1.0;
  opt.age_slide_rate = 0.0;
  const RunResult c = run(tr, opt, fixed), d = run(tr, opt, adaptive);
  EXPECT_NEAR(d.rms, c.rms, 0.15 * c.rms + 0.005) << "fixed " << c.rms << " m, adaptive " << d.rms << " m";
}

// A jump of the true accelerometer bias (1.2 m/s^2 at 6 s; a shock or a temperature step): the
// random walk holds the estimate, the IMU factors still fit by moving the poses, and the vision
// fails the outlier test more and more until the velocity runs away. With the jump test the
// window's intervals are let free once enough observations fail, the bias is found again and
// the run stays as accurate as without the jump; without a jump the test never fires.
TEST(Estimator, AccelerometerBiasJumpIsFoundThroughTheVision) {
  AnalyticTrajectory tr = walk();
  tr.static_until = 2.0;
  RunOptions jump;
  jump.ba_step_at = 6.0;
  jump.ba_step = Vec3(1.2, 0.0, 0.0);
  EstimatorConfig off, on;
  off.accel_bias_jump_test = false;
  on.accel_bias_jump_test = true;
  // The loss at its fixed scale: with the adaptive one (the default since session 29) the jump is
  // found a frame earlier and the freed bias overshoots to 1.59 m/s^2, past max_accel_bias (1.5),
  // and the estimator resets; at the fixed scale it peaks at 1.49. A limitation of the opt-in
  // test, noted at accel_bias_jump_test.
  off.robust_scale_adaptive_min = on.robust_scale_adaptive_min = 0.0;
  const RunResult nominal = run(tr, RunOptions{}, on), lost = run(tr, jump, off), found = run(tr, jump, on);
  EXPECT_EQ(nominal.bias_jumps, 0);
  EXPECT_EQ(nominal.resets, 0);
  EXPECT_LT(nominal.rms, 0.1);
  EXPECT_GT(lost.rms, 1.0) << "the jump no longer misleads the estimator without the test: the test shows nothing";
  EXPECT_EQ(found.bias_jumps, 1);
  EXPECT_EQ(found.resets, 0);
  EXPECT_LT(found.rms, 2.0 * nominal.rms) << "nominal " << nominal.rms;
  EXPECT_LT(found.final_ba_error, 0.05);
}
