// Scene-based fixed-pattern correction (fpn_correction.h): the update against a direct
// computation, rounding and saturation of the correction, learning a sensor-fixed pattern under a
// moving scene, the gate keeping scene edges out, and, in the frontend, the flow shrink that the
// pattern causes on weak texture undone.
#include <gtest/gtest.h>

#include <cmath>
#include <map>
#include <opencv2/imgproc.hpp>

#include "rotating_rig.h"
#include "synthetic_images.h"
#include "tptio/core/simd.h"
#include "tptio/frontend/fpn_correction.h"
#include "tptio/frontend/frontend.h"
#include "tptio/frontend/gyro_prior.h"

namespace tptio {
namespace {

double rms(const cv::Mat& m) {
  const cv::Scalar s = cv::mean(m.mul(m));
  return std::sqrt(s[0]);
}

cv::Mat highPass(const cv::Mat& f, int radius) {
  cv::Mat mean;
  cv::blur(f, mean, cv::Size(2 * radius + 1, 2 * radius + 1), cv::Point(-1, -1), cv::BORDER_REFLECT);
  return f - mean;
}

/// Column stripes (std `col`) + per-pixel offsets (std `pix`), counts.
cv::Mat fixedPattern(int w, int h, double col, double pix, unsigned seed) {
  cv::RNG rng(seed);
  cv::Mat c(1, w, CV_32F), p(h, w, CV_32F);
  rng.fill(c, cv::RNG::NORMAL, 0.0, col);
  rng.fill(p, cv::RNG::NORMAL, 0.0, pix);
  return p + cv::repeat(c, h, 1);
}

// The first update (rate 1 from a zero estimate) is the image minus its box mean where that is
// within the gate, else 0: checks the vectorized path and its scalar tail (width 645 = 80 x 8 + 5).
TEST(FpnCorrection, FirstUpdateIsTheGatedHighPass) {
  const cv::Mat f = test::makeTexture(645, 37, 3, 6.0, 0.7);
  const cv::Mat img = test::to16(f, 2.0, 5);
  FpnCorrectionConfig cfg;
  cfg.gate_sigmas = 3.0;
  FpnCorrector fpn(cfg);
  fpn.update(img, 2.0);
  ASSERT_EQ(fpn.updates(), 1);
  cv::Mat img_f;
  img.convertTo(img_f, CV_32F);
  const cv::Mat hp = highPass(img_f, cfg.highpass_radius);
  int gated = 0;
  for (int y = 0; y < img.rows; ++y)
    for (int x = 0; x < img.cols; ++x) {
      const float d = hp.at<float>(y, x);
      // On the gate itself (integer counts: the high-pass is a multiple of 1/49) either answer
      // is right: the box mean's last bit decides.
      if (std::abs(std::abs(d) - 6.0f) < 1e-3f) continue;
      const float want = std::abs(d) <= 6.0f ? d : 0.0f;
      gated += want == 0.0f && d != 0.0f;
      ASSERT_NEAR(fpn.estimate().at<float>(y, x), want, 1e-3) << "at " << x << "," << y;
    }
  EXPECT_GT(gated, 0) << "the test image must exercise the gate";
}

// correct() subtracts confidence x estimate, rounds to nearest and saturates to 0..65535.
TEST(FpnCorrection, CorrectionRoundsAndSaturates) {
  cv::Mat pattern_img(16, 35, CV_16UC1);
  cv::randu(pattern_img, 1000, 1400);
  FpnCorrectionConfig cfg;
  cfg.gate_sigmas = 0;  // no gate: the estimate is the high-pass itself
  cfg.confidence_frames = 1;  // one update: weight 1/2
  FpnCorrector fpn(cfg);
  cv::Mat out;
  fpn.correct(pattern_img, out);
  EXPECT_EQ(cv::norm(out, pattern_img, cv::NORM_INF), 0) << "no estimate yet: a copy";
  fpn.update(pattern_img, 1.0);
  ASSERT_DOUBLE_EQ(fpn.confidence(), 0.5);
  cv::Mat img(16, 35, CV_16UC1);
  cv::randu(img, 0, 65536);
  img.at<std::uint16_t>(0, 0) = 0;
  img.at<std::uint16_t>(0, 1) = 65535;
  fpn.correct(img, out);
  ASSERT_EQ(out.type(), CV_16UC1);
  int low = 0, high = 0;
  for (int y = 0; y < img.rows; ++y)
    for (int x = 0; x < img.cols; ++x) {
      const double want = img.at<std::uint16_t>(y, x) - 0.5 * fpn.estimate().at<float>(y, x);
      const double clamped = std::min(65535.0, std::max(0.0, want));
      // Rounded to the nearest count, up to float32's spacing near 2^16 (0.0078).
      ASSERT_LE(std::abs(out.at<std::uint16_t>(y, x) - clamped), 0.5 + 1e-2) << "at " << x << "," << y;
      low += want < 0;
      high += want > 65535;
    }
  EXPECT_GT(low + high, 0) << "the test must exercise the saturation";
  // In row bands on a pool (16 rows over 2 and 3 threads): the same output.
  for (int threads : {2, 3}) {
    WorkerPool pool(threads);
    cv::Mat banded;
    fpn.correct(img, banded, &pool);
    EXPECT_EQ(cv::norm(banded, out, cv::NORM_INF), 0) << threads << " threads";
  }
}

TEST(FpnCorrection, FusedUpdateEqualsTheBoxFilterThenUpdate) {
  if (!cpuHasAvx2Fma()) GTEST_SKIP() << "no AVX2/FMA on this CPU: both are the reference path";
  // The 16-bit update with its box mean made in the same pass (AVX2) against cv::boxFilter + the
  // update, over frames of odd sizes (scalar tails,
  // reflected borders) and radii 1-8: without the gate the same estimate up to float rounding
  // after 4 updates; with it (one update: the estimate is the gated high-pass) they differ only
  // where the innovation sits on the gate, where the means' last bit decides.
  for (const cv::Size size : {cv::Size(645, 37), cv::Size(9, 7), cv::Size(640, 512)})
    for (int radius : {1, 3, 4, 8}) {
      FpnCorrectionConfig fused, plain;
      fused.highpass_radius = plain.highpass_radius = radius;
      fused.gate_sigmas = plain.gate_sigmas = 0;
      plain.fused_update = false;
      FpnCorrector a(fused), b(plain);
      for (unsigned k = 0; k < 4; ++k) {
        const cv::Mat img = test::to16(test::makeTexture(size.width, size.height, 11 + k, 6.0, 0.7), 2.0, 20 + k);
        a.update(img, 2.0);
        b.update(img, 2.0);
      }
      EXPECT_GT(cv::norm(a.estimate(), cv::NORM_INF), 1.0);
      EXPECT_LT(cv::norm(a.estimate(), b.estimate(), cv::NORM_INF), 1e-3) << size << " radius " << radius;

      fused.gate_sigmas = plain.gate_sigmas = 3.0;  // gate 6 counts
      FpnCorrector g(fused), h(plain);
      const cv::Mat img = test::to16(test::makeTexture(size.width, size.height, 5, 6.0, 0.7), 2.0, 9);
      g.update(img, 2.0);
      h.update(img, 2.0);
      cv::Mat img_f;
      img.convertTo(img_f, CV_32F);
      const cv::Mat hp = highPass(img_f, radius);
      int gated = 0;
      for (int y = 0; y < img.rows; ++y)
        for (int x = 0; x < img.cols; ++x) {
          const float d = hp.at<float>(y, x);
          gated += std::abs(d) > 6.1f;
          if (std::abs(g.estimate().at<float>(y, x) - h.estimate().at<float>(y, x)) > 1e-3f) {
            ASSERT_NEAR(std::abs(d), 6.0f, 1e-3f) << size << " radius " << radius << " at " << x << "," << y;
          }
        }
      if (size.area() > 1000) {
        EXPECT_GT(gated, 0) << "the gate must bite";
      }
    }
}

TEST(FpnCorrection, FloatCorrectionIsTheUnroundedOne) {
  // correctToFloat: image - w * estimate in float counts, the 16-bit correction before its
  // rounding (and without its clipping); 35 columns exercise the scalar tail; a copy as float
  // without an estimate; the same in row bands.
  cv::Mat img(16, 35, CV_16UC1), out16, outf;
  cv::randu(img, 1000, 1400);
  FpnCorrectionConfig cfg;
  cfg.gate_sigmas = 0;
  cfg.confidence_frames = 1;
  FpnCorrector fpn(cfg);
  fpn.correctToFloat(img, outf);
  ASSERT_EQ(outf.type(), CV_32FC1);
  cv::Mat imgf;
  img.convertTo(imgf, CV_32F);
  EXPECT_EQ(cv::norm(outf, imgf, cv::NORM_INF), 0) << "no estimate yet: the image as float";
  fpn.update(img, 1.0);
  cv::Mat next(16, 35, CV_16UC1);
  cv::randu(next, 1000, 1400);
  fpn.correct(next, out16);
  fpn.correctToFloat(next, outf);
  for (int y = 0; y < next.rows; ++y)
    for (int x = 0; x < next.cols; ++x) {
      const float want = static_cast<float>(next.at<std::uint16_t>(y, x)) - 0.5f * fpn.estimate().at<float>(y, x);
      ASSERT_EQ(outf.at<float>(y, x), want) << x << "," << y;
      ASSERT_LE(std::abs(out16.at<std::uint16_t>(y, x) - want), 0.5f + 1e-3f) << x << "," << y;
    }
  WorkerPool pool(3);
  cv::Mat banded;
  fpn.correctToFloat(next, banded, &pool);
  EXPECT_EQ(cv::norm(banded, outf, cv::NORM_INF), 0);
}

// updateThenCorrectToFloat in one pass (AVX2) against update() then correctToFloat(): the same
// estimate and the same float frame, bit for bit, with the gate on, at odd widths (scalar
// tails); without a previous frame only the correction; on a pool of 2 threads the two calls.
TEST(FpnCorrection, UpdateThenCorrectInOnePassEqualsTheTwoCalls) {
  for (const cv::Size size : {cv::Size(645, 37), cv::Size(9, 7), cv::Size(640, 512)}) {
    FpnCorrector a, b;
    cv::Mat prev = test::to16(test::makeTexture(size.width, size.height, 3, 6.0, 0.7), 2.0, 4);
    a.update(prev, 2.0);
    b.update(prev, 2.0);
    for (unsigned k = 0; k < 4; ++k) {
      const cv::Mat img = test::to16(test::makeTexture(size.width, size.height, 11 + k, 6.0, 0.7), 2.0, 20 + k);
      cv::Mat out_a, out_b;
      const bool with_update = k != 2;
      a.updateThenCorrectToFloat(with_update ? &prev : nullptr, 2.0 + k, img, out_a);
      if (with_update) b.update(prev, 2.0 + k);
      b.correctToFloat(img, out_b);
      SCOPED_TRACE(::testing::Message() << size << " frame " << k);
      ASSERT_EQ(a.updates(), b.updates());
      EXPECT_EQ(cv::norm(a.estimate(), b.estimate(), cv::NORM_INF), 0.0);
      ASSERT_EQ(out_a.type(), CV_32FC1);
      EXPECT_EQ(cv::norm(out_a, out_b, cv::NORM_INF), 0.0);
      EXPECT_GT(cv::norm(out_a, cv::NORM_INF), 100.0);
      prev = img;
    }
    WorkerPool pool(2);
    const cv::Mat img = test::to16(test::makeTexture(size.width, size.height, 30, 6.0, 0.7), 2.0, 31);
    cv::Mat out_a, out_b;
    a.updateThenCorrectToFloat(&prev, 3.0, img, out_a, &pool);
    b.update(prev, 3.0);
    b.correctToFloat(img, out_b);
    EXPECT_EQ(cv::norm(a.estimate(), b.estimate(), cv::NORM_INF), 0.0);
    EXPECT_EQ(cv::norm(out_a, out_b, cv::NORM_INF), 0.0);
  }
}

// A weak scene (std 3 counts) moving over the sensor, a fixed pattern of the same strength and
// noise of 2 counts: the estimate converges to the pattern's high-pass, and the corrected frames
// carry a fraction of it.
TEST(FpnCorrection, LearnsASensorFixedPatternUnderAMovingScene) {
  const int w = 200, h = 160;
  const cv::Mat world = test::makeTexture(3 * w, 3 * h, 11, 3.0, 0.8);
  const cv::Mat pattern = fixedPattern(w, h, 1.6, 1.2, 12);
  FpnCorrector fpn;  // defaults
  cv::RNG rng(13);
  cv::Mat scene, img, out;
  for (int k = 0; k < 200; ++k) {
    const int ox = rng.uniform(0, 2 * w), oy = rng.uniform(0, 2 * h);
    scene = world(cv::Rect(ox, oy, w, h)).clone();
    img = test::to16(scene + pattern, 2.0, 100 + k);
    fpn.update(img, 2.0);
  }
  fpn.correct(img, out);
  const cv::Mat hp_pattern = highPass(pattern, 3);
  const double before = rms(hp_pattern);
  const double left = rms(fpn.estimate() - hp_pattern);
  EXPECT_LT(left, 0.3 * before) << "pattern high-pass " << before << " counts, estimate off by " << left;
  // The last frame, corrected and not, against the same frame without the pattern (same noise).
  cv::Mat without, out_f, img_f;
  test::to16(scene, 2.0, 100 + 199).convertTo(without, CV_32F);
  out.convertTo(out_f, CV_32F);
  img.convertTo(img_f, CV_32F);
  const double err_raw = rms(highPass(img_f, 3) - highPass(without, 3));
  const double err_corr = rms(highPass(out_f, 3) - highPass(without, 3));
  EXPECT_GT(err_raw, 1.5);
  // What remains: the estimate's error (~0.25), 5 % of the pattern (confidence 200 / 210) and
  // the rounding of both 16-bit frames (~0.4).
  EXPECT_LT(err_corr, 0.4 * err_raw);
}

// Scene structure far above the noise does not enter the estimate through the gate; without the
// gate it would.
TEST(FpnCorrection, StrongSceneEdgesDoNotBurnIn) {
  const int w = 160, h = 128;
  const cv::Mat world = test::makeTexture(3 * w, 3 * h, 21, 300.0, 1.0);
  std::map<bool, double> residue;
  for (const bool gated : {true, false}) {
    FpnCorrectionConfig cfg;
    cfg.gate_sigmas = gated ? 3.0 : 0.0;
    FpnCorrector fpn(cfg);
    cv::RNG rng(22);
    for (int k = 0; k < 60; ++k) {
      const int ox = rng.uniform(0, 2 * w), oy = rng.uniform(0, 2 * h);
      fpn.update(test::to16(world(cv::Rect(ox, oy, w, h)), 2.0, 200 + k), 2.0);
    }
    residue[gated] = rms(fpn.estimate());
  }
  EXPECT_LT(residue[true], 1.0) << "no pattern in these frames: the estimate should stay near 0";
  EXPECT_GT(residue[false], 3.0 * residue[true]);
}

// 8-bit images (a visible camera, or a thermal camera's AGC output) take the scalar path: the same
// update, the correction rounded and saturated to 0..255.
TEST(FpnCorrection, EightBitImagesAreCorrectedInTheirRange) {
  cv::Mat img(12, 21, CV_8UC1);
  cv::randu(img, 0, 256);
  FpnCorrectionConfig cfg;
  cfg.gate_sigmas = 0;
  cfg.confidence_frames = 0;  // weight 1 after the first update
  FpnCorrector fpn(cfg);
  fpn.update(img, 1.0);
  cv::Mat img_f, out;
  img.convertTo(img_f, CV_32F);
  const cv::Mat hp = highPass(img_f, cfg.highpass_radius);
  EXPECT_LT(cv::norm(fpn.estimate(), hp, cv::NORM_INF), 1e-3);
  // Another frame with the extremes: that estimate pushes some pixels past 0 and 255.
  cv::Mat other(img.size(), CV_8UC1);
  cv::randu(other, 0, 256);
  for (int x = 0; x < other.cols; x += 2) other.at<std::uint8_t>(0, x) = x % 4 ? 255 : 0;
  fpn.correct(other, out);
  ASSERT_EQ(out.type(), CV_8UC1);
  int low = 0, high = 0;
  for (int y = 0; y < img.rows; ++y)
    for (int x = 0; x < img.cols; ++x) {
      const double want = other.at<std::uint8_t>(y, x) - hp.at<float>(y, x);
      low += want < 0;
      high += want > 255;
      EXPECT_LE(std::abs(out.at<std::uint8_t>(y, x) - std::min(255.0, std::max(0.0, want))), 0.5 + 1e-3)
          << "at " << x << "," << y;
    }
  EXPECT_GT(low, 0) << "the test must exercise the saturation at 0";
  EXPECT_GT(high, 0) << "... and at 255";
}

TEST(FpnCorrection, ResetAndSizeChangeRestart) {
  FpnCorrector fpn;
  cv::Mat a(20, 30, CV_16UC1, cv::Scalar(5000)), b(21, 30, CV_16UC1, cv::Scalar(5000));
  fpn.update(a, 2.0);
  fpn.update(a, 2.0);
  EXPECT_EQ(fpn.updates(), 2);
  fpn.update(b, 2.0);
  EXPECT_EQ(fpn.updates(), 1);
  EXPECT_EQ(fpn.estimate().rows, 21);
  cv::Mat out;
  fpn.correct(a, out);  // another size than the estimate: a copy
  EXPECT_EQ(cv::norm(out, a, cv::NORM_INF), 0);
  fpn.reset();
  EXPECT_EQ(fpn.updates(), 0);
  EXPECT_EQ(fpn.confidence(), 0.0);
  cv::Mat bad(20, 30, CV_32FC1, cv::Scalar(1));
  fpn.update(bad, 2.0);  // not a camera image type: ignored
  EXPECT_EQ(fpn.updates(), 0);
}

// In the frontend: a camera turning in front of a weak texture (std 4 counts) through a sensor
// with a fixed pattern of about the same strength. The pattern holds the patches back (tracked
// flow shorter than the truth); with the correction, or with the anchor templates, the flow is
// nearly the truth's.
TEST(FpnCorrection, FrontendTracksWeakTextureWithoutTheFlowShrink) {
  constexpr int W = 320, H = 256;
  constexpr Timestamp kDt = 33'333'333;
  const test::RotatingRig rig(31, W, H, 300.0, 4.0, 1.2);
  const CameraModel& cam = rig.camera();
  const cv::Mat pattern = fixedPattern(W, H, 2.0, 1.5, 32);
  const auto render = [&](const Mat3& R_ref_c, int k) { return test::to16(rig.view(R_ref_c) + pattern, 1.0, 300 + k); };
  // (correction, anchor templates): each on its own, and both (the default).
  std::map<std::pair<bool, bool>, double> ratio;
  for (const auto& [correct, anchors] : {std::pair{false, false}, {true, false}, {false, true}, {true, true}}) {
    FrontendConfig cfg;
    cfg.fpn_correction.enabled = correct;
    cfg.anchor_templates = anchors;
    auto fe = makeFrontend("radiometric", cam, SE3(), cfg);
    Mat3 R = Mat3::Identity();
    FrameFeatures prev = fe->process(0, render(R, 0), {});
    double along = 0, truth_sq = 0;
    for (int k = 1; k <= 90; ++k) {
      // A slow wander (~2 px per frame) that keeps changing direction.
      const Vec3 w(0.006 * std::sin(0.21 * k), 0.006 * std::cos(0.13 * k), 0.002);
      const Mat3 Rn = R * so3::exp(w);
      const FrameFeatures f = fe->process(k * kDt, render(Rn, k), test::RotatingRig::gyro(R, Rn, (k - 1) * kDt, k * kDt));
      if (k > 60) {  // after the estimate has converged
        std::map<std::int64_t, Vec2> p;
        for (const auto& o : prev.features) p[o.id] = o.uv;
        for (const auto& o : f.features) {
          auto it = p.find(o.id);
          if (it == p.end()) continue;
          const auto t = predictWithRotation(cam, Rn.transpose() * R, it->second);
          if (!t) continue;
          const Vec2 step = *t - it->second;
          if ((*t - o.uv).norm() > 1.0) continue;  // outliers are another matter
          along += (o.uv - it->second).dot(step);
          truth_sq += step.squaredNorm();
        }
      }
      prev = f;
      R = Rn;
    }
    ASSERT_GT(truth_sq, 0.0);
    ratio[{correct, anchors}] = along / truth_sq;
  }
  const double none = ratio[{false, false}], corrected = ratio[{true, false}], anchored = ratio[{false, true}],
               both = ratio[{true, true}];
  EXPECT_LT(none, 0.9) << "the pattern should hold the patches back (else the test shows nothing)";
  EXPECT_GT(corrected, 0.95);
  EXPECT_GT(corrected, none + 0.05);
  // The anchor is not pulled by the pattern at the patch's current sensor position either.
  EXPECT_GT(anchored, none + 0.05);
  EXPECT_GT(both, 0.95);
}

}  // namespace
}  // namespace tptio
