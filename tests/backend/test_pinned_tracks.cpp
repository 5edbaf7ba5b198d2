// The estimator on a low-texture walk (what low_contrast_hall showed): a static start, then
// walking straight down a hall; the real tracks are short (a low-contrast tracker loses them
// after ~8 frames) and a few tracks are pinned to the sensor (fixed-pattern-noise corners that
// "track" with zero flow for the whole run). Before the fixes, the window filled with frames of
// the standing camera, the pinned tracks' zero parallax held off keyframes for seconds, and the
// loose static gyro-bias prior let them pull the bias: the tilt and the velocity drifted; the
// pinned tracks themselves, triangulated at a finite depth, held the translation back.
#include <gtest/gtest.h>

#include <cstdio>

#include "synthetic.h"
#include "tptio/backend/estimator.h"

using namespace tptio;
using namespace tptio::backend;
using namespace tptio::testing;

namespace {

struct HallRun {
  int frames = 0, valid = 0, resets = 0, keyframes = 0;
  double rms = 0.0, max_err = 0.0, path = 0.0, final_speed_err = 0.0;
  double bg_err = 0.0;  ///< final gyro bias error, rad/s
};

constexpr int kTrackLife = 8;      // frames a real track lives
constexpr int kPinned = 15;        // tracks fixed on the sensor
constexpr double kDuration = 9.0;  // s: 2 s static, then walking

AnalyticTrajectory hallWalk() {
  AnalyticTrajectory tr;
  tr.p0 = Vec3(-6.0, 0.0, 1.0);
  tr.cruise = Vec3(1.3, 0.0, 0.0);  // steady walk along +x (the camera looks along body +x)
  tr.speed = 0.15;                  // little sideways sway
  tr.rot = 0.15;                    // little turning
  tr.bob = 0.02;
  tr.static_until = 2.0;
  return tr;
}

HallRun runHall(const EstimatorConfig& base) {
  const AnalyticTrajectory tr = hallWalk();
  SyntheticCamera cam;
  SyntheticScene scene(1500, 7);
  EstimatorConfig cfg = base;
  ImuNoise noise;
  cfg.imu_noise = noise;
  Estimator est(cfg, cam.model(), cam.T_c_i);
  std::mt19937 rng(5);
  const Vec3 bg(0.002, -0.001, 0.0015);
  std::vector<Vec3> bgs;
  const double rate = 200.0;
  const auto imu = makeImu(tr, 0.0, kDuration + 0.1, rate, &noise, &rng, Vec3(0.02, -0.03, 0.01), bg, nullptr, &bgs);
  // Fixed-pattern-noise corners: the same pixels in every frame.
  std::uniform_real_distribution<double> U(-0.8, 0.8);
  std::normal_distribution<double> N(0.0, 0.1 / cam.focal);
  std::vector<Vec2> pinned;
  for (int i = 0; i < kPinned; ++i)
    pinned.emplace_back(U(rng) * 0.5 * cam.width / cam.focal, U(rng) * 0.5 * cam.height / cam.focal);
  HallRun res;
  size_t next_imu = 0;
  bool aligned = false;
  SE3 T_align;
  double sq = 0.0;
  Vec3 last_p = tr.pos(0.0);
  for (int k = 0; k * (1.0 / 30.0) < kDuration; ++k) {
    const double t = 0.05 + k / 30.0;
    const Timestamp ts = fromSeconds(t);
    while (next_imu < imu.size() && imu[next_imu].t <= ts + fromSeconds(0.006)) est.addImu(imu[next_imu++]);
    FrameFeatures f = scene.frame(ts, SE3(tr.q(t), tr.pos(t)), cam, 0.5);
    // Short real tracks: a point gets a new id every kTrackLife frames (staggered by point).
    for (auto& o : f.features) o.id = o.id * 1000 + (k + o.id) / kTrackLife;
    for (int i = 0; i < kPinned; ++i) {
      FeatureObservation o;
      o.id = 100000000 + i;
      o.xy = pinned[i] + Vec2(N(rng), N(rng));
      o.uv = Vec2(cam.focal * o.xy.x() + 0.5 * cam.width, cam.focal * o.xy.y() + 0.5 * cam.height);
      f.features.push_back(o);
    }
    const FrameResult r = est.addFrame(f);
    ++res.frames;
    res.keyframes += r.keyframe;
    res.path += (tr.pos(t) - last_p).norm();
    last_p = tr.pos(t);
    if (r.reset) ++res.resets;
    if (!r.valid) continue;
    const SE3 T_gt(tr.q(t), tr.pos(t));
    if (!aligned) {
      T_align = alignYawTranslation(T_gt, r.state.T_w_b);
      aligned = true;
    }
    const double e = (T_align * r.state.T_w_b.t - T_gt.t).norm();
    sq += e * e;
    res.max_err = std::max(res.max_err, e);
    ++res.valid;
    res.final_speed_err = std::abs(r.state.v_w.norm() - tr.vel(t).norm());
    const size_t i = std::min(bgs.size() - 1, static_cast<size_t>(std::llround(t * rate)));
    res.bg_err = (r.state.bias_gyro - bgs[i]).norm();
  }
  res.rms = res.valid ? std::sqrt(sq / res.valid) : 1e9;
  return res;
}

EstimatorConfig before() {
  EstimatorConfig c;
  c.keyframe_min_covisible_ratio = 0.0;
  c.drop_non_keyframes_while_filling = false;
  c.static_gyro_bias_from_window = false;
  c.pinned_max_motion_px = 0.0;
  return c;
}

}  // namespace

