#pragma once
// Float image pyramid for the radiometric KLT tracker.
//
// Level 0 is the input converted to float without any rescaling (16-bit counts stay counts:
// no 8-bit view is ever made). Each coarser level is cv::pyrDown's filter of the one below (5x5
// binomial, then every second pixel; pyrDown32f), so pixel x of level l sits at pixel 2^l x of level 0:
// x_l = x_0 / 2^l. (This differs from CameraModel::scaled's half-pixel convention on purpose;
// the tracker only converts positions with levelScale().)
#include <opencv2/core.hpp>
#include <vector>

namespace tptio {

/// cv::pyrDown on a CV_32FC1 image (the 5x5 binomial [1 4 6 4 1]^2 / 256, BORDER_REFLECT_101,
/// every second pixel: ((cols + 1) / 2) x ((rows + 1) / 2)), on the calling thread: AVX2 where
/// the CPU has it and the image is at least 16 x 4, else cv::pyrDown itself. Equal to it up to
/// float rounding. (cv::pyrDown runs on OpenCV's thread pool; in `tptio run` the other core is
/// busy decoding the next frame, and its three levels took 0.31-0.51 ms; these take 0.12 ms.)
void pyrDown32f(const cv::Mat& src, cv::Mat& dst, std::vector<float>* scratch = nullptr);

class ImagePyramid {
 public:
  /// image: CV_16UC1, CV_8UC1 or CV_32FC1. Buffers are reused between calls of the same size.
  /// smooth: level 0 is the input smoothed by the 3x3 binomial (see smoothBase).
  void build(const cv::Mat& image, int levels, bool smooth = false);
  /// Level 0 <- image (types as build()), without the coarser levels (buildFromBase()).
  void setBase(const cv::Mat& image);
  /// Level 0 for the caller to write (CV_32FC1 counts, e.g. FpnCorrector::correctToFloat), then
  /// buildFromBase() makes the coarser levels from it.
  cv::Mat& base();
  void buildFromBase(int levels);
  /// Level 0 <- the separable binomial [1 2 1] / 4 of it (replicated border). Scene content
  /// above the Nyquist frequency aliases on the pixel grid and does not move with the scene, so
  /// no sub-pixel alignment of raw pixels is exact; the binomial takes out most of the band where
  /// that content sits (and white noise keeps 0.375 of its std).
  void smoothBase();
  int levels() const { return num_levels_; }
  /// CV_32FC1, continuous.
  const cv::Mat& level(int l) const { return levels_[l]; }
  static float levelScale(int l) { return 1.0f / static_cast<float>(1 << l); }

 private:
  std::vector<cv::Mat> levels_;
  cv::Mat scratch_;
  std::vector<float> row_scratch_;
  int num_levels_ = 0;
};

/// Bilinear sample of a CV_32FC1 image; the caller guarantees 0 <= x < cols-1, 0 <= y < rows-1.
inline float sampleBilinear(const float* data, int stride, float x, float y) {
  const int ix = static_cast<int>(x), iy = static_cast<int>(y);
  const float fx = x - static_cast<float>(ix), fy = y - static_cast<float>(iy);
  const float* p = data + static_cast<long>(iy) * stride + ix;
  const float top = p[0] + fx * (p[1] - p[0]);
  const float bottom = p[stride] + fx * (p[stride + 1] - p[stride]);
  return top + fy * (bottom - top);
}

}  // namespace tptio
