#pragma once
// Shi-Tomasi ("good features to track") on the float image: minimum eigenvalue of the
// structure tensor, computed on the raw 16-bit counts (no 8-bit view), then the shared
// nmsTopK. The default detector until ThermalPoint is selected.
#include "tptio/frontend/detector.h"

namespace tptio {

struct ShiTomasiConfig {
  int block_size = 5;            ///< structure tensor window (pixels)
  int sobel_size = 3;            ///< derivative aperture
  double quality_level = 0.001;  ///< candidates need at least this fraction of the best response
};

class ShiTomasiDetector : public Detector {
 public:
  explicit ShiTomasiDetector(const ShiTomasiConfig& config = {}) : config_(config) {}
  std::string name() const override { return "shi-tomasi"; }
  /// image: CV_16UC1, CV_8UC1 or CV_32FC1. Score = min eigenvalue (counts^2), local 3x3 maxima only.
  std::vector<Keypoint> detect(const cv::Mat& image, const cv::Mat& mask,
                               const DetectorOptions& opts) override;

 private:
  ShiTomasiConfig config_;
  cv::Mat f_, response_, dilated_;
};

}  // namespace tptio
