// Radiometric IC tracker: sub-pixel recovery of known shifts and rotations on synthetic 16-bit
// images, gain/offset invariance of the photometric models.
#include <gtest/gtest.h>
#include <opencv2/imgproc.hpp>

#include <algorithm>
#include <cmath>

#include "synthetic_images.h"
#include "tptio/frontend/image_pyramid.h"
#include "tptio/frontend/klt_tracker.h"
#include "tptio/frontend/shi_tomasi.h"

namespace tptio {
namespace {

struct Outcome {
  int tracked = 0, total = 0;
  double median_err = 1e9, max_err = 1e9, mean_angle = 0;
};

/// Tracks Shi-Tomasi corners of img0 into img1 (level-0 guess = the start point plus `guess_offset`);
/// truth: A * x.
Outcome trackAll(const cv::Mat& img0, const cv::Mat& img1, const cv::Matx23d& A, const KltConfig& cfg,
                 Eigen::Vector2f guess_offset = {0, 0}, int max_features = 80) {
  ImagePyramid p0, p1;
  p0.build(img0, cfg.levels);
  p1.build(img1, cfg.levels);
  ShiTomasiDetector det;
  DetectorOptions opts;
  opts.max_keypoints = max_features;
  opts.border = 40;
  const auto kps = det.detect(img0, cv::Mat(), opts);
  PatchTracker tracker(cfg);
  PatchTemplates tpl;
  tpl.reset(static_cast<int>(kps.size()), p0.levels(), tracker.numPoints());
  std::vector<double> errs;
  double angle_sum = 0;
  Outcome o;
  o.total = static_cast<int>(kps.size());
  for (std::size_t i = 0; i < kps.size(); ++i) {
    const Eigen::Vector2f uv(kps[i].x, kps[i].y);
    if (!tracker.makeTemplate(p0, uv, tpl, static_cast<int>(i))) continue;
    const auto r = tracker.track(p1, tpl, static_cast<int>(i), uv + guess_offset, 0.f, cfg.levels - 1);
    if (r.status != TrackStatus::Ok) continue;
    const double ex = A(0, 0) * uv.x() + A(0, 1) * uv.y() + A(0, 2);
    const double ey = A(1, 0) * uv.x() + A(1, 1) * uv.y() + A(1, 2);
    errs.push_back(std::hypot(r.uv.x() - ex, r.uv.y() - ey));
    angle_sum += r.angle;
  }
  o.tracked = static_cast<int>(errs.size());
  if (!errs.empty()) {
    std::sort(errs.begin(), errs.end());
    o.median_err = errs[errs.size() / 2];
    o.max_err = errs.back();
    o.mean_angle = angle_sum / errs.size();
  }
  return o;
}

KltConfig config(WarpModel w, PhotometricModel m) {
  KltConfig c;
  c.warp = w;
  c.photometric = m;
  return c;
}

/// Pyramids of an image pair and the templates of img0's strongest Shi-Tomasi corners.
struct PatchPair {
  PatchPair(const cv::Mat& img0, const cv::Mat& img1, const KltConfig& cfg, int max_keypoints, int border)
      : tracker(cfg) {
    p0.build(img0, cfg.levels);
    p1.build(img1, cfg.levels);
    DetectorOptions opts;
    opts.max_keypoints = max_keypoints;
    opts.border = border;
    kps = ShiTomasiDetector().detect(img0, cv::Mat(), opts);
    tpl.reset(static_cast<int>(kps.size()), p0.levels(), tracker.numPoints());
  }
  Eigen::Vector2f uv(std::size_t i) const { return {kps[i].x, kps[i].y}; }
  bool makeTemplate(std::size_t i) { return tracker.makeTemplate(p0, uv(i), tpl, static_cast<int>(i)); }
  ImagePyramid p0, p1;
  std::vector<Keypoint> kps;
  PatchTracker tracker;
  PatchTemplates tpl;
};

/// The image of uv under the 2x3 affine A.
Eigen::Vector2f apply(const cv::Matx23d& A, const Eigen::Vector2f& uv) {
  return {static_cast<float>(A(0, 0) * uv.x() + A(0, 1) * uv.y() + A(0, 2)),
          static_cast<float>(A(1, 0) * uv.x() + A(1, 1) * uv.y() + A(1, 2))};
}

TEST(PatchPattern, SizesAndSymmetry) {
  EXPECT_EQ(makePatchPattern(PatchPatternType::Disc52, 1.f).size(), 52u);
  EXPECT_EQ(makePatchPattern(PatchPatternType::Square9, 1.f).size(), 81u);
  EXPECT_EQ(makePatchPattern(PatchPatternType::Square11, 1.f).size(), 121u);
  Eigen::Vector2f sum(0, 0);
  for (const auto& o : makePatchPattern(PatchPatternType::Disc52, 1.f)) sum += o;
  EXPECT_LT(sum.norm(), 1e-5f);  // centered on the feature
}

TEST(PatchPattern, SparseCoarseLevelsKeepTheFootprint) {
  KltConfig c;  // square11 at 1.5 px, sparse from level 2
  const PatchTracker t(c);
  EXPECT_EQ(t.numPoints(), 121);
  EXPECT_EQ(t.numPoints(0), 121);
  EXPECT_EQ(t.numPoints(1), 121);
  EXPECT_EQ(t.numPoints(2), 36);  // rows and columns -5, -3, ..., 5 of the 11x11 grid
  EXPECT_EQ(t.numPoints(3), 36);
  c.pattern = PatchPatternType::Square9;
  EXPECT_EQ(PatchTracker(c).numPoints(3), 25);  // -4, -2, 0, 2, 4
  c.sparse_from_level = 0;
  EXPECT_EQ(PatchTracker(c).numPoints(3), 81);
}

TEST(Tracker, SparseCoarseLevelsRecoverALargeShiftAsTheWholePatternDoes) {
  // 21 px: only the coarse levels bring the patch into level 0's basin.
  const cv::Mat tex = test::makeTexture(640, 512, 14);
  const cv::Matx23d A(1, 0, 17.3, 0, 1, -12.6);
  const cv::Mat img0 = test::to16(tex, 8.0, 1), img1 = test::to16(test::warp(tex, A), 8.0, 2);
  KltConfig whole = config(WarpModel::Translation, PhotometricModel::Affine), sparse = whole;
  whole.sparse_from_level = 0;
  sparse.sparse_from_level = 2;
  const auto ow = trackAll(img0, img1, A, whole), os = trackAll(img0, img1, A, sparse);
  EXPECT_GE(ow.tracked, 0.9 * ow.total);
  EXPECT_GE(os.tracked, ow.tracked - 2) << os.tracked << " vs " << ow.tracked << " of " << ow.total;
  EXPECT_LT(os.median_err, 0.15);
  EXPECT_NEAR(os.median_err, ow.median_err, 0.02);
}

TEST(ImagePyramid, LevelsAreFloatCountsAndHalveInSize) {
  const cv::Mat img = test::to16(test::makeTexture(640, 512, 3));
  ImagePyramid p;
  p.build(img, 4);
  ASSERT_EQ(p.levels(), 4);
  EXPECT_EQ(p.level(0).type(), CV_32FC1);
  EXPECT_EQ(p.level(3).cols, 80);
  EXPECT_EQ(p.level(3).rows, 64);
  // No rescaling: level 0 holds the raw counts.
  EXPECT_FLOAT_EQ(p.level(0).at<float>(100, 200), static_cast<float>(img.at<unsigned short>(100, 200)));
  EXPECT_NEAR(cv::mean(p.level(2))[0], cv::mean(img)[0], 5.0);
}

TEST(ImagePyramid, AFloatBaseWrittenInPlaceGivesTheSamePyramid) {
  const cv::Mat img = test::to16(test::makeTexture(640, 512, 4), 5.0, 1);
  ImagePyramid a, b;
  a.build(img, 4);
  img.convertTo(b.base(), CV_32F);
  b.buildFromBase(4);
  ASSERT_EQ(b.levels(), 4);
  for (int l = 0; l < 4; ++l) EXPECT_EQ(cv::norm(a.level(l), b.level(l), cv::NORM_INF), 0) << "level " << l;
  ImagePyramid c;
  c.base() = cv::Mat(8, 8, CV_16UC1, cv::Scalar(1));
  EXPECT_THROW(c.buildFromBase(4), std::invalid_argument);
}

// pyrDown32f (AVX2 on the calling thread) against cv::pyrDown: the same size and, up to float
// rounding, the same values, at even and odd sizes (reflected borders, scalar tails) down to
// the smallest it takes, 16 x 4.
TEST(ImagePyramid, PyrDownEqualsOpenCvs) {
  cv::RNG rng(3);
  for (const cv::Size size : {cv::Size(640, 512), cv::Size(37, 23), cv::Size(16, 4), cv::Size(17, 5), cv::Size(101, 64)}) {
    cv::Mat src(size, CV_32FC1), ours, theirs;
    rng.fill(src, cv::RNG::UNIFORM, 0.0, 20000.0);
    pyrDown32f(src, ours);
    cv::pyrDown(src, theirs);
    ASSERT_EQ(ours.size(), theirs.size()) << size;
    ASSERT_EQ(ours.type(), CV_32FC1);
    EXPECT_LT(cv::norm(ours, theirs, cv::NORM_INF), 2e-3) << size;  // values up to 2e4: ~1e-7 relative
  }
}

class ShiftRecovery : public ::testing::TestWithParam<std::tuple<WarpModel, PhotometricModel>> {};

TEST_P(ShiftRecovery, SubPixelShiftNoiseFree) {
  const cv::Mat tex = test::makeTexture(640, 512, 11);
  const cv::Matx23d A(1, 0, 3.37, 0, 1, -2.71);
  const cv::Mat img0 = test::to16(tex), img1 = test::to16(test::warp(tex, A));
  const auto o = trackAll(img0, img1, A, config(std::get<0>(GetParam()), std::get<1>(GetParam())));
  EXPECT_GE(o.tracked, 0.95 * o.total) << o.tracked << "/" << o.total;
  EXPECT_LT(o.median_err, 0.05);
  EXPECT_LT(o.max_err, 0.3);
}

TEST_P(ShiftRecovery, SubPixelShiftWithNoise) {
  const cv::Mat tex = test::makeTexture(640, 512, 12);
  const cv::Matx23d A(1, 0, -5.6, 0, 1, 1.4);
  const cv::Mat img0 = test::to16(tex, 15.0, 1), img1 = test::to16(test::warp(tex, A), 15.0, 2);
  const auto o = trackAll(img0, img1, A, config(std::get<0>(GetParam()), std::get<1>(GetParam())));
  EXPECT_GE(o.tracked, 0.9 * o.total);
  EXPECT_LT(o.median_err, 0.15);
}

INSTANTIATE_TEST_SUITE_P(Models, ShiftRecovery,
                         ::testing::Combine(::testing::Values(WarpModel::Translation, WarpModel::SE2),
                                            ::testing::Values(PhotometricModel::MeanNormalized,
                                                              PhotometricModel::Affine)));

TEST(Tracker, Se2RecoversInPlaneRotation) {
  const cv::Mat tex = test::makeTexture(640, 512, 13);
  const double angle = 8.0 * M_PI / 180.0;
  const cv::Matx23d A = test::rotationAbout(320, 256, angle, 2.3, -1.2);
  const cv::Mat img0 = test::to16(tex), img1 = test::to16(test::warp(tex, A));
  // Start from the true position but with zero rotation: the rotation must be estimated.
  PatchPair pp(img0, img1, config(WarpModel::SE2, PhotometricModel::Affine), 60, 60);
  std::vector<double> errs, angle_errs;
  for (std::size_t i = 0; i < pp.kps.size(); ++i) {
    ASSERT_TRUE(pp.makeTemplate(i));
    const Eigen::Vector2f truth = apply(A, pp.uv(i));
    const auto r = pp.tracker.track(pp.p1, pp.tpl, static_cast<int>(i), truth + Eigen::Vector2f(1.5f, -1.0f), 0.f, 1);
    if (r.status != TrackStatus::Ok) continue;
    errs.push_back((r.uv - truth).norm());
    angle_errs.push_back(std::abs(r.angle - angle));
  }
  ASSERT_GE(errs.size(), 0.9 * pp.kps.size());
  std::sort(errs.begin(), errs.end());
  std::sort(angle_errs.begin(), angle_errs.end());
  EXPECT_LT(errs[errs.size() / 2], 0.05);
  EXPECT_LT(angle_errs[angle_errs.size() / 2], 1.5 * M_PI / 180.0);
}

TEST(Tracker, TranslationOnlyDegradesUnderRotationWithoutAngleGuess) {
  // The reason for SE(2): with 8 deg in-plane rotation the translation model is biased or fails,
  // and it recovers when given the rotation as its fixed angle (what the gyro prior provides).
  const cv::Mat tex = test::makeTexture(640, 512, 14);
  const double angle = 8.0 * M_PI / 180.0;
  const cv::Matx23d A = test::rotationAbout(320, 256, angle);
  const cv::Mat img0 = test::to16(tex), img1 = test::to16(test::warp(tex, A));
  PatchPair pp(img0, img1, config(WarpModel::Translation, PhotometricModel::Affine), 60, 60);
  std::vector<double> err_no_angle, err_angle;
  for (std::size_t i = 0; i < pp.kps.size(); ++i) {
    ASSERT_TRUE(pp.makeTemplate(i));
    const Eigen::Vector2f truth = apply(A, pp.uv(i));
    const auto a = pp.tracker.track(pp.p1, pp.tpl, static_cast<int>(i), truth, 0.f, 0);
    const auto b = pp.tracker.track(pp.p1, pp.tpl, static_cast<int>(i), truth, static_cast<float>(angle), 0);
    err_no_angle.push_back(a.status == TrackStatus::Ok ? (a.uv - truth).norm() : 10.0);
    err_angle.push_back(b.status == TrackStatus::Ok ? (b.uv - truth).norm() : 10.0);
  }
  std::sort(err_no_angle.begin(), err_no_angle.end());
  std::sort(err_angle.begin(), err_angle.end());
  EXPECT_LT(err_angle[err_angle.size() / 2], 0.05);
  EXPECT_GT(err_no_angle[err_no_angle.size() / 2], 2.0 * err_angle[err_angle.size() / 2]);
}

TEST(Tracker, AGivenShapeTracksAScaledAndShearedPatch) {
  // A patch seen 20 % closer and sheared (a long gap while walking, a big turn): the rigid
  // pattern no longer fits it; given the warp's linear part (what the gyro's homography and the
  // neighbours' flow supply) the alignment is exact again.
  const cv::Mat tex = test::makeTexture(640, 512, 21);
  const cv::Matx23d A(1.2, 0.08, 320 - 1.2 * 320 - 0.08 * 256 + 3.4, -0.05, 1.15, 256 + 0.05 * 320 - 1.15 * 256 - 2.2);
  const cv::Mat img0 = test::to16(tex, 4.0, 1), img1 = test::to16(test::warp(tex, A), 4.0, 2);
  PatchPair pp(img0, img1, config(WarpModel::Translation, PhotometricModel::Affine), 60, 80);
  Eigen::Matrix2f shape;
  shape << 1.2f, 0.08f, -0.05f, 1.15f;
  std::vector<double> err_rigid, err_shape;
  for (std::size_t i = 0; i < pp.kps.size(); ++i) {
    ASSERT_TRUE(pp.makeTemplate(i));
    const Eigen::Vector2f truth = apply(A, pp.uv(i)), guess = truth + Eigen::Vector2f(2.5f, -1.5f);
    const auto a = pp.tracker.track(pp.p1, pp.tpl, static_cast<int>(i), guess, 0.f, 2);
    const auto b = pp.tracker.track(pp.p1, pp.tpl, static_cast<int>(i), guess, 0.f, 2, false, &shape);
    err_rigid.push_back(a.status == TrackStatus::Ok ? (a.uv - truth).norm() : 10.0);
    err_shape.push_back(b.status == TrackStatus::Ok ? (b.uv - truth).norm() : 10.0);
  }
  std::sort(err_rigid.begin(), err_rigid.end());
  std::sort(err_shape.begin(), err_shape.end());
  const auto within = [](const std::vector<double>& e, double px) {
    return std::count_if(e.begin(), e.end(), [&](double x) { return x < px; });
  };
  EXPECT_LT(err_shape[err_shape.size() / 2], 0.05);
  EXPECT_GE(within(err_shape, 0.2), static_cast<long>(0.9 * err_shape.size()));
  EXPECT_GT(err_rigid[err_rigid.size() / 2], 4.0 * err_shape[err_shape.size() / 2]);
  // The identity shape is the rigid warp.
  const Eigen::Matrix2f identity = Eigen::Matrix2f::Identity();
  const auto r0 = pp.tracker.track(pp.p1, pp.tpl, 0, pp.uv(0), 0.f, 2);
  const auto r1 = pp.tracker.track(pp.p1, pp.tpl, 0, pp.uv(0), 0.f, 2, false, &identity);
  EXPECT_EQ(r0.uv, r1.uv);
}

TEST(Tracker, ACopiedTemplateTracksAsTheOriginal) {
  // PatchTemplates::copySlot (the frontend's anchor templates): every level, the finest-level
  // choice and validity travel, so the copy aligns bit for bit as the original.
  const cv::Mat tex = test::makeTexture(640, 512, 23);
  const cv::Mat img0 = test::to16(tex, 4.0, 1), img1 = test::to16(test::warp(tex, test::rotationAbout(320, 256, 0.02, 1.7, -0.6)), 4.0, 2);
  PatchPair pp(img0, img1, config(WarpModel::SE2, PhotometricModel::Affine), 12, 60);
  ASSERT_GE(pp.kps.size(), 8u);
  PatchTemplates copy;
  copy.reset(3, pp.p0.levels(), pp.tracker.numPoints());
  for (std::size_t i = 0; i < pp.kps.size(); ++i) {
    ASSERT_TRUE(pp.makeTemplate(i));
    const int from = static_cast<int>(i);
    pp.tpl.setFinestLevel(from, static_cast<int>(i % 2));  // level 0 and level 1 finishes
    copy.copySlot(pp.tpl, from, 1);
    EXPECT_EQ(copy.finestLevel(1), pp.tpl.finestLevel(from));
    const auto a = pp.tracker.track(pp.p1, pp.tpl, from, pp.uv(i), 0.f, 3);
    const auto b = pp.tracker.track(pp.p1, copy, 1, pp.uv(i), 0.f, 3);
    EXPECT_EQ(a.status, b.status);
    EXPECT_EQ(a.uv, b.uv);
    EXPECT_EQ(a.angle, b.angle);
    EXPECT_EQ(a.zncc, b.zncc);
  }
  PatchTemplates other;
  other.reset(2, pp.p0.levels() - 1, pp.tracker.numPoints());
  EXPECT_THROW(other.copySlot(pp.tpl, 0, 0), std::invalid_argument);
  EXPECT_THROW(copy.copySlot(pp.tpl, 0, 3), std::invalid_argument);
}

TEST(Tracker, AnAlignmentStoppedAtLevelOneContinuesExactlyAtLevelZero) {
  // track(..., stop_level = 1) and then track(..., coarsest_level = 0) from its answer is the
  // one alignment down to level 0 (the frontend's anchor templates start from level 1's answer).
  const cv::Mat tex = test::makeTexture(640, 512, 24);
  const cv::Matx23d A(1, 0, 3.3, 0, 1, -2.1);
  const cv::Mat img0 = test::to16(tex, 4.0, 1), img1 = test::to16(test::warp(tex, A), 4.0, 2);
  PatchPair pp(img0, img1, config(WarpModel::Translation, PhotometricModel::Affine), 30, 60);
  ASSERT_GE(pp.kps.size(), 20u);
  int ok = 0, refined = 0;
  for (std::size_t i = 0; i < pp.kps.size(); ++i) {
    ASSERT_TRUE(pp.makeTemplate(i));
    const int slot = static_cast<int>(i);
    const auto whole = pp.tracker.track(pp.p1, pp.tpl, slot, pp.uv(i), 0.f, 3);
    const auto upper = pp.tracker.track(pp.p1, pp.tpl, slot, pp.uv(i), 0.f, 3, false, nullptr, 1);
    ASSERT_EQ(upper.status, TrackStatus::Ok);
    const auto lower = pp.tracker.track(pp.p1, pp.tpl, slot, upper.uv, 0.f, 0);
    EXPECT_EQ(whole.status, lower.status);
    EXPECT_EQ(whole.uv, lower.uv);
    EXPECT_EQ(whole.zncc, lower.zncc);
    refined += upper.uv != whole.uv;
    ok += whole.status == TrackStatus::Ok && (whole.uv - apply(A, pp.uv(i))).norm() < 0.1;
  }
  EXPECT_GE(ok, static_cast<int>(0.9 * pp.kps.size()));
  EXPECT_GE(refined, static_cast<int>(0.9 * pp.kps.size())) << "level 0 moves level 1's answer: the stop happened";
}

TEST(Tracker, AffineModelIsInvariantToGainAndOffset) {
  const cv::Mat tex = test::makeTexture(640, 512, 15);
  const cv::Matx23d A(1, 0, 2.25, 0, 1, 1.75);
  const cv::Mat img0 = test::to16(tex);
  // NUC-like jump: 30% gain and +1500 counts offset.
  const cv::Mat img1 = test::to16(test::warp(tex, A) * 1.3 + 1500.0);
  const auto affine = trackAll(img0, img1, A, config(WarpModel::SE2, PhotometricModel::Affine));
  EXPECT_GE(affine.tracked, 0.95 * affine.total);
  EXPECT_LT(affine.median_err, 0.08);
}

TEST(Tracker, MeanNormalizationIsInvariantToGain) {
  const cv::Mat tex = test::makeTexture(640, 512, 16);
  const cv::Matx23d A(1, 0, -1.6, 0, 1, 2.9);
  const cv::Mat img0 = test::to16(tex);
  const cv::Mat img1 = test::to16(test::warp(tex, A) * 1.3);
  const auto mean = trackAll(img0, img1, A, config(WarpModel::SE2, PhotometricModel::MeanNormalized));
  EXPECT_GE(mean.tracked, 0.95 * mean.total);
  EXPECT_LT(mean.median_err, 0.05);
}

TEST(Tracker, ZnccRejectsAWrongPatch) {
  // Template from one texture, target a different one, aligned at the finest level only: the
  // patches that GN settles on do not correlate and the ZNCC test rejects them. (With a full
  // pyramid search some random look-alikes pass the ZNCC test; the frontend's forward-backward
  // and geometric checks catch those, see Frontend.ASceneCutEndsAllTracks.)
  const cv::Mat img0 = test::to16(test::makeTexture(640, 512, 17, 400.0, 1.0));
  const cv::Mat img1 = test::to16(test::makeTexture(640, 512, 18, 400.0, 1.0));
  KltConfig cfg = config(WarpModel::Translation, PhotometricModel::Affine);
  ImagePyramid p0, p1;
  p0.build(img0, cfg.levels);
  p1.build(img1, cfg.levels);
  ShiTomasiDetector det;
  DetectorOptions opts;
  opts.max_keypoints = 80;
  opts.border = 40;
  const auto kps = det.detect(img0, cv::Mat(), opts);
  PatchTracker tracker(cfg);
  PatchTemplates tpl;
  tpl.reset(static_cast<int>(kps.size()), p0.levels(), tracker.numPoints());
  int ok = 0, low = 0;
  for (std::size_t i = 0; i < kps.size(); ++i) {
    const Eigen::Vector2f uv(kps[i].x, kps[i].y);
    ASSERT_TRUE(tracker.makeTemplate(p0, uv, tpl, static_cast<int>(i)));
    const auto r = tracker.track(p1, tpl, static_cast<int>(i), uv, 0.f, 0);
    ok += r.status == TrackStatus::Ok;
    low += r.status == TrackStatus::LowZncc;
    // The same template against its own image is accepted.
    EXPECT_EQ(tracker.track(p0, tpl, static_cast<int>(i), uv, 0.f, 0).status, TrackStatus::Ok);
  }
  EXPECT_LT(ok, 0.15 * kps.size());
  EXPECT_GT(low, 0.5 * kps.size());
}

TEST(Tracker, SimdKernelsAgreeWithTheScalarReference) {
  // The AVX2 kernels do the same arithmetic in another summation order: templates and tracks
  // must agree to float rounding, for both photometric models and a rotated, shifted target.
  if (!kltSimdAvailable()) GTEST_SKIP() << "no AVX2/FMA on this CPU";
  const cv::Mat tex = test::makeTexture(640, 512, 21);
  const cv::Matx23d A = test::rotationAbout(320, 256, 3.0 * M_PI / 180.0, 4.3, -2.2);
  const cv::Mat img0 = test::to16(tex, 15.0, 1), img1 = test::to16(test::warp(tex, A) * 1.2 + 300.0, 15.0, 2);
  for (const auto model : {PhotometricModel::Affine, PhotometricModel::MeanNormalized}) {
    KltConfig cs = config(WarpModel::SE2, model), cv = cs;
    cs.simd = false;
    cv.simd = true;
    ImagePyramid p0, p1;
    p0.build(img0, cs.levels);
    p1.build(img1, cs.levels);
    ShiTomasiDetector det;
    DetectorOptions opts;
    opts.max_keypoints = 150;
    opts.border = 10;  // some patches reach the border at coarse levels
    const auto kps = det.detect(img0, cv::Mat(), opts);
    PatchTracker ts(cs), tv(cv);
    ASSERT_FALSE(ts.usesSimd());
    ASSERT_TRUE(tv.usesSimd());
    PatchTemplates tpl_s, tpl_v;
    tpl_s.reset(static_cast<int>(kps.size()), p0.levels(), ts.numPoints());
    tpl_v.reset(static_cast<int>(kps.size()), p0.levels(), tv.numPoints());
    int same = 0, compared = 0;
    for (std::size_t i = 0; i < kps.size(); ++i) {
      const Eigen::Vector2f uv(kps[i].x, kps[i].y);
      const int slot = static_cast<int>(i);
      const bool ok_s = ts.makeTemplate(p0, uv, tpl_s, slot), ok_v = tv.makeTemplate(p0, uv, tpl_v, slot);
      ASSERT_EQ(ok_s, ok_v);
      if (!ok_s) continue;
      for (int l = 0; l < p0.levels(); ++l) {
        ASSERT_EQ(tpl_s.valid(slot, l), tpl_v.valid(slot, l));
        if (!tpl_s.valid(slot, l)) continue;
        for (int k = 0; k < ts.numPoints(); ++k) {
          ASSERT_NEAR(tpl_s.values(slot, l)[k], tpl_v.values(slot, l)[k], 1e-4f);
          ASSERT_NEAR(tpl_s.jacobian(slot, l)[k], tpl_v.jacobian(slot, l)[k], 1e-4f);
        }
      }
      const Eigen::Vector2f guess = uv + Eigen::Vector2f(4.f, -2.f);
      const auto rs = ts.track(p1, tpl_s, slot, guess, 0.f, 3), rv = tv.track(p1, tpl_v, slot, guess, 0.f, 3);
      ++compared;
      same += rs.status == rv.status && (rs.uv - rv.uv).norm() < 1e-3f && std::abs(rs.zncc - rv.zncc) < 1e-4f;
    }
    ASSERT_GT(compared, 100);
    // Rounding can flip a threshold decision now and then; nearly all must match.
    EXPECT_GE(same, compared - 2) << toString(model);
  }
}

TEST(Tracker, LeavingTheImageIsReported) {
  const cv::Mat img = test::to16(test::makeTexture(320, 256, 19));
  KltConfig cfg;
  ImagePyramid p;
  p.build(img, cfg.levels);
  PatchTracker tracker(cfg);
  PatchTemplates tpl;
  tpl.reset(1, p.levels(), tracker.numPoints());
  ASSERT_TRUE(tracker.makeTemplate(p, {160.f, 128.f}, tpl, 0));
  const auto r = tracker.track(p, tpl, 0, {318.f, 128.f}, 0.f, 0);
  EXPECT_EQ(r.status, TrackStatus::OutOfImage);
  // A patch at the border has no level-0 template.
  PatchTemplates tpl2;
  tpl2.reset(1, p.levels(), tracker.numPoints());
  EXPECT_FALSE(tracker.makeTemplate(p, {2.f, 2.f}, tpl2, 0));
}

}  // namespace
}  // namespace tptio
