// Feature manager (limits, spacing, ids), Shi-Tomasi detector, detector factory.
#include <gtest/gtest.h>

#include <opencv2/imgproc.hpp>
#include <set>

#include "synthetic_images.h"
#include "tptio/frontend/defect_pixels.h"
#include "tptio/frontend/detector_factory.h"
#include "tptio/frontend/feature_manager.h"
#include "tptio/frontend/shi_tomasi.h"

namespace tptio {
namespace {

std::vector<Keypoint> grid(int step, int w, int h) {
  std::vector<Keypoint> k;
  for (int y = 10; y < h - 10; y += step)
    for (int x = 10; x < w - 10; x += step) k.push_back({float(x), float(y), float(x + y)});
  return k;
}

TEST(FeatureManager, RespectsMaximumSpacingAndGivesUniqueIncreasingIds) {
  FeatureManagerConfig c;
  c.max_features = 50;
  c.nms_radius = 8;
  FeatureManager fm(c);
  // Candidates 3 px apart: most are too close to each other.
  const auto added = fm.addDetections(grid(3, 200, 200), 200, 200);
  EXPECT_EQ(static_cast<int>(added.size()), 50);
  EXPECT_EQ(fm.freeCapacity(), 0);
  const auto& t = fm.tracks();
  std::set<std::int64_t> ids;
  for (std::size_t i = 0; i < t.size(); ++i) {
    ids.insert(t[i].id);
    EXPECT_EQ(t[i].length, 1);
    if (i) {
      EXPECT_GT(t[i].id, t[i - 1].id);
    }
    for (std::size_t j = 0; j < i; ++j) {
      const float cheb = std::max(std::abs(t[i].uv.x() - t[j].uv.x()), std::abs(t[i].uv.y() - t[j].uv.y()));
      EXPECT_GT(cheb, 8.0f);
    }
  }
  EXPECT_EQ(ids.size(), t.size());
  // No more room.
  EXPECT_TRUE(fm.addDetections(grid(20, 400, 400), 400, 400).empty());
}

TEST(FeatureManager, FreeMaskBlocksNeighbourhoodsAndBorder) {
  FeatureManagerConfig c;
  c.nms_radius = 8;
  c.border = 5;
  FeatureManager fm(c);
  fm.addDetections({{50.f, 60.f, 1.f}}, 100, 100);
  const cv::Mat& m = fm.freeMask(100, 100);
  EXPECT_EQ(m.at<uchar>(60, 50), 0);
  EXPECT_EQ(m.at<uchar>(60 + 8, 50 - 8), 0);
  EXPECT_EQ(m.at<uchar>(60 + 9, 50), 255);
  EXPECT_EQ(m.at<uchar>(2, 50), 0);   // border
  EXPECT_EQ(m.at<uchar>(97, 20), 0);  // border
  EXPECT_EQ(m.at<uchar>(20, 20), 255);
  // A detection in the blocked zone is refused; a free one is accepted with the next id.
  const auto added = fm.addDetections({{52.f, 62.f, 5.f}, {20.f, 20.f, 1.f}}, 100, 100);
  ASSERT_EQ(added.size(), 1u);
  EXPECT_EQ(fm.tracks()[added[0]].id, 1);
}

TEST(FeatureManager, CrowdedTracksKeepTheLongest) {
  FeatureManagerConfig c;
  c.min_track_distance = 2.0f;
  FeatureManager fm(c);
  fm.addDetections({{50.f, 50.f, 1.f}, {80.f, 50.f, 1.f}, {120.f, 50.f, 1.f}}, 200, 200);
  auto& t = fm.tracks();
  t[0].length = 3;
  t[1].length = 7;
  t[1].uv = {51.f, 50.5f};  // converged onto track 0
  EXPECT_EQ(fm.removeCrowded(), 1);
  ASSERT_EQ(fm.tracks().size(), 2u);
  EXPECT_EQ(fm.tracks()[0].id, 1);  // the longer one survived
  EXPECT_EQ(fm.tracks()[1].id, 2);
}

TEST(ShiTomasi, FindsCornersOf16BitBlocksWithSpacing) {
  // Bright squares on a dark 16-bit background: corners are the only strong responses.
  cv::Mat img(240, 320, CV_16UC1, cv::Scalar(8000));
  for (int y = 40; y < 200; y += 60)
    for (int x = 40; x < 280; x += 60) img(cv::Rect(x, y, 20, 20)).setTo(8300);
  ShiTomasiDetector det;
  DetectorOptions o;
  o.max_keypoints = 500;
  const auto kps = det.detect(img, cv::Mat(), o);
  // 12 squares x 4 corners.
  EXPECT_EQ(kps.size(), 48u);
  for (const auto& k : kps) {
    const int rx = (static_cast<int>(std::lround(k.x)) - 40) % 60, ry = (static_cast<int>(std::lround(k.y)) - 40) % 60;
    EXPECT_TRUE((rx <= 1 || (rx >= 18 && rx <= 20)) && (ry <= 1 || (ry >= 18 && ry <= 20))) << k.x << "," << k.y;
  }
  for (std::size_t i = 1; i < kps.size(); ++i) EXPECT_LE(kps[i].score, kps[i - 1].score);
  // Invariant to a 16-bit offset (no 8-bit stretch in the way); limit respected.
  o.max_keypoints = 10;
  cv::Mat brighter = img + cv::Scalar(20000);
  EXPECT_EQ(det.detect(brighter, cv::Mat(), o).size(), 10u);
  // The mask forbids the left half.
  cv::Mat mask(img.size(), CV_8UC1, cv::Scalar(255));
  mask(cv::Rect(0, 0, 160, 240)).setTo(0);
  o.max_keypoints = 500;
  for (const auto& k : det.detect(img, mask, o)) EXPECT_GE(k.x, 160.f);
}

/// A nearly isothermal 16-bit view: 12 squares 12 counts (0.3 K) above the background, column
/// FPN (std 1.6 counts) and temporal noise (std 2 counts), as in low_contrast_hall.
cv::Mat lowContrastSquares(bool with_squares, std::uint64_t seed) {
  cv::RNG rng(seed);
  cv::Mat f(240, 320, CV_32F, cv::Scalar(7500));
  if (with_squares)
    for (int y = 40; y < 200; y += 60)
      for (int x = 40; x < 280; x += 60) f(cv::Rect(x, y, 20, 20)) += 12.0;
  for (int x = 0; x < f.cols; ++x) f.col(x) += rng.gaussian(1.6);
  cv::Mat noise(f.size(), CV_32F);
  rng.fill(noise, cv::RNG::NORMAL, 0.0, 2.0);
  f += noise;
  cv::Mat img;
  f.convertTo(img, CV_16U);
  return img;
}

/// Share of keypoints within 3 px of a square corner, and the number of corners found.
std::pair<double, int> cornerHits(const std::vector<Keypoint>& kps) {
  int on = 0;
  std::set<int> found;
  for (const auto& k : kps) {
    int best = -1;
    for (int c = 0; c < 48; ++c) {
      const int sq = c / 4, sx = 40 + 60 * (sq % 4), sy = 40 + 60 * (sq / 4);
      const float cx = sx + ((c & 1) ? 19.5f : -0.5f), cy = sy + ((c & 2) ? 19.5f : -0.5f);
      if (std::abs(k.x - cx) <= 3.f && std::abs(k.y - cy) <= 3.f) best = c;
    }
    if (best >= 0) {
      ++on;
      found.insert(best);
    }
  }
  return {kps.empty() ? 0.0 : double(on) / kps.size(), static_cast<int>(found.size())};
}

TEST(ShiTomasi, NoiseFloorFindsLowContrastCornersUnderColumnFpnAndNothingInFlatNoise) {
  DetectorOptions o;
  o.max_keypoints = 160;
  ShiTomasiConfig aware_cfg;
  aware_cfg.noise_aware = true;  // presmoothed, noise compensated, noise floor
  aware_cfg.block_size = 7;
  ShiTomasiDetector aware(aware_cfg);
  ShiTomasiDetector plain;  // the default: plain min eigenvalue
  for (std::uint64_t seed : {1u, 2u, 3u}) {
    const cv::Mat img = lowContrastSquares(true, seed);
    const auto [aware_share, aware_found] = cornerHits(aware.detect(img, cv::Mat(), o));
    const auto [plain_share, plain_found] = cornerHits(plain.detect(img, cv::Mat(), o));
    // The noise-aware detector spends its budget on the corners; plain min-eigenvalue fills it
    // with noise and edge points (the reason for the noise floor).
    EXPECT_GE(aware_found, 40) << "seed " << seed;
    EXPECT_GE(aware_share, 0.8) << "seed " << seed;
    EXPECT_LT(plain_share, 0.5) << "seed " << seed;
    EXPECT_GT(aware.noiseEnergy(), 0.0);
    // Pure noise and column FPN: (nearly) nothing passes the noise floor.
    EXPECT_LE(aware.detect(lowContrastSquares(false, seed), cv::Mat(), o).size(), 3u) << "seed " << seed;
  }
}

TEST(ShiTomasi, MedianFloorKeepsCornersAndRefusesFlatNoise) {
  // The floor relative to the image's median response (mostly flat, noise-dominated windows):
  // the low-contrast squares' corners pass it, pure noise and column FPN (nearly) do not, where
  // the plain detector fills its budget with noise.
  DetectorOptions o;
  o.max_keypoints = 160;
  ShiTomasiConfig cfg;
  cfg.median_ratio = 10.0;
  ShiTomasiDetector floored(cfg), plain;
  for (std::uint64_t seed : {1u, 2u, 3u}) {
    const auto kps = floored.detect(lowContrastSquares(true, seed), cv::Mat(), o);
    const auto [share, found] = cornerHits(kps);
    const auto flat = floored.detect(lowContrastSquares(false, seed), cv::Mat(), o).size();
    const auto flat_plain = plain.detect(lowContrastSquares(false, seed), cv::Mat(), o).size();
    std::printf("seed %d: %zu keypoints, %.2f on corners, %d corners; flat noise %zu (plain %zu)\n", static_cast<int>(seed), kps.size(), share, found, flat, flat_plain);
    EXPECT_GE(share, 0.8) << "seed " << seed;
    EXPECT_GE(found, 30) << "seed " << seed;
    EXPECT_LE(flat, 5u) << "seed " << seed;
    EXPECT_EQ(flat_plain, 160u) << "seed " << seed;
  }
}

TEST(ShiTomasi, FusedResponseEqualsTheMinEigenvalueInDoublePrecision) {
  // Random 16-bit-like counts with a few steps, sizes that exercise the row ring, the SIMD tails
  // (width not a multiple of 4) and the reflect-101 borders; every pixel, the border included.
  cv::RNG rng(7);
  for (const cv::Size sz : {cv::Size(640, 512), cv::Size(37, 23), cv::Size(9, 6), cv::Size(4, 4)})
    for (int block : {3, 5, 7}) {
      if (sz.width <= block / 2 + 1 || sz.height <= block / 2 + 1) continue;
      cv::Mat img(sz, CV_32F);
      rng.fill(img, cv::RNG::NORMAL, 7500.0, 3.0);
      img(cv::Rect(sz.width / 3, sz.height / 3, sz.width / 3 + 1, sz.height / 3 + 1)) += 40.0f;
      cv::Mat ours, cvf;
      std::vector<float> scratch;
      minEigenResponse(img, block, ours, &scratch);
      cv::cornerMinEigenVal(img, cvf, block, 3, cv::BORDER_REFLECT_101);
      // The same computation in double precision is the reference.
      cv::Mat d, dx, dy;
      img.convertTo(d, CV_64F);
      cv::Sobel(d, dx, CV_64F, 1, 0, 3, 1.0 / (4.0 * block), 0, cv::BORDER_REFLECT_101);
      cv::Sobel(d, dy, CV_64F, 0, 1, 3, 1.0 / (4.0 * block), 0, cv::BORDER_REFLECT_101);
      cv::Mat xx = dx.mul(dx), xy = dx.mul(dy), yy = dy.mul(dy);
      const cv::Size bs(block, block);
      for (cv::Mat* m : {&xx, &xy, &yy}) cv::boxFilter(*m, *m, -1, bs, cv::Point(-1, -1), false, cv::BORDER_REFLECT_101);
      cv::Mat ref(sz, CV_64F);
      double max_trace = 0;
      for (int y = 0; y < sz.height; ++y)
        for (int x = 0; x < sz.width; ++x) {
          const double A = 0.5 * xx.at<double>(y, x), B = xy.at<double>(y, x), C = 0.5 * yy.at<double>(y, x);
          ref.at<double>(y, x) = (A + C) - std::sqrt((A - C) * (A - C) + B * B);
          max_trace = std::max(max_trace, 2 * (A + C));
        }
      cv::Mat ours64, cvf64;
      ours.convertTo(ours64, CV_64F);
      cvf.convertTo(cvf64, CV_64F);
      ASSERT_EQ(ours.size(), ref.size());
      const double err = cv::norm(ours64, ref, cv::NORM_INF), err_cv = cv::norm(cvf64, ref, cv::NORM_INF);
      // Float rounding only (the min eigenvalue is a difference of terms as large as the trace),
      // and no worse than OpenCV's own float result (which sums the raw counts before differencing).
      EXPECT_LE(err, 2e-6 * max_trace) << sz << " block " << block;
      EXPECT_LE(err, err_cv + 1e-6 * max_trace) << sz << " block " << block << " OpenCV's error " << err_cv;
      // In place (response = the image's own buffer) gives the same: rows are written only
      // after their last read.
      cv::Mat inplace = img.clone();
      minEigenResponse(inplace, block, inplace, &scratch);
      EXPECT_EQ(cv::norm(inplace, ours, cv::NORM_INF), 0.0) << sz << " block " << block;
    }
}

TEST(DetectorFactory, KnowsShiTomasiAndRejectsUnknownNames) {
  auto d = makeDetector("shi-tomasi");
  ASSERT_TRUE(d);
  EXPECT_EQ(d->name(), "shi-tomasi");
  EXPECT_THROW(makeDetector("no-such-detector"), std::invalid_argument);
  const auto names = detectorNames();
  EXPECT_NE(std::find(names.begin(), names.end(), "shi-tomasi"), names.end());
}

// The fast pass (16-bit SIMD replacement, histogram median) against the definition: median
// of |I - median3x3| over every 4th pixel of every 4th row by nth_element, threshold
// max(min_counts, k * max(1.4826 * that, 0.5)), replacement where |I - median3x3| exceeds it.
// Widths that are not multiples of 8 or 16 and the extremes of the 16-bit range, both depths,
// both passes.
TEST(DefectPixels, FastPassEqualsTheDefinitionOnEveryPixel) {
  cv::RNG rng(7);
  for (const cv::Size size : {cv::Size(37, 23), cv::Size(640, 512), cv::Size(161, 9), cv::Size(18, 8), cv::Size(17, 9)}) {
    for (const int type : {CV_16UC1, CV_8UC1}) {
      const int full = type == CV_16UC1 ? 65535 : 255;
      cv::Mat img(size, type);
      rng.fill(img, cv::RNG::NORMAL, full / 2.0, full / 200.0);
      for (int k = 0; k < size.area() / 50; ++k) {  // defects at the extremes and in between
        const cv::Point p(rng.uniform(0, size.width), rng.uniform(0, size.height));
        const int v = k % 3 == 0 ? 0 : k % 3 == 1 ? full : rng.uniform(0, full + 1);
        if (type == CV_16UC1) img.at<unsigned short>(p) = static_cast<unsigned short>(v);
        else img.at<unsigned char>(p) = static_cast<unsigned char>(v);
      }
      for (const bool simd : {true, false})  // the AVX2 pass (16-bit, where the CPU has it) and the reference
      for (const double min_counts : {0.0, 3.0, 100.0})
      for (const double k_sigma : {1.0, 10.0}) {  // 1: many pixels at the threshold, so off-by-one shows
        DefectPixelConfig cfg;
        cfg.simd = simd;
        cfg.min_counts = type == CV_16UC1 ? min_counts : min_counts / 10.0;
        cfg.k_sigma = k_sigma;
        cv::Mat med, out;
        cv::medianBlur(img, med, 3);
        cv::Mat img32, med32;
        img.convertTo(img32, CV_32S);
        med.convertTo(med32, CV_32S);
        std::vector<int> r;
        for (int y = 1; y < size.height - 1; y += 4)
          for (int x = 1; x < size.width - 1; x += 4) r.push_back(std::abs(img32.at<int>(y, x) - med32.at<int>(y, x)));
        std::nth_element(r.begin(), r.begin() + r.size() / 2, r.end());
        const double sigma = r.empty() ? 0.0 : 1.4826 * r[r.size() / 2];
        const int thr = static_cast<int>(std::ceil(std::max(cfg.min_counts, cfg.k_sigma * std::max(sigma, 0.5))));
        int expected_replaced = 0;
        cv::Mat expected = img.clone();
        for (int y = 0; y < size.height; ++y)
          for (int x = 0; x < size.width; ++x)
            if (std::abs(img32.at<int>(y, x) - med32.at<int>(y, x)) > thr) {
              ++expected_replaced;
              if (type == CV_16UC1) expected.at<unsigned short>(y, x) = med.at<unsigned short>(y, x);
              else expected.at<unsigned char>(y, x) = med.at<unsigned char>(y, x);
            }
        const int replaced = correctDefectivePixels(img, out, cfg);
        SCOPED_TRACE(::testing::Message() << size << " type " << type << " simd " << simd << " min_counts " << cfg.min_counts << " k " << k_sigma);
        EXPECT_EQ(replaced, expected_replaced);
        EXPECT_GT(replaced, 0);
        EXPECT_EQ(cv::norm(out, expected, cv::NORM_INF), 0.0);
        // In row bands on a pool: the same pixels and count.
        for (int threads : {2, 3}) {
          WorkerPool pool(threads);
          cv::Mat banded;
          EXPECT_EQ(correctDefectivePixels(img, banded, cfg, nullptr, &pool), expected_replaced) << threads;
          EXPECT_EQ(cv::norm(banded, expected, cv::NORM_INF), 0.0) << threads;
        }
      }
    }
  }
}

}  // namespace
}  // namespace tptio

