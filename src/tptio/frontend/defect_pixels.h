#pragma once
// Defective (dead / stuck / flickering) pixel correction. Microbolometer arrays have isolated
// pixels far from their neighbours; they are pinned to the sensor, so a detector loves them
// (the strongest "corners" of the image) and a patch containing one is dragged toward zero
// motion. A pixel that differs from the median of its 3x3 neighbourhood by more than
// k_sigma robust noise sigmas (and at least min_counts) is replaced by that median; all other
// pixels keep their raw 16-bit value.
#include <opencv2/core.hpp>

#include "tptio/core/worker_pool.h"

namespace tptio {

struct DefectPixelConfig {
  bool enabled = true;
  double k_sigma = 10.0;     ///< threshold in robust sigmas of (I - median3x3)
  double min_counts = 100.0; ///< ... and never below this many counts (dead pixels sit thousands off)
  /// 16-bit images on AVX2 CPUs: a pass that computes medians only where a pixel's direct
  /// neighbours allow a replacement (the same output; false: cv::medianBlur and a replacement pass).
  bool simd = true;
};

/// in: CV_16UC1 / CV_8UC1. out: same type (may not alias `in`). Returns the number of pixels replaced.
/// pool: the replacement runs in row bands on its threads (same output; the median on the whole image).
int correctDefectivePixels(const cv::Mat& in, cv::Mat& out, const DefectPixelConfig& config, cv::Mat* scratch = nullptr,
                           WorkerPool* pool = nullptr);

}  // namespace tptio
