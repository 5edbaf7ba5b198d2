// nmsTopK correctness (against a brute-force greedy reference), the shared normalization /
// 8-bit stretch, and the classical baselines landing on the corners of a synthetic image.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <random>

#include <opencv2/imgproc.hpp>

#include "tptio/core/error.h"
#include "tptio/frontend/baseline_detectors.h"
#include "tptio/frontend/detector.h"
#include "tptio/frontend/image_normalization.h"

namespace tptio {
namespace {

std::vector<Keypoint> bruteForceNms(std::vector<Keypoint> c, int w, int h, const DetectorOptions& o,
                                    const cv::Mat& mask) {
  std::stable_sort(c.begin(), c.end(), [](const Keypoint& a, const Keypoint& b) { return a.score > b.score; });
  std::vector<Keypoint> kept;
  for (const auto& k : c) {
    if (o.max_keypoints > 0 && int(kept.size()) >= o.max_keypoints) break;
    const int x = int(k.x + 0.5f), y = int(k.y + 0.5f);
    if (x < o.border || y < o.border || x >= w - o.border || y >= h - o.border || k.score < o.threshold) continue;
    if (!mask.empty() && !mask.at<uchar>(y, x)) continue;
    bool ok = true;
    for (const auto& q : kept) {
      const int qx = int(q.x + 0.5f), qy = int(q.y + 0.5f);
      if (std::abs(qx - x) <= o.nms_radius && std::abs(qy - y) <= o.nms_radius) ok = false;
    }
    if (ok) kept.push_back(k);
  }
  return kept;
}

TEST(NmsTopK, MatchesBruteForceGreedyAndKeepsInvariants) {
  std::mt19937 g(3);
  std::uniform_real_distribution<float> ux(0, 160), uy(0, 120), us(0, 1);
  for (int trial = 0; trial < 20; ++trial) {
    std::vector<Keypoint> c(600);
    for (auto& k : c) k = {ux(g), uy(g), us(g)};
    DetectorOptions o;
    o.nms_radius = 1 + trial % 9;
    o.max_keypoints = trial % 3 == 0 ? 0 : 37 + trial;
    o.border = trial % 4;
    o.threshold = trial % 5 == 0 ? 0.3f : 0.f;
    cv::Mat mask;
    if (trial % 2) {
      mask = cv::Mat(120, 160, CV_8U, cv::Scalar(255));
      mask(cv::Rect(40, 30, 50, 40)).setTo(0);
    }
    const auto got = nmsTopK(c, 160, 120, o, mask);
    const auto want = bruteForceNms(c, 160, 120, o, mask);
    ASSERT_EQ(got.size(), want.size()) << "trial " << trial;
    for (size_t i = 0; i < got.size(); ++i) {
      EXPECT_EQ(got[i].x, want[i].x);
      EXPECT_EQ(got[i].y, want[i].y);
      if (i) {
        EXPECT_GE(got[i - 1].score, got[i].score) << "best first";
      }
    }
    if (o.max_keypoints > 0) {
      EXPECT_LE(int(got.size()), o.max_keypoints);
    }
    for (size_t i = 0; i < got.size(); ++i)
      for (size_t j = i + 1; j < got.size(); ++j)
        EXPECT_TRUE(std::abs(int(got[i].x + .5f) - int(got[j].x + .5f)) > o.nms_radius ||
                    std::abs(int(got[i].y + .5f) - int(got[j].y + .5f)) > o.nms_radius);
  }
}

TEST(NmsTopK, EqualsTheOccupancyMapVersionWithTiesNegativeScoresAndManyCandidates) {
  // Heavy ties (8 score levels, +0 and -0 among them, negative scores) must keep the input order
  // as std::stable_sort does; 20000 candidates on a 640x512 image exercise every radix pass.
  std::mt19937 g(11);
  std::uniform_real_distribution<float> ux(-2, 642), uy(-2, 514), us(0, 1);
  std::uniform_int_distribution<int> level(0, 7);
  const float levels[8] = {-0.5f, -0.f, 0.f, 1e-4f, 0.01f, 0.2f, 0.2000001f, 0.9f};
  for (int trial = 0; trial < 12; ++trial) {
    std::vector<Keypoint> c(trial < 6 ? 20000 : 300);
    for (auto& k : c) k = {ux(g), uy(g), trial % 2 ? levels[level(g)] : us(g) - 0.1f};
    DetectorOptions o;
    o.nms_radius = trial % 5;  // 0: no suppression at all
    o.max_keypoints = trial % 3 == 0 ? 0 : 500;
    o.border = trial % 3;
    o.threshold = trial % 4 == 0 ? -1.f : 0.f;
    cv::Mat mask;
    if (trial % 4 == 1) {
      mask = cv::Mat(512, 640, CV_8U, cv::Scalar(255));
      mask(cv::Rect(100, 50, 300, 200)).setTo(0);
    }
    const auto got = nmsTopK(c, 640, 512, o, mask);
    const auto want = nmsTopKOccupancyMap(c, 640, 512, o, mask);
    ASSERT_EQ(got.size(), want.size()) << "trial " << trial;
    for (size_t i = 0; i < got.size(); ++i) {
      ASSERT_EQ(got[i].x, want[i].x) << "trial " << trial << " rank " << i;
      ASSERT_EQ(got[i].y, want[i].y) << "trial " << trial << " rank " << i;
      ASSERT_EQ(got[i].score, want[i].score) << "trial " << trial << " rank " << i;
    }
    if (c.size() <= 300 && o.nms_radius > 0) {  // the brute force blocks the same pixel at radius 0
      const auto brute = bruteForceNms(c, 640, 512, o, mask);
      ASSERT_EQ(got.size(), brute.size());
      for (size_t i = 0; i < got.size(); ++i) EXPECT_TRUE(got[i].x == brute[i].x && got[i].y == brute[i].y);
    }
  }
}

TEST(NmsTopK, TopKReturnsTheBestIsolatedPoints) {
  std::vector<Keypoint> c{{10, 10, 0.1f}, {50, 50, 0.9f}, {52, 51, 0.95f}, {90, 20, 0.5f}, {5, 60, 0.99f}};
  DetectorOptions o;
  o.nms_radius = 4;
  o.border = 8;
  o.max_keypoints = 2;
  const auto k = nmsTopK(c, 100, 100, o);
  ASSERT_EQ(k.size(), 2u);  // (5,60) is in the border, (50,50) suppressed by (52,51)
  EXPECT_EQ(k[0].x, 52);
  EXPECT_EQ(k[1].x, 90);
}

TEST(ImageNormalization, PercentilesAreLowerNearestRankAndClipped) {
  std::mt19937 g(5);
  std::uniform_int_distribution<int> u(6000, 8000);
  cv::Mat im(37, 53, CV_16U);
  for (int y = 0; y < im.rows; ++y)
    for (int x = 0; x < im.cols; ++x) im.at<uint16_t>(y, x) = uint16_t(u(g));
  std::vector<uint16_t> v(im.begin<uint16_t>(), im.end<uint16_t>());
  std::sort(v.begin(), v.end());
  const size_t n = v.size();
  const auto b = robustPercentiles(im);
  EXPECT_EQ(b.lo, v[size_t(std::floor(0.01 * (n - 1)))]);
  EXPECT_EQ(b.hi, v[size_t(std::floor(0.99 * (n - 1)))]);
  const cv::Mat f = normalizeForNetwork(im);
  ASSERT_EQ(f.type(), CV_32FC1);
  for (int y = 0; y < im.rows; ++y)
    for (int x = 0; x < im.cols; ++x) {
      const float want = std::clamp((float(im.at<uint16_t>(y, x)) - float(b.lo)) * float(1.0 / (b.hi - b.lo)), 0.f, 1.f);
      ASSERT_EQ(f.at<float>(y, x), want);
    }
  const cv::Mat e = to8BitStretch(im);
  ASSERT_EQ(e.type(), CV_8UC1);
  double mn, mx;
  cv::minMaxLoc(e, &mn, &mx);
  EXPECT_EQ(mn, 0);
  EXPECT_EQ(mx, 255);
  // constant image: no division by zero
  cv::Mat flat(8, 8, CV_16U, cv::Scalar(7000));
  cv::minMaxLoc(normalizeForNetwork(flat), &mn, &mx);
  EXPECT_EQ(mx, 0);
  EXPECT_THROW(normalizeForNetwork(cv::Mat(4, 4, CV_64F)), InputError);
  // Float counts (the frontend's corrected level 0): the percentiles of their 16-bit rounding,
  // the values themselves unrounded.
  cv::Mat fc(im.size(), CV_32F);
  cv::randu(fc, -20.0, 65560.0);  // some to clip
  fc.at<float>(0, 0) = 7000.5f;   // a tie: rounds to even
  cv::Mat r16;
  fc.convertTo(r16, CV_16U);  // saturate_cast: nearest (even on ties), clipped
  const auto bf = robustPercentiles(fc), b16 = robustPercentiles(r16);
  EXPECT_EQ(bf.lo, b16.lo);
  EXPECT_EQ(bf.hi, b16.hi);
  const cv::Mat nf = normalizeForNetwork(fc);
  for (int y = 0; y < fc.rows; ++y)
    for (int x = 0; x < fc.cols; ++x) {
      const float want = std::clamp((fc.at<float>(y, x) - float(bf.lo)) * float(1.0 / (bf.hi - bf.lo)), 0.f, 1.f);
      ASSERT_EQ(nf.at<float>(y, x), want);
    }
}

/// Low-contrast 16-bit image with squares (4 corners each) on a smooth gradient, blurred.
cv::Mat cornerImage(std::vector<cv::Point2f>& corners) {
  cv::Mat f(240, 320, CV_32F);
  for (int y = 0; y < f.rows; ++y)
    for (int x = 0; x < f.cols; ++x) f.at<float>(y, x) = 7000.f + 0.2f * x + 0.1f * y;
  int k = 0;
  for (int gy = 0; gy < 3; ++gy)
    for (int gx = 0; gx < 4; ++gx, ++k) {
      const int x0 = 30 + gx * 75, y0 = 30 + gy * 70, s = 36;
      f(cv::Rect(x0, y0, s, s)) += (k % 2 ? 150.f : -150.f);
      for (auto p : {cv::Point2f(x0 - 0.5f, y0 - 0.5f), cv::Point2f(x0 + s - 0.5f, y0 - 0.5f),
                     cv::Point2f(x0 - 0.5f, y0 + s - 0.5f), cv::Point2f(x0 + s - 0.5f, y0 + s - 0.5f)})
        corners.push_back(p);
    }
  cv::GaussianBlur(f, f, cv::Size(0, 0), 1.0);
  cv::Mat im;
  f.convertTo(im, CV_16U);
  return im;
}

TEST(BaselineDetectors, LandOnTheCornersOfASyntheticImage) {
  std::vector<cv::Point2f> corners;
  const cv::Mat im = cornerImage(corners);
  for (const std::string name : {"harris", "gftt", "fast", "orb"}) {
    auto det = makeBaselineDetector(name);
    DetectorOptions o;
    o.max_keypoints = int(corners.size());
    o.nms_radius = 8;
    const auto k = det->detect(im, cv::Mat(), o);
    ASSERT_FALSE(k.empty()) << name;
    const double tol = 3.0;
    int found = 0, on_corner = 0;
    for (const auto& c : corners) {
      double best = 1e9;
      for (const auto& p : k) best = std::min(best, double(std::hypot(p.x - c.x, p.y - c.y)));
      found += best <= tol;
    }
    for (const auto& p : k) {
      double best = 1e9;
      for (const auto& c : corners) best = std::min(best, double(std::hypot(p.x - c.x, p.y - c.y)));
      on_corner += best <= tol;
    }
    const double recall = double(found) / corners.size(), precision = double(on_corner) / k.size();
    EXPECT_GE(recall, 0.9) << name;
    EXPECT_GE(precision, 0.9) << name;
  }
  EXPECT_THROW(makeBaselineDetector("surf"), std::invalid_argument);
  auto det = makeBaselineDetector("gftt");
  EXPECT_THROW(det->detect(cv::Mat(10, 10, CV_32F), cv::Mat(), DetectorOptions{}), InputError);
}

TEST(BaselineDetectors, SiftLandsOnTheCentresOfBlobs) {
  // SIFT is a blob (DoG extremum) detector, so its synthetic ground truth is blob centres.
  cv::Mat f(240, 320, CV_32F, cv::Scalar(7000));
  std::vector<cv::Point2f> centres;
  for (int gy = 0; gy < 3; ++gy)
    for (int gx = 0; gx < 4; ++gx) {
      const cv::Point2f c(40.f + gx * 80.f, 40.f + gy * 80.f);
      centres.push_back(c);
      for (int y = 0; y < f.rows; ++y)
        for (int x = 0; x < f.cols; ++x) {
          const float d2 = (x - c.x) * (x - c.x) + (y - c.y) * (y - c.y);
          f.at<float>(y, x) += 200.f * std::exp(-d2 / (2 * 4.f * 4.f));
        }
    }
  cv::Mat im;
  f.convertTo(im, CV_16U);
  DetectorOptions o;
  o.max_keypoints = int(centres.size());
  const auto k = makeBaselineDetector("sift")->detect(im, cv::Mat(), o);
  ASSERT_EQ(k.size(), centres.size());
  for (const auto& c : centres) {
    double best = 1e9;
    for (const auto& p : k) best = std::min(best, double(std::hypot(p.x - c.x, p.y - c.y)));
    EXPECT_LE(best, 1.5) << c;
  }
}

TEST(BaselineDetectors, RespectMaskAndEightBitInput) {
  std::vector<cv::Point2f> corners;
  const cv::Mat im = cornerImage(corners);
  cv::Mat mask(im.size(), CV_8U, cv::Scalar(0));
  mask(cv::Rect(0, 0, 160, 240)).setTo(255);
  auto det = makeBaselineDetector("harris");
  DetectorOptions o;
  o.max_keypoints = 100;
  for (const auto& p : det->detect(im, mask, o)) EXPECT_LT(p.x, 160.f);
  const auto k8 = det->detect(to8BitStretch(im), cv::Mat(), o);
  EXPECT_GE(k8.size(), corners.size() * 9 / 10);
}

}  // namespace
}  // namespace tptio
