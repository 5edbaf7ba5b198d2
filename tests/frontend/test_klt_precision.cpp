// KLT precision: larger patterns on the SIMD path, the template's predicted localization std
// against the measured scatter, the gyro-angle prior, and the frontend's detection gate.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <map>
#include <numeric>

#include "synthetic_images.h"
#include "tptio/frontend/image_pyramid.h"
#include "tptio/frontend/klt_tracker.h"
#include "tptio/frontend/radiometric_frontend.h"
#include "tptio/frontend/shi_tomasi.h"

namespace tptio {
namespace {

std::vector<Eigen::Vector2f> corners(const cv::Mat& img, int n, int border) {
  ShiTomasiDetector det;
  DetectorOptions opts;
  opts.max_keypoints = n;
  opts.border = border;
  std::vector<Eigen::Vector2f> out;
  for (const auto& kp : det.detect(img, cv::Mat(), opts)) out.emplace_back(kp.x, kp.y);
  return out;
}

double median(std::vector<double> v) {
  if (v.empty()) return 1e9;
  std::nth_element(v.begin(), v.begin() + v.size() / 2, v.end());
  return v[v.size() / 2];
}

TEST(PatchPattern, LargeSquares) {
  EXPECT_EQ(makePatchPattern(PatchPatternType::Square13, 1.f).size(), 169u);
  EXPECT_EQ(makePatchPattern(PatchPatternType::Square15, 1.f).size(), 225u);
  EXPECT_EQ(parsePatchPattern("square15"), PatchPatternType::Square15);
  EXPECT_EQ(toString(PatchPatternType::Square13), "square13");
  EXPECT_THROW(parsePatchPattern("square17"), std::invalid_argument);
  KltConfig c;
  c.pattern = PatchPatternType::Square15;
  c.pattern_spacing = 1.5f;
  const PatchTracker t(c);
  EXPECT_EQ(t.numPoints(), 225);
  EXPECT_NEAR(t.patternRadius(), 7 * 1.5f * std::sqrt(2.f), 1e-4f);
}

TEST(Tracker, Square15SimdAgreesWithTheScalarReference) {
  // 225 samples: the SIMD kernels run 29 blocks of 8 with 7 padding lanes in the last one.
  if (!kltSimdAvailable()) GTEST_SKIP() << "no AVX2/FMA on this CPU";
  const cv::Mat tex = test::makeTexture(640, 512, 31);
  const cv::Matx23d A = test::rotationAbout(320, 256, 2.0 * M_PI / 180.0, -3.1, 2.4);
  const cv::Mat img0 = test::to16(tex, 10.0, 1), img1 = test::to16(test::warp(tex, A) * 0.9 + 200.0, 10.0, 2);
  for (const auto model : {PhotometricModel::Affine, PhotometricModel::MeanNormalized}) {
    KltConfig cs;
    cs.pattern = PatchPatternType::Square15;
    cs.photometric = model;
    cs.angle_prior_weight = 5.f;
    cs.simd = false;
    KltConfig cv = cs;
    cv.simd = true;
    ImagePyramid p0, p1;
    p0.build(img0, cs.levels);
    p1.build(img1, cs.levels);
    const auto kps = corners(img0, 120, 12);
    PatchTracker ts(cs), tv(cv);
    ASSERT_TRUE(tv.usesSimd());
    PatchTemplates tpl_s, tpl_v;
    tpl_s.reset(static_cast<int>(kps.size()), p0.levels(), ts.numPoints());
    tpl_v.reset(static_cast<int>(kps.size()), p0.levels(), tv.numPoints());
    ASSERT_EQ(tpl_v.paddedPoints(), 232);
    int same = 0, compared = 0;
    for (std::size_t i = 0; i < kps.size(); ++i) {
      const int slot = static_cast<int>(i);
      const bool ok_s = ts.makeTemplate(p0, kps[i], tpl_s, slot), ok_v = tv.makeTemplate(p0, kps[i], tpl_v, slot);
      ASSERT_EQ(ok_s, ok_v);
      if (!ok_s) continue;
      for (int k = 0; k < tpl_v.paddedPoints(); ++k) {
        ASSERT_NEAR(tpl_s.values(slot, 0)[k], tpl_v.values(slot, 0)[k], 1e-4f) << k;
        ASSERT_NEAR(tpl_s.jacobian(slot, 0)[k], tpl_v.jacobian(slot, 0)[k], 1e-4f) << k;
      }
      for (int k = ts.numPoints(); k < tpl_v.paddedPoints(); ++k) ASSERT_EQ(tpl_v.values(slot, 0)[k], 0.f);
      EXPECT_NEAR(tpl_s.positionStdPerNoise(slot, 0), tpl_v.positionStdPerNoise(slot, 0),
                  1e-3f * tpl_s.positionStdPerNoise(slot, 0));
      const Eigen::Vector2f guess = kps[i] + Eigen::Vector2f(-3.f, 2.f);
      const float angle = static_cast<float>(2.0 * M_PI / 180.0);
      const auto rs = ts.track(p1, tpl_s, slot, guess, angle, 3, true), rv = tv.track(p1, tpl_v, slot, guess, angle, 3, true);
      ++compared;
      same += rs.status == rv.status && (rs.uv - rv.uv).norm() < 1e-3f && std::abs(rs.zncc - rv.zncc) < 1e-4f;
    }
    ASSERT_GT(compared, 80);
    EXPECT_GE(same, compared - 2) << toString(model);
  }
}

/// Median over a dozen corners of (measured scatter of the estimate) / (sigma x the template's
/// positionStdPerNoise): a noise-free template, a target shifted by (sx, sy) with white noise of
/// sigma counts, 40 noise draws; levels 0 smoothed (ImagePyramid::smoothBase) when `smooth`.
double scatterOverPredictedStd(const KltConfig& cfg, double sx, double sy, bool smooth) {
  const double sigma = 6.0;
  const cv::Mat tex = test::makeTexture(320, 256, 41, 60.0, 1.5);  // low contrast: std 60 counts
  const cv::Mat img0 = test::to16(tex);
  const cv::Mat warped = test::warp(tex, cv::Matx23d(1, 0, sx, 0, 1, sy));
  ImagePyramid p0;
  p0.build(img0, cfg.levels, smooth);
  const auto kps = corners(img0, 12, 30);
  EXPECT_GE(kps.size(), 10u);
  PatchTracker tracker(cfg);
  PatchTemplates tpl;
  tpl.reset(static_cast<int>(kps.size()), p0.levels(), tracker.numPoints());
  for (std::size_t i = 0; i < kps.size(); ++i) EXPECT_TRUE(tracker.makeTemplate(p0, kps[i], tpl, static_cast<int>(i)));
  const int draws = 40;
  std::vector<std::vector<double>> dx(kps.size()), dy(kps.size());
  for (int d = 0; d < draws; ++d) {
    ImagePyramid p1;
    p1.build(test::to16(warped, sigma, 100 + d), cfg.levels, smooth);
    for (std::size_t i = 0; i < kps.size(); ++i) {
      const Eigen::Vector2f truth(kps[i].x() + static_cast<float>(sx), kps[i].y() + static_cast<float>(sy));
      const auto r = tracker.track(p1, tpl, static_cast<int>(i), truth + Eigen::Vector2f(0.4f, 0.3f), 0.f, 0);
      if (r.status != TrackStatus::Ok) continue;
      dx[i].push_back(r.uv.x() - truth.x());
      dy[i].push_back(r.uv.y() - truth.y());
    }
  }
  std::vector<double> ratios;
  for (std::size_t i = 0; i < kps.size(); ++i) {
    if (dx[i].size() < draws / 2) continue;
    auto var = [](const std::vector<double>& v) {
      const double m = std::accumulate(v.begin(), v.end(), 0.0) / v.size();
      double s = 0;
      for (double x : v) s += (x - m) * (x - m);
      return s / (v.size() - 1);
    };
    // The predicted std is along the weakest direction; the larger of the two axis variances is
    // at most that and (for a roughly isotropic corner) close to it.
    const double measured = std::sqrt(std::max(var(dx[i]), var(dy[i])));
    ratios.push_back(measured / (sigma * tpl.positionStdPerNoise(static_cast<int>(i), 0)));
  }
  EXPECT_GE(ratios.size(), 8u);
  const double med = median(ratios);
  std::printf("measured / predicted std%s: median %.2f over %zu patches\n", smooth ? " (smoothed)" : "", med,
              ratios.size());
  return med;
}

TEST(Tracker, PredictedPositionStdMatchesTheScatterUnderNoise) {
  // The scatter of the estimate is what the template's Gauss-Newton Hessian predicts. Spacing 1
  // and a whole-pixel shift put the samples on pixels: bilinear interpolation between pixels
  // would average the noise down (to 0.5-0.7 of the prediction at fractional positions).
  KltConfig cfg;
  cfg.warp = WarpModel::Translation;
  cfg.pattern_spacing = 1.0f;
  const double med = scatterOverPredictedStd(cfg, 3, -2, false);
  EXPECT_GT(med, 0.75) << "predicted std above the scatter";
  EXPECT_LT(med, 1.25) << "predicted std below the scatter";
}

TEST(Tracker, GyroAnglePriorIsMoreAccurateOnLowContrastBlurredNoise) {
  // Weak, blurred 16-bit texture with noise in both frames, a 1.5 deg in-plane rotation plus a
  // shift, and the true angle as the guess (what the gyro provides): estimating the angle freely
  // from the small noisy patch costs translation accuracy; holding it with the prior does not.
  const cv::Mat tex = test::makeTexture(640, 512, 51, 50.0, 2.5);
  const double angle = 1.5 * M_PI / 180.0;
  const cv::Matx23d A = test::rotationAbout(320, 256, angle, 1.35, -0.65);
  const double noise = 8.0;
  const cv::Mat img0 = test::to16(tex, noise, 1), img1 = test::to16(test::warp(tex, A), noise, 2);
  KltConfig free_cfg;
  free_cfg.warp = WarpModel::SE2;
  free_cfg.angle_prior_weight = 0.f;
  KltConfig prior_cfg = free_cfg;
  prior_cfg.angle_prior_weight = 10.f;
  KltConfig held_cfg = free_cfg;  // the default: translation, the angle held at the guess
  held_cfg.warp = WarpModel::Translation;
  ImagePyramid p0, p1;
  p0.build(img0, free_cfg.levels);
  p1.build(img1, free_cfg.levels);
  const auto kps = corners(img0, 150, 40);
  std::vector<double> err_free, err_prior, err_held;
  for (const auto* cfg : {&free_cfg, &prior_cfg, &held_cfg}) {
    PatchTracker tracker(*cfg);
    PatchTemplates tpl;
    tpl.reset(static_cast<int>(kps.size()), p0.levels(), tracker.numPoints());
    for (std::size_t i = 0; i < kps.size(); ++i) {
      const int slot = static_cast<int>(i);
      if (!tracker.makeTemplate(p0, kps[i], tpl, slot)) continue;
      const Eigen::Vector2f truth(static_cast<float>(A(0, 0) * kps[i].x() + A(0, 1) * kps[i].y() + A(0, 2)),
                                  static_cast<float>(A(1, 0) * kps[i].x() + A(1, 1) * kps[i].y() + A(1, 2)));
      const auto r = tracker.track(p1, tpl, slot, kps[i] + Eigen::Vector2f(1.f, -1.f), static_cast<float>(angle), 3, true);
      if (r.status != TrackStatus::Ok) continue;
      (cfg == &free_cfg ? err_free : cfg == &prior_cfg ? err_prior : err_held).push_back((r.uv - truth).norm());
    }
  }
  ASSERT_GE(err_free.size(), 100u);
  ASSERT_GE(err_prior.size(), 100u);
  ASSERT_GE(err_held.size(), 100u);
  // Measured: 0.085 vs 0.094 px median (with noise 5 / 12 / 16 counts: 0.058/0.064, 0.13/0.14, 0.20/0.21).
  EXPECT_LT(median(err_prior), 0.95 * median(err_free)) << median(err_prior) << " vs " << median(err_free);
  EXPECT_LT(median(err_held), 0.95 * median(err_free)) << median(err_held) << " vs " << median(err_free);
  std::printf("median error: free angle %.4f, angle prior %.4f, angle held %.4f px\n", median(err_free), median(err_prior), median(err_held));
}

}  // namespace
}  // namespace tptio