TEST(EstimatorPinnedTracks, LowTextureWalkWithPinnedTracksStaysOnTheImu) {
  const HallRun r = runHall(EstimatorConfig{});
  const HallRun o = runHall(before());
  std::printf("low-texture walk, %.1f m: rms %.3f m (max %.3f), keyframes %d of %d, speed err %.3f m/s, bg err %.2e; "
              "before the fixes: rms %.3f m (max %.3f), keyframes %d, speed err %.3f, bg err %.2e\n",
              r.path, r.rms, r.max_err, r.keyframes, r.frames, r.final_speed_err, r.bg_err, o.rms, o.max_err,
              o.keyframes, o.final_speed_err, o.bg_err);
  EXPECT_EQ(r.resets, 0);
  EXPECT_GT(r.valid, r.frames * 3 / 4);
  EXPECT_LT(r.rms, 0.02 * r.path);
  EXPECT_LT(r.final_speed_err, 0.1);
  EXPECT_LT(r.bg_err, 1e-3);
  EXPECT_GT(o.rms, 2.0 * r.rms) << "the sequence no longer exercises the fixes";
}

// Without the estimator's pinned-track test the pinned tracks, triangulated far away while the
// rotation is still small, hold the velocity back.
TEST(EstimatorPinnedTracks, PinnedTracksAreRejected) {
  EstimatorConfig keep_pinned;
  keep_pinned.pinned_max_motion_px = 0.0;
  const HallRun r = runHall(EstimatorConfig{}), p = runHall(keep_pinned);
  std::printf("pinned tracks rejected: rms %.3f m, speed err %.3f; kept: rms %.3f m, speed err %.3f\n", r.rms,
              r.final_speed_err, p.rms, p.final_speed_err);
  EXPECT_LT(r.rms, 0.5 * p.rms);
}

// Each mechanism alone, on the same sequence: the keyframe rule keeps keyframes coming while the
// pinned tracks show no parallax.
TEST(EstimatorPinnedTracks, CovisibilityRuleKeepsKeyframesComing) {
  EstimatorConfig covisibility, parallax_only;
  covisibility.keyframe_min_covisible_ratio = 0.5;
  parallax_only.keyframe_min_covisible_ratio = 0.0;
  const HallRun r = runHall(covisibility), p = runHall(parallax_only);
  std::printf("keyframes: %d with the covisibility rule, %d by parallax only (of %d frames)\n", r.keyframes,
              p.keyframes, r.frames);
  EXPECT_GT(r.keyframes, p.keyframes);
}
