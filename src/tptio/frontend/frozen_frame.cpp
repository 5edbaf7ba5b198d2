#include "tptio/frontend/frozen_frame.h"

#include <cmath>
#include <opencv2/imgproc.hpp>

namespace tptio {

double estimateNoiseSigma(const cv::Mat& image, int row_step) {
  cv::Mat f;
  image.convertTo(f, CV_32F);
  if (f.rows < 3 || f.cols < 3) return 0.0;
  row_step = std::max(1, row_step);
  double sum = 0;
  long count = 0;
  for (int y = 1; y < f.rows - 1; y += row_step) {
    const float* a = f.ptr<float>(y - 1);
    const float* b = f.ptr<float>(y);
    const float* c = f.ptr<float>(y + 1);
    for (int x = 1; x < f.cols - 1; ++x) {
      const float v = a[x - 1] - 2 * a[x] + a[x + 1] - 2 * (b[x - 1] - 2 * b[x] + b[x + 1]) + c[x - 1] -
                      2 * c[x] + c[x + 1];
      sum += std::abs(v);
      ++count;
    }
  }
  // E|N * n| = sqrt(2/pi) * sigma * ||N||_2 with ||N||_2 = 6 for this kernel.
  return count ? std::sqrt(M_PI / 2.0) * sum / (6.0 * count) : 0.0;
}

bool FrozenFrameDetector::update(const cv::Mat& image) {
  const int s = std::max(1, config_.subsample);
  cv::Mat sub(image.rows / s, image.cols / s, CV_32F);
  for (int y = 0; y < sub.rows; ++y) {
    float* out = sub.ptr<float>(y);
    for (int x = 0; x < sub.cols; ++x) {
      switch (image.depth()) {
        case CV_16U: out[x] = image.at<unsigned short>(y * s, x * s); break;
        case CV_8U: out[x] = image.at<unsigned char>(y * s, x * s); break;
        default: out[x] = image.at<float>(y * s, x * s); break;
      }
    }
  }
  bool frozen = false;
  if (!previous_.empty() && previous_.size() == sub.size()) {
    last_difference_ = cv::norm(sub, previous_, cv::NORM_L1) / static_cast<double>(sub.total());
    last_noise_ = estimateNoiseSigma(image, 8);
    frozen = config_.enabled && (last_difference_ <= config_.max_absolute_difference ||
                                 last_difference_ < config_.max_relative_difference * last_noise_);
  }
  previous_ = sub;
  return frozen;
}

}  // namespace tptio
