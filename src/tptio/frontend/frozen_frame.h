#pragma once
// Detection of repeated frames. During a NUC/FFC a thermal camera keeps sending the last image
// (0.2-0.5 s). Tracking such a frame would produce zero-motion tracks while the rig moves, so
// the frontend reports it (FrameFeatures::frozen) and skips it.
#include <opencv2/core.hpp>

namespace tptio {

struct FrozenFrameConfig {
  bool enabled = true;
  /// Frozen when the mean absolute difference to the previous frame is below this fraction of the
  /// image noise (a genuinely new frame differs by about 1.1 sigma of temporal noise per pixel).
  double max_relative_difference = 0.05;
  /// ... or below this many counts (covers noise-free images: an exact repeat differs by 0).
  double max_absolute_difference = 0.01;
  int subsample = 4;  ///< compare every n-th pixel of every n-th row
};

class FrozenFrameDetector {
 public:
  explicit FrozenFrameDetector(const FrozenFrameConfig& config = {}) : config_(config) {}
  /// Compares `image` (CV_16UC1 / CV_8UC1 / CV_32FC1) with the previous image given to this
  /// function and remembers it. The first image is never frozen.
  bool update(const cv::Mat& image);
  double lastDifference() const { return last_difference_; }  ///< mean |I_k - I_k-1| (counts)
  double lastNoise() const { return last_noise_; }            ///< noise sigma estimate (counts)
  void reset() { previous_.release(); }

 private:
  FrozenFrameConfig config_;
  cv::Mat previous_, current_;  // subsampled, CV_32F (two buffers, swapped per frame)
  double last_difference_ = 0, last_noise_ = 0;
};

/// Immerkaer's fast noise estimate (sigma of white noise, in counts) from the 3x3 Laplacian
/// difference operator, evaluated on every `row_step`-th row.
double estimateNoiseSigma(const cv::Mat& image, int row_step = 4);

}  // namespace tptio