namespace tptio {
namespace {

struct GateOutcome {
  int strong_side = 0, weak_side = 0;  ///< features detected on the strong square / elsewhere
  std::vector<double> strong_err, weak_err;  ///< errors of the continued tracks (px)
};

/// Two frames of a view with a weak texture near the noise and a 120x120 px square of strong
/// texture, shifted by a known amount; the radiometric frontend with the detection gate at
/// `gate_px` (0: off) detects in the first and tracks into the second.
GateOutcome runGate(float gate_px, int min_features = 0, bool with_square = true, int fill_max_strong = 0) {
  const int w = 640, h = 512;
  cv::Mat view = test::makeTexture(w, h, 62, 20.0, 2.0);
  const cv::Mat strong = test::makeTexture(w, h, 61, 400.0, 2.0);
  const cv::Rect strong_part(60, 60, 120, 120);
  if (with_square) strong(strong_part).copyTo(view(strong_part));
  const cv::Matx23d A(1, 0, 2.3, 0, 1, -1.4);
  const cv::Mat f0 = test::to16(view, 6.0, 1), f1 = test::to16(test::warp(view, A), 6.0, 2);
  const CameraModel cam(w, h, 400, 400, w / 2.0 - 0.5, h / 2.0 - 0.5, Distortion::None, {});
  FrontendConfig cfg;
  cfg.geometric_check = GeometricCheck::None;  // a pure image shift: no epipolar geometry to test
  cfg.max_detection_std_px = gate_px;
  cfg.detection_gate_min_features = min_features;
  cfg.detection_gate_fill_max_strong = fill_max_strong;
  cfg.shi_tomasi.quality_level = 0.001;  // the relative floor would drop the weak corners before the gate sees them
  cfg.starvation_min_features = 0;  // the gate alone (the starvation rule's ungated corners have their own test)
  auto fe = makeFrontend("radiometric", cam, SE3{}, cfg);
  const FrameFeatures a = fe->process(0, f0, {});
  const FrameFeatures b = fe->process(33'333'333, f1, {});
  GateOutcome o;
  const cv::Rect near_square(50, 50, 140, 140);
  auto strongSide = [&](const Vec2& uv) {
    return near_square.contains(cv::Point(static_cast<int>(uv.x()), static_cast<int>(uv.y())));
  };
  std::map<std::int64_t, Vec2> start;
  for (const auto& f : a.features) {
    start[f.id] = f.uv;
    (strongSide(f.uv) ? o.strong_side : o.weak_side) += 1;
  }
  for (const auto& f : b.features) {
    auto it = start.find(f.id);
    if (it == start.end()) continue;
    const double e = (f.uv - (it->second + Vec2(2.3, -1.4))).norm();
    (strongSide(it->second) ? o.strong_err : o.weak_err).push_back(e);
  }
  return o;
}

TEST(Frontend, DetectionGateRefusesPatchesTheNoiseDoesNotLetTheTrackerLocalize) {
  // Weak texture: std 20 counts under 6 counts of noise; the tracker localizes its patches
  // several times worse than those of the strong square, and the gate (0.03 px) keeps only the latter.
  const GateOutcome off = runGate(0.f), on = runGate(0.03f);
  ASSERT_GE(off.weak_side, 30);  // without the gate the detector fills its budget with weak corners
  ASSERT_GE(off.weak_err.size(), 20u);
  ASSERT_GE(off.strong_err.size(), 50u);
  EXPECT_GT(median(off.weak_err), 2.0 * median(off.strong_err))
      << median(off.weak_err) << " vs " << median(off.strong_err);
  std::printf("weak %d (median %.3f px), strong %d (median %.3f px); gate on: weak %d, strong %d\n", off.weak_side, median(off.weak_err), off.strong_side, median(off.strong_err), on.weak_side, on.strong_side);
  EXPECT_EQ(on.weak_side, 0);
  EXPECT_GE(on.strong_side, off.strong_side - 2);
  EXPECT_LT(median(on.strong_err), 0.1);
}

// A scene without a single well-localized corner must not leave the frontend empty: below
// detection_gate_min_features the refused detections fill up to it; above it they stay out.
TEST(Frontend, DetectionGateFloorFillsAnEmptySceneOnly) {
  const GateOutcome weak_only = runGate(0.03f, 0, false), floored = runGate(0.03f, 40, false);
  EXPECT_EQ(weak_only.weak_side + weak_only.strong_side, 0) << "the gate alone refuses every weak corner";
  EXPECT_EQ(floored.weak_side + floored.strong_side, 40);
  // With the strong square the gate keeps more than 40: the floor adds no weak corner.
  const GateOutcome on = runGate(0.03f), on_floored = runGate(0.03f, 40);
  ASSERT_GT(on.strong_side, 40);
  EXPECT_EQ(on_floored.weak_side, 0);
  EXPECT_EQ(on_floored.strong_side, on.strong_side);
}

// detection_gate_fill_max_strong: a frame that holds that many well-localized corners gets no
// refused ones however far it is below the floor; one with fewer still does.
TEST(Frontend, DetectionGateFloorStaysOutWhereStrongCornersAreEnough) {
  const GateOutcome on = runGate(0.03f);
  ASSERT_GT(on.strong_side, 20);
  const int floor = on.strong_side + 40;  // the floor alone would add 40 weak corners
  const GateOutcome filled = runGate(0.03f, floor);
  EXPECT_EQ(filled.weak_side + filled.strong_side, floor);
  EXPECT_GE(filled.weak_side, 30);
  const GateOutcome limited = runGate(0.03f, floor, true, 20);
  EXPECT_EQ(limited.weak_side, 0);
  EXPECT_EQ(limited.strong_side, on.strong_side);
  // A limit above the strong corners' count: the floor fills as before.
  const GateOutcome above = runGate(0.03f, floor, true, on.strong_side + 1);
  EXPECT_EQ(above.weak_side, filled.weak_side);
  // The weak scene alone: no strong corner, so the limit does not hold the floor back.
  EXPECT_EQ(runGate(0.03f, 40, false, 20).weak_side + runGate(0.03f, 40, false, 20).strong_side, 40);
}

}  // namespace
}  // namespace tptio

