#pragma once
// Classical baselines behind the shared Detector interface and the shared nmsTopK, so they are
// compared with ThermalPoint like for like: Harris, Shi-Tomasi (GFTT), FAST, ORB, SIFT (OpenCV).
// All of them see the project's one 16-to-8-bit view, to8BitStretch() (image_normalization.h:
// a per-image 1st/99th percentile stretch), because the OpenCV implementations need 8-bit.
#include <memory>
#include <string>
#include <vector>

#include "tptio/frontend/detector.h"

namespace tptio {

enum class BaselineKind { Harris, Gftt, Fast, Orb, Sift };

struct BaselineDetectorConfig {
  BaselineKind kind = BaselineKind::Gftt;
  int block_size = 3;              ///< Harris / GFTT structure tensor window
  int aperture = 3;                ///< Harris / GFTT Sobel aperture
  double harris_k = 0.04;          ///< Harris k
  double quality_level = 1e-3;     ///< Harris / GFTT: candidates need this fraction of the max response
  int fast_threshold = 5;          ///< FAST intensity threshold on the 8-bit view (low: thermal contrast)
  int orb_fast_threshold = 5;      ///< ORB's FAST threshold
  int orb_levels = 1;              ///< ORB pyramid levels (1: single scale, like the others)
  double sift_contrast = 0.01;     ///< SIFT contrastThreshold (OpenCV default 0.04 finds few on thermal)
};

/// Harris / GFTT score: the corner response at local 3x3 maxima; FAST / ORB / SIFT: the
/// keypoint response of OpenCV. opts.threshold is a minimum score. Then nmsTopK.
class BaselineDetector : public Detector {
 public:
  explicit BaselineDetector(const BaselineDetectorConfig& config);
  std::string name() const override;
  std::vector<Keypoint> detect(const cv::Mat& image, const cv::Mat& mask,
                               const DetectorOptions& opts) override;
  const BaselineDetectorConfig& config() const { return config_; }

 private:
  BaselineDetectorConfig config_;
};

/// "harris", "gftt" (alias "shi-tomasi"), "fast", "orb", "sift"; throws std::invalid_argument
/// naming the known ones otherwise.
std::unique_ptr<Detector> makeBaselineDetector(const std::string& name);
std::vector<std::string> baselineDetectorNames();

}  // namespace tptio
