#pragma once
// The ONE normalization of raw thermal input for ThermalPoint, identical to
// training/thermalpoint/normalization.py, and the one 16-to-8-bit conversion used by the
// classical baselines (defined from it, so both see the same robust stretch).
#include <opencv2/core.hpp>

namespace tptio {

struct PercentileBounds {
  double lo = 0, hi = 0;
};

/// Lower nearest-rank percentiles of the raw values: lo = sorted[floor(0.01 * (N - 1))],
/// hi = sorted[floor(0.99 * (N - 1))]. image: CV_16UC1 or CV_8UC1 (exact, via a histogram), or
/// CV_32FC1 counts (the percentiles of those values rounded to 16 bit, as a 16-bit copy would hold).
PercentileBounds robustPercentiles(const cv::Mat& image, double low = 0.01, double high = 0.99);

/// Network input: CV_32FC1, out = clip((v - lo) * s, 0, 1) with s = float(1 / max(hi - lo, 1)),
/// computed in float exactly as numpy does. image: CV_16UC1 or CV_8UC1, or CV_32FC1 counts (the
/// frontend's fixed-pattern-corrected level 0: v unrounded, so within 0.5 * s of its 16-bit copy).
cv::Mat normalizeForNetwork(const cv::Mat& image);
/// The same into *out, reusing its buffer when it already has the size and type (no page
/// faults of a fresh image-sized allocation per frame).
void normalizeForNetwork(const cv::Mat& image, cv::Mat* out);

/// The project's documented 16-to-8-bit view for detectors that need 8-bit (Harris, GFTT,
/// FAST, ORB, SIFT): round(255 * normalizeForNetwork(image)), a per-image 1st/99th percentile
/// stretch. An 8-bit input is stretched the same way (same function on its values).
cv::Mat to8BitStretch(const cv::Mat& image);

}  // namespace tptio
