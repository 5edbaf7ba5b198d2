// ThermalPoint inference: the committed model reproduces the committed reference output
// (normalization and logits), the post-processing (softmax, dustbin, depth-to-space) against a
// hand-built case, detection on a synthetic corner image, half resolution, bad input.
#include <gtest/gtest.h>

#include <cmath>
#include <cstdint>
#include <fstream>

#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

#include "tptio/core/error.h"
#include "tptio/frontend/detector_factory.h"
#include "tptio/frontend/image_normalization.h"
#include "tptio/frontend/thermalpoint.h"

namespace tptio {
namespace {

const std::string kModels = std::string(TPTIO_SOURCE_DIR) + "/models/";

/// training/thermalpoint/export.py write_tensor(): "TPT1", int32 ndim, int32 dims, float32 data.
cv::Mat readTensor(const std::string& path) {
  std::ifstream f(path, std::ios::binary);
  if (!f) throw std::runtime_error("cannot open " + path);
  char magic[4];
  f.read(magic, 4);
  if (std::string(magic, 4) != "TPT1") throw std::runtime_error("bad magic in " + path);
  int32_t nd = 0;
  f.read(reinterpret_cast<char*>(&nd), 4);
  std::vector<int> dims(nd);
  for (auto& d : dims) {
    int32_t v;
    f.read(reinterpret_cast<char*>(&v), 4);
    d = v;
  }
  cv::Mat m(nd, dims.data(), CV_32F);
  f.read(reinterpret_cast<char*>(m.data), std::streamsize(m.total() * sizeof(float)));
  if (!f) throw std::runtime_error("truncated " + path);
  return m;
}

ThermalPointConfig modelConfig() {
  ThermalPointConfig c;
  c.model_path = kModels + "thermalpoint.onnx";
  c.threads = 1;
  return c;
}

TEST(ThermalPoint, ReproducesTheCommittedReferenceOutput) {
  const cv::Mat input = cv::imread(kModels + "thermalpoint_ref_input.png", cv::IMREAD_UNCHANGED);
  ASSERT_FALSE(input.empty());
  ASSERT_EQ(input.type(), CV_16UC1);
  const cv::Mat ref_norm = readTensor(kModels + "thermalpoint_ref_normalized.bin");
  const cv::Mat ref_logits = readTensor(kModels + "thermalpoint_ref_logits.bin");
  const cv::Mat norm = normalizeForNetwork(input);
  ASSERT_EQ(ref_norm.dims, 2);
  ASSERT_EQ(ref_norm.size[0], norm.rows);
  ASSERT_EQ(ref_norm.size[1], norm.cols);
  EXPECT_LE(cv::norm(norm, ref_norm.reshape(1, norm.rows), cv::NORM_INF), 1e-6) << "normalization differs from Python";

  ThermalPointDetector det(modelConfig());
  const cv::Mat logits = det.logits(norm);
  ASSERT_EQ(logits.dims, 3);
  ASSERT_EQ(ref_logits.dims, 3);
  for (int i = 0; i < 3; ++i) ASSERT_EQ(logits.size[i], ref_logits.size[i]);
  double max_diff = 0;
  const float* a = logits.ptr<float>();
  const float* b = ref_logits.ptr<float>();
  for (size_t i = 0; i < logits.total(); ++i) max_diff = std::max(max_diff, double(std::abs(a[i] - b[i])));
  EXPECT_LE(max_diff, 1e-4);
}

TEST(ThermalPoint, CellSoftmaxDustbinAndDepthToSpace) {
  const int sz[3] = {65, 2, 3};
  cv::Mat logits(3, sz, CV_32F, cv::Scalar(0));
  auto at = [&](int k, int y, int x) -> float& { return logits.ptr<float>()[(k * 2 + y) * 3 + x]; };
  at(64, 0, 0) = 10.f;  // cell (0,0): almost everything in the dustbin
  at(19, 1, 2) = 5.f;   // cell (1,2): channel 19 = pixel row 2, col 3 of the cell
  const cv::Mat h = cellLogitsToHeatmap(logits);
  ASSERT_EQ(h.rows, 16);
  ASSERT_EQ(h.cols, 24);
  const double e10 = std::exp(10.0), e5 = std::exp(5.0);
  EXPECT_NEAR(h.at<float>(3, 5), 1.0 / (64 + e10), 1e-7);
  EXPECT_NEAR(h.at<float>(8 + 2, 16 + 3), e5 / (e5 + 64), 1e-6);
  EXPECT_NEAR(h.at<float>(8 + 3, 16 + 2), 1.0 / (e5 + 64), 1e-7);
  // each cell's 64 pixels + dustbin sum to one: the pixels of cell (0,1) sum to 64/65
  EXPECT_NEAR(cv::sum(h(cv::Rect(8, 0, 8, 8)))[0], 64.0 / 65.0, 1e-5);
}

/// 12 low-contrast squares (+-150 counts, 36 px) on a gradient, blurred, 16-bit; their corners
/// (pixel centres at integers).
cv::Mat squaresOnGradient(int w, int h, std::vector<cv::Point2f>* corners) {
  cv::Mat f(h, w, CV_32F);
  for (int y = 0; y < f.rows; ++y)
    for (int x = 0; x < f.cols; ++x) f.at<float>(y, x) = 7000.f + 0.2f * x + 0.1f * y;
  corners->clear();
  for (int gy = 0; gy < 3; ++gy)
    for (int gx = 0; gx < 4; ++gx) {
      const int x0 = 30 + gx * 75, y0 = 30 + gy * 70, s = 36;
      f(cv::Rect(x0, y0, s, s)) += ((gx + gy) % 2 ? 150.f : -150.f);
      for (auto p : {cv::Point2f(x0 - .5f, y0 - .5f), cv::Point2f(x0 + s - .5f, y0 - .5f),
                     cv::Point2f(x0 - .5f, y0 + s - .5f), cv::Point2f(x0 + s - .5f, y0 + s - .5f)})
        corners->push_back(p);
    }
  cv::GaussianBlur(f, f, cv::Size(0, 0), 1.0);
  cv::Mat im;
  f.convertTo(im, CV_16U);
  return im;
}

TEST(ThermalPoint, DetectsOnAnySizeWithHalfResolutionAndLandsOnCorners) {
  // Low-contrast squares on a gradient (like tests of the baselines), odd size: padding path.
  std::vector<cv::Point2f> corners;
  const cv::Mat im = squaresOnGradient(325, 243, &corners);

  for (bool half : {false, true}) {
    ThermalPointConfig c = modelConfig();
    c.half_resolution = half;
    ThermalPointDetector det(c);
    DetectorOptions o;
    o.max_keypoints = int(corners.size());
    o.nms_radius = 8;
    const auto k = det.detect(im, cv::Mat(), o);
    ASSERT_FALSE(k.empty());
    int found = 0;
    for (const auto& cpt : corners) {
      double best = 1e9;
      for (const auto& p : k) best = std::min(best, double(std::hypot(p.x - cpt.x, p.y - cpt.y)));
      found += best <= (half ? 4.0 : 3.0);
    }
    for (size_t i = 1; i < k.size(); ++i) EXPECT_GE(k[i - 1].score, k[i].score);
    for (const auto& p : k) {
      EXPECT_GE(p.x, 0.f);
      EXPECT_LT(p.x, float(im.cols));
      EXPECT_GE(p.y, 0.f);
      EXPECT_LT(p.y, float(im.rows));
      EXPECT_GE(p.score, 0.f);
      EXPECT_LE(p.score, 1.f);
    }
    EXPECT_GE(double(found) / corners.size(), 0.8) << (half ? "half resolution" : "full resolution");
  }
  // 8-bit input works through the same normalization
  ThermalPointDetector det(modelConfig());
  EXPECT_FALSE(det.detect(to8BitStretch(im), cv::Mat(), DetectorOptions{}).empty());
  // Float counts (the frontend's float level 0, Detector::takesFloat): the keypoints of their
  // 16-bit rounding, the scores within the normalization's half-count difference.
  ASSERT_TRUE(det.takesFloat());
  cv::Mat counts;
  im.convertTo(counts, CV_32F);
  counts += 0.3;  // sub-count offsets the 16-bit copy would round away
  DetectorOptions o;
  o.max_keypoints = 40;
  const auto k16 = det.detect(im, cv::Mat(), o), kf = det.detect(counts, cv::Mat(), o);
  ASSERT_EQ(k16.size(), kf.size());
  int same = 0;  // the same point, with nearly the same score (the order of near ties may swap)
  for (const auto& a : kf)
    for (const auto& b : k16)
      if (std::abs(a.x - b.x) < 0.05f && std::abs(a.y - b.y) < 0.05f) {
        ++same;
        EXPECT_NEAR(a.score, b.score, 0.02);
      }
  EXPECT_GE(same, int(k16.size()) - 2);
}

TEST(ThermalPoint, PeakCentringMakesKeypointsMoreRepeatableUnderAWarp) {
  // subpixel_iterations: each kept point moves to the centre of its probability peak. The
  // network's peaks are ~3 px wide and change shape when the view rotates and scales; their
  // brightest pixel moves within them, their centre less. A textured image (blobs and ridges,
  // the look of a thermal scene) and its warp by a rotation + scale, each with its own noise:
  // the share of points with a warped partner within 1.5 px grows (0.239 -> 0.280 with the
  // committed model). On squares, the points stay
  // within a pixel of the corners.
  const int w = 320, h = 240;
  cv::Mat f(h, w, CV_32F);
  cv::RNG(5).fill(f, cv::RNG::NORMAL, 0, 400);
  cv::GaussianBlur(f, f, cv::Size(0, 0), 2.5);
  f += 7000;
  const cv::Mat H = cv::getRotationMatrix2D(cv::Point2f(w / 2.f, h / 2.f), 12.0, 1.12);
  cv::Mat g;
  cv::warpAffine(f, g, H, f.size(), cv::INTER_CUBIC, cv::BORDER_REFLECT);
  auto noisy = [&](const cv::Mat& x, int seed) {
    cv::Mat n(h, w, CV_32F), im;
    cv::RNG(seed).fill(n, cv::RNG::NORMAL, 0, 4);
    cv::Mat(x + n).convertTo(im, CV_16U);
    return im;
  };
  const cv::Mat a = noisy(f, 1), b = noisy(g, 2);
  auto detect = [&](int iterations, const cv::Mat& im) {
    ThermalPointConfig c = modelConfig();
    c.subpixel_iterations = iterations;
    ThermalPointDetector det(c);
    DetectorOptions o;
    o.max_keypoints = 300;
    o.nms_radius = 8;
    o.border = 16;
    return det.detect(im, cv::Mat(), o);
  };
  double rep[2] = {0, 0};
  for (int m = 0; m < 2; ++m) {
    const auto ka = detect(m ? 3 : 0, a), kb = detect(m ? 3 : 0, b);
    ASSERT_GE(ka.size(), 50u);
    int n = 0, good = 0;
    for (const auto& p : ka) {
      const cv::Point2f q(float(H.at<double>(0, 0) * p.x + H.at<double>(0, 1) * p.y + H.at<double>(0, 2)),
                          float(H.at<double>(1, 0) * p.x + H.at<double>(1, 1) * p.y + H.at<double>(1, 2)));
      if (q.x < 16 || q.y < 16 || q.x >= w - 16 || q.y >= h - 16) continue;
      double best = 1e9;
      for (const auto& o : kb) best = std::min(best, double(std::hypot(o.x - q.x, o.y - q.y)));
      ++n;
      good += best <= 1.5;
    }
    rep[m] = double(good) / std::max(1, n);
  }
  EXPECT_GT(rep[1], rep[0] + 0.03) << "repeated within 1.5 px: brightest pixel " << rep[0] << ", peak centre " << rep[1];

  // squares: the centred points stay on the corners
  std::vector<cv::Point2f> corners;
  const cv::Mat sq16 = squaresOnGradient(w, h, &corners);
  const auto k = detect(3, sq16);
  int found = 0;
  double err = 0;
  for (const auto& cpt : corners) {
    double best = 1e9;
    for (const auto& p : k) best = std::min(best, double(std::hypot(p.x - cpt.x, p.y - cpt.y)));
    if (best <= 3.0) {
      ++found;
      err += best;
    }
  }
  EXPECT_GE(found, 40);
  EXPECT_LT(err / std::max(1, found), 1.0);
}

/// Real 16-bit frames when ../shared is present, else none (the synthetic image still runs).
std::vector<cv::Mat> sharedFrames(int n) {
  std::vector<cv::Mat> out;
  const std::string dir = std::string(TPTIO_SOURCE_DIR) + "/../shared/data/flir_adas_16bit/";
  for (const char* name : {"FLIR_00004.tiff", "FLIR_00010.tiff", "FLIR_00013.tiff"}) {
    if (int(out.size()) >= n) break;
    cv::Mat im = cv::imread(dir + name, cv::IMREAD_UNCHANGED);
    if (!im.empty() && im.type() == CV_16UC1) out.push_back(im);
  }
  return out;
}

TEST(ThermalPoint, SparseDecoderGivesTheKeypointsOfTheDensePostProcessing) {
  // The fast path (cells skipped by the probability bound, the top-k threshold ladder, sparse
  // NMS) against the previous dense heatmap + occupancy-map NMS: the same keypoints, bit for
  // bit, in the same order.
  std::vector<cv::Mat> images;
  {
    cv::Mat f(243, 325, CV_32F);
    cv::RNG rng(4);
    rng.fill(f, cv::RNG::UNIFORM, 6500, 7500);
    cv::GaussianBlur(f, f, cv::Size(0, 0), 2.5);
    cv::Mat im;
    f.convertTo(im, CV_16U);
    images.push_back(im);
  }
  for (const auto& im : sharedFrames(2)) {
    images.push_back(im);
    cv::Mat small;
    cv::resize(im, small, cv::Size(320, 240), 0, 0, cv::INTER_AREA);
    images.push_back(small);
  }
  int compared = 0, shortcut = 0;
  for (bool half : {false, true}) {
    for (float cand_thr : {0.f, 1e-4f, 0.01f}) {
      ThermalPointConfig c = modelConfig();
      c.half_resolution = half;
      c.candidate_threshold = cand_thr;
      c.split_stem = false;  // the whole graph in cv::dnn, as the reference: bit-identical logits
      ThermalPointDetector fast(c);
      c.reference_postprocess = true;
      ThermalPointDetector ref(c);
      for (const auto& im : images) {
        cv::Mat mask(im.size(), CV_8U, cv::Scalar(255));
        mask(cv::Rect(im.cols / 4, im.rows / 3, im.cols / 3, im.rows / 4)).setTo(0);
        for (float thr : {0.f, 0.05f, 0.5f}) {
          DetectorOptions o;
          o.threshold = thr;
          o.max_keypoints = thr == 0.f ? 500 : 0;
          o.nms_radius = thr == 0.05f ? 4 : 8;
          o.border = 4;
          const cv::Mat m = thr == 0.05f ? mask : cv::Mat();
          const auto a = fast.detect(im, m, o), b = ref.detect(im, m, o);
          ASSERT_EQ(a.size(), b.size()) << im.size() << " half " << half << " thr " << thr << " cand " << cand_thr;
          for (size_t i = 0; i < a.size(); ++i) {
            ASSERT_EQ(a[i].x, b[i].x) << i;
            ASSERT_EQ(a[i].y, b[i].y) << i;
            ASSERT_EQ(a[i].score, b[i].score) << i;
          }
          if (thr == 0.5f) {
            EXPECT_LT(fast.lastTimings().cells_decoded, fast.lastTimings().cells) << "the bound skips cells";
          }
          // with top-k the fast path may stop at a higher threshold of its ladder (fewer candidates)
          if (o.max_keypoints > 0) {
            EXPECT_LE(fast.lastTimings().candidates, ref.lastTimings().candidates);
            shortcut += fast.lastTimings().candidates < ref.lastTimings().candidates;
          } else {
            EXPECT_EQ(fast.lastTimings().candidates, ref.lastTimings().candidates);
          }
          ++compared;
        }
      }
    }
  }
  EXPECT_GE(compared, 18);
  EXPECT_GT(shortcut, 0) << "the top-k threshold ladder was exercised";
}

TEST(ThermalPoint, StemInCppGivesTheLogitsAndKeypointsOfTheWholeGraph) {
  // split_stem: the first convolution in C++, the rest rebuilt from the ONNX file. Float
  // rounding differs from cv::dnn's, so logits agree to ~1e-6 and keypoints may swap places
  // only where two scores tie to that precision.
  std::vector<cv::Mat> images = sharedFrames(3);
  {
    cv::Mat f(240, 320, CV_32F);
    cv::RNG rng(9);
    rng.fill(f, cv::RNG::UNIFORM, 6500, 7500);
    cv::GaussianBlur(f, f, cv::Size(0, 0), 2.0);
    cv::Mat im;
    f.convertTo(im, CV_16U);
    images.push_back(im);
  }
  ThermalPointConfig c = modelConfig();
  ThermalPointDetector split(c);
  ASSERT_TRUE(split.stemSplit()) << "the committed model is a conv/ReLU chain";
  c.split_stem = false;
  ThermalPointDetector whole(c);
  ASSERT_FALSE(whole.stemSplit());
  size_t same = 0, total = 0;
  for (const auto& im : images) {
    cv::Mat norm = normalizeForNetwork(im);
    cv::Mat padded;
    cv::copyMakeBorder(norm, padded, 0, (8 - norm.rows % 8) % 8, 0, (8 - norm.cols % 8) % 8, cv::BORDER_REPLICATE);
    const cv::Mat la = split.logits(padded), lb = whole.logits(padded);
    ASSERT_EQ(la.total(), lb.total());
    EXPECT_LE(cv::norm(la.reshape(1, 1), lb.reshape(1, 1), cv::NORM_INF), 1e-4);
    DetectorOptions o;
    o.max_keypoints = 500;
    const auto a = split.detect(im, cv::Mat(), o), b = whole.detect(im, cv::Mat(), o);
    ASSERT_NEAR(double(a.size()), double(b.size()), 0.01 * b.size() + 1);
    for (size_t i = 0; i < std::min(a.size(), b.size()); ++i) {
      EXPECT_NEAR(a[i].score, b[i].score, 1e-5);
      // the sub-pixel refinement reads the logits: their ~1e-6 difference moves a point by ~1e-5 px
      same += std::abs(a[i].x - b[i].x) < 1e-3f && std::abs(a[i].y - b[i].y) < 1e-3f;
    }
    total += b.size();
  }
  EXPECT_GE(double(same), 0.98 * double(total)) << same << " of " << total << " at the same rank and point";
}

TEST(ThermalPoint, BadInputGivesInputError) {
  ThermalPointConfig c;
  c.model_path = kModels + "does_not_exist.onnx";
  EXPECT_THROW(ThermalPointDetector{c}, InputError);
  ThermalPointDetector det(modelConfig());
  EXPECT_THROW(det.detect(cv::Mat(16, 16, CV_64F), cv::Mat(), DetectorOptions{}), InputError);
  EXPECT_THROW(det.detect(cv::Mat(16, 16, CV_32FC3), cv::Mat(), DetectorOptions{}), InputError);
  EXPECT_THROW(det.detect(cv::Mat(), cv::Mat(), DetectorOptions{}), InputError);
  // the factory hook offers it by name
  DetectorFactoryOptions fo;
  fo.model_path = kModels + "thermalpoint.onnx";
  EXPECT_EQ(makeDetector("thermalpoint", fo)->name(), "thermalpoint");
}

}  // namespace
}  // namespace tptio
