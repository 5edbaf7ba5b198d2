#include "tptio/frontend/image_pyramid.h"

#include <opencv2/imgproc.hpp>
#include <stdexcept>
#include <string>

namespace tptio {

void ImagePyramid::build(const cv::Mat& image, int levels, bool smooth) {
  setBase(image);
  if (smooth) smoothBase();
  buildFromBase(levels);
}

void ImagePyramid::setBase(const cv::Mat& image) {
  if (image.empty() || image.channels() != 1 ||
      (image.depth() != CV_16U && image.depth() != CV_8U && image.depth() != CV_32F)) {
    throw std::invalid_argument("ImagePyramid: expected a CV_16UC1, CV_8UC1 or CV_32FC1 image, got type " +
                                std::to_string(image.type()));
  }
  image.convertTo(base(), CV_32F);
}

void ImagePyramid::smoothBase() {
  cv::Mat& b = base();
  if (b.empty()) return;
  static const cv::Mat k = (cv::Mat_<float>(1, 3) << 0.25f, 0.5f, 0.25f);
  cv::sepFilter2D(b, scratch_, CV_32F, k, k, cv::Point(-1, -1), 0, cv::BORDER_REPLICATE);
  std::swap(b, scratch_);
}

cv::Mat& ImagePyramid::base() {
  if (levels_.empty()) levels_.resize(1);
  return levels_[0];
}

void ImagePyramid::buildFromBase(int levels) {
  const cv::Mat& image = base();
  if (image.empty() || image.type() != CV_32FC1)
    throw std::invalid_argument("ImagePyramid: the base level must be CV_32FC1, got type " + std::to_string(image.type()));
  if (levels < 1) levels = 1;
  // Stop before a level gets smaller than a patch can use.
  int usable = 1;
  for (int w = image.cols, h = image.rows; usable < levels && w / 2 >= 16 && h / 2 >= 16; ++usable) {
    w /= 2;
    h /= 2;
  }
  num_levels_ = usable;
  if (static_cast<int>(levels_.size()) < num_levels_) levels_.resize(num_levels_);
  for (int l = 1; l < num_levels_; ++l) cv::pyrDown(levels_[l - 1], levels_[l]);
}

}  // namespace tptio
