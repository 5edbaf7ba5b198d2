#pragma once
// Synthetic 16-bit thermal-like images for the frontend tests: smooth random texture (blurred
// seeded noise at two scales) around a raw level of ~8000 counts, optional white noise.
#include <opencv2/core.hpp>
#include <opencv2/imgproc.hpp>

namespace tptio::test {

/// Float texture, mean ~8000 counts, std ~`contrast` counts.
inline cv::Mat makeTexture(int width, int height, unsigned seed, double contrast = 400.0, double fine_sigma = 2.0) {
  cv::RNG rng(seed);
  cv::Mat fine(height, width, CV_32F), coarse(height, width, CV_32F);
  rng.fill(fine, cv::RNG::NORMAL, 0.0, 1.0);
  rng.fill(coarse, cv::RNG::NORMAL, 0.0, 1.0);
  cv::GaussianBlur(fine, fine, cv::Size(0, 0), fine_sigma);
  cv::GaussianBlur(coarse, coarse, cv::Size(0, 0), 8.0);
  cv::Mat t = fine / (0.28 / fine_sigma) + coarse / 0.035;  // both ~unit std after blurring
  cv::Scalar mean, stddev;
  cv::meanStdDev(t, mean, stddev);
  t = (t - mean[0]) * (contrast / stddev[0]) + 8000.0;
  return t;
}

/// Adds white noise (sigma counts, seeded) and converts to CV_16UC1.
inline cv::Mat to16(const cv::Mat& f, double noise_sigma = 0.0, unsigned seed = 1) {
  cv::Mat g = f.clone();
  if (noise_sigma > 0) {
    cv::Mat n(f.size(), CV_32F);
    cv::RNG rng(seed);
    rng.fill(n, cv::RNG::NORMAL, 0.0, noise_sigma);
    g += n;
  }
  cv::Mat out;
  g.convertTo(out, CV_16U);
  return out;
}

/// dst(A x) = src(x) for the 2x3 affine A (float, cubic).
inline cv::Mat warp(const cv::Mat& src, const cv::Matx23d& A) {
  cv::Mat dst;
  cv::warpAffine(src, dst, cv::Mat(A), src.size(), cv::INTER_CUBIC, cv::BORDER_REFLECT_101);
  return dst;
}

inline cv::Matx23d rotationAbout(double cx, double cy, double angle_rad, double tx = 0, double ty = 0) {
  const double c = std::cos(angle_rad), s = std::sin(angle_rad);
  return cv::Matx23d(c, -s, cx - c * cx + s * cy + tx, s, c, cy - s * cx - c * cy + ty);
}

}  // namespace tptio::test
