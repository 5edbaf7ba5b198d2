#include "tptio/frontend/frozen_frame.h"

#include <algorithm>
#include <cmath>
#include <vector>
#include <opencv2/imgproc.hpp>

namespace tptio {

namespace {

// Every s-th pixel of every s-th row, as float (the type switch outside the loops).
template <typename T>
void subsampleRows(const cv::Mat& image, int s, cv::Mat& sub) {
  for (int y = 0; y < sub.rows; ++y) {
    const T* in = image.ptr<T>(y * s);
    float* out = sub.ptr<float>(y);
    for (int x = 0; x < sub.cols; ++x) out[x] = static_cast<float>(in[x * s]);
  }
}

}  // namespace

double estimateNoiseSigma(const cv::Mat& image, int row_step) {
  if (image.rows < 3 || image.cols < 3) return 0.0;
  row_step = std::max(1, row_step);
  // Only the rows the estimate reads are converted to float (the whole frame would be a 1.3 MB
  // allocation per call at 640x512).
  const int w = image.cols * image.channels();
  std::vector<float> rows(3 * static_cast<std::size_t>(w));
  const auto toFloat = [&](int y, float* dst) {
    cv::Mat header(1, image.cols, CV_MAKETYPE(CV_32F, image.channels()), dst);
    image.row(y).convertTo(header, CV_32F);
  };
  double sum = 0;
  long count = 0;
  for (int y = 1; y < image.rows - 1; y += row_step) {
    float* a = rows.data();
    float* b = a + w;
    float* c = b + w;
    toFloat(y - 1, a);
    toFloat(y, b);
    toFloat(y + 1, c);
    for (int x = 1; x < image.cols - 1; ++x) {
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
  current_.create(image.rows / s, image.cols / s, CV_32F);
  switch (image.depth()) {
    case CV_16U: subsampleRows<unsigned short>(image, s, current_); break;
    case CV_8U: subsampleRows<unsigned char>(image, s, current_); break;
    default: subsampleRows<float>(image, s, current_); break;
  }
  bool frozen = false;
  if (!previous_.empty() && previous_.size() == current_.size()) {
    last_difference_ = cv::norm(current_, previous_, cv::NORM_L1) / static_cast<double>(current_.total());
    last_noise_ = estimateNoiseSigma(image, 8);
    frozen = config_.enabled && (last_difference_ <= config_.max_absolute_difference ||
                                 last_difference_ < config_.max_relative_difference * last_noise_);
  }
  std::swap(previous_, current_);
  return frozen;
}

}  // namespace tptio