namespace tptio {
namespace {

struct WeakSceneOutcome {
  int detected = 0, alive = 0;  ///< first frame's features; those still tracked in the last frame
  double median_err = 1e9;      ///< their error in the last frame (px)
};

/// A view of weak texture only (std 20 counts under 6 counts of noise, no corner the gate lets
/// through) moving 1.5 px right and 0.8 px up per frame for 12 frames, new noise in every frame.
WeakSceneOutcome runWeakScene(float coarse_finish_std_px, double contrast = 20.0, double noise = 6.0,
                              bool presmooth_weak = true) {
  const int w = 640, h = 512, frames = 12;
  const cv::Mat view = test::makeTexture(w, h, 62, contrast, 2.0);
  const Vec2 step(1.5, -0.8);
  const CameraModel cam(w, h, 400, 400, w / 2.0 - 0.5, h / 2.0 - 0.5, Distortion::None, {});
  FrontendConfig cfg;
  cfg.geometric_check = GeometricCheck::None;  // a pure image shift
  cfg.shi_tomasi.quality_level = 0.001;
  cfg.klt.coarse_finish_std_px = coarse_finish_std_px;
  cfg.klt_presmooth_weak_texture = presmooth_weak;
  // The level-1 finish and the smoothing on their own: an anchor template (on by default) also
  // holds a weak patch on its point, and would hide what these tests compare. The frames have no
  // fixed pattern, so the correction's young estimate (mostly the first frames' scene) only takes
  // texture away here; the figures below are with the 7 px box of session 21 (with the default 17
  // px box, raw -> smoothed: 1.07 -> 1.01, 0.76 -> 0.74, 0.63 -> 0.61 px, the smoothing's gain smaller).
  cfg.anchor_templates = false;
  cfg.fpn_correction.highpass_radius = 3;
  auto fe = makeFrontend("radiometric", cam, SE3{}, cfg);
  std::map<std::int64_t, Vec2> start;
  WeakSceneOutcome o;
  std::vector<double> errs;
  for (int k = 0; k < frames; ++k) {
    const cv::Matx23d A(1, 0, step.x() * k, 0, 1, step.y() * k);
    const FrameFeatures f = fe->process(k * 33'333'333LL, test::to16(test::warp(view, A), noise, 10 + k), {});
    if (k == 0) {
      for (const auto& x : f.features) start[x.id] = x.uv;
      o.detected = static_cast<int>(f.features.size());
    } else if (k == frames - 1) {
      for (const auto& x : f.features) {
        auto it = start.find(x.id);
        if (it != start.end()) errs.push_back((x.uv - (it->second + k * step)).norm());
      }
    }
  }
  o.alive = static_cast<int>(errs.size());
  if (!errs.empty()) o.median_err = median(errs);
  return o;
}

// On texture at the noise level the full-resolution patches lock onto noise: they drift and
// die. Finished at level 1 (the default for patches the noise does not let localize to 0.05 px,
// in a scene without well-localized corners) they stay on the scene and live on.
// Measured (alive of 60 after 11 frames, median error): texture std 12 counts, noise 6: level 0
// 56 (0.63 px), level 1 57 (0.20 px); std 8: 31 (1.25 px), 53 (0.37 px).
TEST(Frontend, WeakTexturePatchesFinishedAtLevelOneStayOnTheScene) {
  const float coarse_std = KltConfig{}.coarse_finish_std_px;
  ASSERT_GT(coarse_std, 0.f) << "on by default";
  const WeakSceneOutcome full12 = runWeakScene(0.f, 12.0), coarse12 = runWeakScene(coarse_std, 12.0);
  const WeakSceneOutcome full8 = runWeakScene(0.f, 8.0), coarse8 = runWeakScene(coarse_std, 8.0);
  std::printf("alive of %d after 11 frames (median error): std 12: level 0 %d (%.3f px), level 1 %d (%.3f px); "
              "std 8: %d (%.3f px), %d (%.3f px)\n", coarse12.detected, full12.alive, full12.median_err, coarse12.alive,
              coarse12.median_err, full8.alive, full8.median_err, coarse8.alive, coarse8.median_err);
  ASSERT_GE(coarse12.detected, 40);
  EXPECT_GE(coarse12.alive, full12.alive);
  EXPECT_LT(coarse12.median_err, 0.5 * full12.median_err);
  EXPECT_LT(coarse12.median_err, 0.3);
  EXPECT_GE(coarse8.alive, 1.5 * full8.alive);
  EXPECT_LT(coarse8.median_err, 0.5 * full8.median_err);
  EXPECT_LT(coarse8.median_err, 0.5);
}

// The frames after one of weak texture only are smoothed (klt_presmooth_weak_texture): with
// texture at or under the noise level the binomial's noise reduction keeps more tracks on the
// scene. Measured (alive of 60 after 11 frames, median error, raw -> smoothed): texture std 4:
// 53 -> 54 (1.02 -> 0.87 px), 5: 54 -> 56 (0.73 -> 0.66), 6: 53 -> 56 (0.62 -> 0.57), 8: 53 -> 56
// (0.37 -> 0.36).
TEST(Frontend, WeakTextureFramesAreSmoothed) {
  ASSERT_TRUE(FrontendConfig{}.klt_presmooth_weak_texture) << "on by default";
  const float coarse_std = KltConfig{}.coarse_finish_std_px;
  for (double contrast : {4.0, 5.0, 6.0}) {
    const WeakSceneOutcome raw = runWeakScene(coarse_std, contrast, 6.0, false);
    const WeakSceneOutcome smoothed = runWeakScene(coarse_std, contrast, 6.0, true);
    std::printf("texture std %.0f, noise 6: alive of %d after 11 frames (median error) raw %d (%.3f px), smoothed %d (%.3f px)\n",
                contrast, raw.detected, raw.alive, raw.median_err, smoothed.alive, smoothed.median_err);
    EXPECT_GE(smoothed.alive, raw.alive) << contrast;
    EXPECT_LT(smoothed.median_err, 0.95 * raw.median_err) << contrast;
  }
}

TEST(Tracker, OnlyPatchesTheNoiseDoesNotLetLocalizeFinishAtLevelOne) {
  const cv::Mat weak = test::to16(test::makeTexture(320, 256, 5, 20.0, 2.0), 0.0);
  const cv::Mat strong = test::to16(test::makeTexture(320, 256, 5, 400.0, 2.0), 0.0);
  KltConfig cfg;
  PatchTracker tracker(cfg);
  for (const cv::Mat* img : {&weak, &strong}) {
    ImagePyramid p;
    p.build(*img, cfg.levels);
    PatchTemplates tpl;
    tpl.reset(1, p.levels(), tracker.numPoints());
    ASSERT_TRUE(tracker.makeTemplate(p, {160.f, 128.f}, tpl, 0));
    EXPECT_EQ(tpl.finestLevel(0), 0);
    const double std_px = 6.0 * tpl.positionStdPerNoise(0, 0);  // under 6 counts of noise
    EXPECT_EQ(tracker.chooseFinestLevel(p, {160.f, 128.f}, tpl, 0, 6.0), std_px > cfg.coarse_finish_std_px) << std_px;
    EXPECT_EQ(tpl.finestLevel(0), std_px > cfg.coarse_finish_std_px ? 1 : 0);
    EXPECT_FALSE(tracker.chooseFinestLevel(p, {160.f, 128.f}, tpl, 0, 0.0));  // noise unknown: level 0
    if (img == &weak) {
      EXPECT_GT(std_px, cfg.coarse_finish_std_px);
    } else {
      EXPECT_LT(std_px, cfg.coarse_finish_std_px);
    }
  }
}

}  // namespace

TEST(ImagePyramid, SmoothBaseIsTheBinomial) {
  // An impulse spreads to the 3x3 binomial (1 2 1)^T (1 2 1) / 16; a plane stays as it is (the
  // kernel is symmetric and sums to 1), the border replicated.
  cv::Mat img = cv::Mat::zeros(9, 11, CV_32F);
  img.at<float>(4, 5) = 16.f;
  ImagePyramid p;
  p.setBase(img);
  p.smoothBase();
  const float expect[3][3] = {{1, 2, 1}, {2, 4, 2}, {1, 2, 1}};
  for (int dy = -1; dy <= 1; ++dy)
    for (int dx = -1; dx <= 1; ++dx) EXPECT_FLOAT_EQ(p.level(0).at<float>(4 + dy, 5 + dx), expect[dy + 1][dx + 1]);
  EXPECT_FLOAT_EQ(cv::sum(p.level(0))[0], 16.f);
  cv::Mat plane(9, 11, CV_32F);
  for (int y = 0; y < plane.rows; ++y)
    for (int x = 0; x < plane.cols; ++x) plane.at<float>(y, x) = 1000.f + 3.f * x - 2.f * y;
  p.setBase(plane);
  p.smoothBase();
  for (int y = 1; y + 1 < plane.rows; ++y)
    for (int x = 1; x + 1 < plane.cols; ++x) EXPECT_NEAR(p.level(0).at<float>(y, x), plane.at<float>(y, x), 1e-3f);
  // build(..., smooth) = setBase + smoothBase + buildFromBase.
  ImagePyramid a, b;
  a.build(plane, 3, true);
  b.setBase(plane);
  b.smoothBase();
  b.buildFromBase(3);
  ASSERT_EQ(a.levels(), b.levels());
  for (int l = 0; l < a.levels(); ++l) EXPECT_EQ(cv::norm(a.level(l), b.level(l), cv::NORM_INF), 0.0) << l;
}

TEST(Tracker, PresmoothingHalvesTheErrorOnAliasedTexture) {
  // A texture evaluated exactly at pixel positions shifted by fractions of a pixel, no noise (16-bit
  // rounding only), with content up to 0.8 cycles / px: what lies above the Nyquist frequency
  // (0.5) aliases, and aliased content does not move with the scene, so no sub-pixel alignment of
  // the raw pixels is exact. A sensor sees such content (a fine scene texture on the pixel grid;
  // the simulator's renders show it: noise-free demo, median step error 0.069 -> 0.042 px). The
  // binomial on level 0 takes out most of the band where the aliased content sits.
  cv::RNG rng(44);
  struct Wave { double fx, fy, phase, amp; };
  std::vector<Wave> waves;
  for (int k = 0; k < 80; ++k) {
    const double f = rng.uniform(0.03, 0.8), dir = rng.uniform(0.0, CV_PI);
    waves.push_back({f * std::cos(dir), f * std::sin(dir), rng.uniform(0.0, 2 * CV_PI), 60.0 / (1.0 + 10.0 * f)});
  }
  auto render = [&](double sx, double sy) {  // the texture moved by (sx, sy) px
    cv::Mat img(256, 320, CV_32F);
    for (int y = 0; y < img.rows; ++y)
      for (int x = 0; x < img.cols; ++x) {
        double v = 8000.0;
        for (const Wave& w : waves) v += w.amp * std::cos(2 * CV_PI * (w.fx * (x - sx) + w.fy * (y - sy)) + w.phase);
        img.at<float>(y, x) = static_cast<float>(v);
      }
    return test::to16(img);
  };
  const cv::Mat img0 = render(0, 0);
  const auto kps = corners(img0, 40, 30);
  ASSERT_GE(kps.size(), 30u);
  KltConfig cfg;  // the defaults: translation, affine photometric, 11x11 at spacing 1.5
  PatchTracker tracker(cfg);
  const std::vector<Eigen::Vector2d> shifts = {{0.37, -0.21}, {-0.55, 0.48}, {1.26, 0.71}};
  std::vector<cv::Mat> moved;
  for (const auto& sh : shifts) moved.push_back(render(sh.x(), sh.y()));
  auto median_error = [&](bool smooth) {
    ImagePyramid p0;
    p0.build(img0, cfg.levels, smooth);
    PatchTemplates tpl;
    tpl.reset(static_cast<int>(kps.size()), p0.levels(), tracker.numPoints());
    for (std::size_t i = 0; i < kps.size(); ++i) EXPECT_TRUE(tracker.makeTemplate(p0, kps[i], tpl, static_cast<int>(i)));
    std::vector<double> errs;
    for (std::size_t j = 0; j < shifts.size(); ++j) {
      ImagePyramid p1;
      p1.build(moved[j], cfg.levels, smooth);
      for (std::size_t i = 0; i < kps.size(); ++i) {
        const Eigen::Vector2f truth = kps[i] + shifts[j].cast<float>();
        const auto r = tracker.track(p1, tpl, static_cast<int>(i), truth + Eigen::Vector2f(0.3f, -0.2f), 0.f, 0);
        if (r.status == TrackStatus::Ok) errs.push_back((r.uv - truth).norm());
      }
    }
    EXPECT_GE(errs.size(), 3 * kps.size() - 6);
    return median(errs);
  };
  const double raw = median_error(false), smoothed = median_error(true);
  std::printf("median error on an aliased texture: %.4f px raw, %.4f px smoothed\n", raw, smoothed);
  EXPECT_LT(smoothed, 0.6 * raw);
}

TEST(Tracker, PredictedPositionStdBoundsTheScatterOnASmoothedImage) {
  // The defaults (spacing 1.5), smoothed levels 0 and the frame's raw noise sigma (what the
  // frontend's detection gate uses): the smoothing averages the noise down, so the prediction
  // is an upper bound, of the right order, and the gate lets no weaker corner through than
  // without the smoothing.
  const double med = scatterOverPredictedStd(KltConfig(), 3.3, -2.6, true);
  EXPECT_GT(med, 0.3);
  EXPECT_LT(med, 1.0);
}

}  // namespace tptio
