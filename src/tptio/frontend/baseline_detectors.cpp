#include "tptio/frontend/baseline_detectors.h"

#include <stdexcept>

#include <opencv2/features2d.hpp>
#include <opencv2/imgproc.hpp>

#include "tptio/core/error.h"
#include "tptio/frontend/image_normalization.h"

namespace tptio {

namespace {

/// Candidates at strict-ish local maxima (3x3 dilation) above quality * max of a response map.
std::vector<Keypoint> responseMaxima(const cv::Mat& response, double quality) {
  double max_v = 0;
  cv::minMaxLoc(response, nullptr, &max_v);
  std::vector<Keypoint> out;
  if (max_v <= 0) return out;
  cv::Mat dil;
  cv::dilate(response, dil, cv::Mat());
  const float thr = static_cast<float>(quality * max_v);
  for (int y = 0; y < response.rows; ++y) {
    const float* r = response.ptr<float>(y);
    const float* d = dil.ptr<float>(y);
    for (int x = 0; x < response.cols; ++x)
      if (r[x] >= thr && r[x] > 0 && r[x] >= d[x]) out.push_back({float(x), float(y), r[x]});
  }
  return out;
}

std::vector<Keypoint> fromCv(const std::vector<cv::KeyPoint>& kps) {
  std::vector<Keypoint> out;
  out.reserve(kps.size());
  for (const auto& k : kps) out.push_back({k.pt.x, k.pt.y, k.response});
  return out;
}

}  // namespace

BaselineDetector::BaselineDetector(const BaselineDetectorConfig& config) : config_(config) {}

std::string BaselineDetector::name() const {
  switch (config_.kind) {
    case BaselineKind::Harris: return "harris";
    case BaselineKind::Gftt: return "gftt";
    case BaselineKind::Fast: return "fast";
    case BaselineKind::Orb: return "orb";
    case BaselineKind::Sift: return "sift";
  }
  return "?";
}

std::vector<Keypoint> BaselineDetector::detect(const cv::Mat& image, const cv::Mat& mask,
                                               const DetectorOptions& opts) {
  if (image.empty() || image.channels() != 1 || (image.depth() != CV_16U && image.depth() != CV_8U))
    throw InputError(name() + ": expected a CV_16UC1 or CV_8UC1 image");
  const cv::Mat img8 = to8BitStretch(image);
  std::vector<Keypoint> cand;
  switch (config_.kind) {
    case BaselineKind::Harris: {
      cv::Mat r;
      cv::cornerHarris(img8, r, config_.block_size, config_.aperture, config_.harris_k);
      cand = responseMaxima(r, config_.quality_level);
      break;
    }
    case BaselineKind::Gftt: {
      cv::Mat r;
      cv::cornerMinEigenVal(img8, r, config_.block_size, config_.aperture);
      cand = responseMaxima(r, config_.quality_level);
      break;
    }
    case BaselineKind::Fast: {
      std::vector<cv::KeyPoint> kps;
      cv::FAST(img8, kps, config_.fast_threshold, true);
      cand = fromCv(kps);
      break;
    }
    case BaselineKind::Orb: {
      auto orb = cv::ORB::create(std::max(opts.max_keypoints, 1) * 10, 1.2f, config_.orb_levels, 15, 0, 2,
                                 cv::ORB::HARRIS_SCORE, 31, config_.orb_fast_threshold);
      std::vector<cv::KeyPoint> kps;
      orb->detect(img8, kps);
      cand = fromCv(kps);
      break;
    }
    case BaselineKind::Sift: {
      auto sift = cv::SIFT::create(0, 3, config_.sift_contrast);
      std::vector<cv::KeyPoint> kps;
      sift->detect(img8, kps);
      cand = fromCv(kps);
      break;
    }
  }
  return nmsTopK(std::move(cand), image.cols, image.rows, opts, mask);
}

std::vector<std::string> baselineDetectorNames() { return {"harris", "gftt", "fast", "orb", "sift"}; }

std::unique_ptr<Detector> makeBaselineDetector(const std::string& name) {
  BaselineDetectorConfig c;
  if (name == "harris") c.kind = BaselineKind::Harris;
  else if (name == "gftt" || name == "shi-tomasi" || name == "shitomasi") c.kind = BaselineKind::Gftt;
  else if (name == "fast") c.kind = BaselineKind::Fast;
  else if (name == "orb") c.kind = BaselineKind::Orb;
  else if (name == "sift") c.kind = BaselineKind::Sift;
  else {
    std::string known;
    for (const auto& n : baselineDetectorNames()) known += (known.empty() ? "" : ", ") + n;
    throw std::invalid_argument("unknown baseline detector '" + name + "' (known: " + known + ")");
  }
  return std::make_unique<BaselineDetector>(c);
}

}  // namespace tptio