namespace tptio {
namespace {

TEST(DefectPixels, DeadPixelsAreReplacedAndNoLongerDetected) {
  cv::Mat img = test::to16(test::makeTexture(320, 256, 9, 200.0), 3.0, 4);
  cv::RNG rng(5);
  std::vector<cv::Point> dead;
  for (int i = 0; i < 200; ++i) {
    const cv::Point p(rng.uniform(10, 310), rng.uniform(10, 246));
    img.at<unsigned short>(p) = (i % 2) ? 0 : 16383;  // dead and stuck-hot
    dead.push_back(p);
  }
  ShiTomasiDetector det;
  DetectorOptions o;
  o.max_keypoints = 50;
  auto near_dead = [&](const std::vector<Keypoint>& kps) {
    int n = 0;
    for (const auto& k : kps)
      for (const auto& p : dead) n += std::abs(k.x - p.x) <= 2 && std::abs(k.y - p.y) <= 2;
    return n;
  };
  EXPECT_GT(near_dead(det.detect(img, cv::Mat(), o)), 40);  // the raw image: corners at defects
  cv::Mat fixed;
  const int replaced = correctDefectivePixels(img, fixed, DefectPixelConfig{});
  EXPECT_GE(replaced, 195);
  EXPECT_LE(replaced, 260);  // textured pixels are left alone
  for (const auto& p : dead) {
    const int v = fixed.at<unsigned short>(p);
    EXPECT_GT(v, 6000);
    EXPECT_LT(v, 10000);
  }
  EXPECT_LT(near_dead(det.detect(fixed, cv::Mat(), o)), 5);
}

}  // namespace
}  // namespace tptio
