#include "tptio/frontend/shi_tomasi.h"

#include <opencv2/imgproc.hpp>

namespace tptio {

std::vector<Keypoint> ShiTomasiDetector::detect(const cv::Mat& image, const cv::Mat& mask,
                                                const DetectorOptions& opts) {
  if (image.empty()) return {};
  image.convertTo(f_, CV_32F);
  cv::cornerMinEigenVal(f_, response_, config_.block_size, config_.sobel_size, cv::BORDER_REFLECT_101);
  double max_response = 0;
  cv::minMaxLoc(response_, nullptr, &max_response);
  if (!(max_response > 0)) return {};
  const float floor = static_cast<float>(config_.quality_level * max_response);
  cv::dilate(response_, dilated_, cv::Mat());
  std::vector<Keypoint> candidates;
  candidates.reserve(4096);
  const int b = std::max(1, opts.border);
  for (int y = b; y < response_.rows - b; ++y) {
    const float* r = response_.ptr<float>(y);
    const float* d = dilated_.ptr<float>(y);
    const uchar* m = mask.empty() ? nullptr : mask.ptr<uchar>(y);
    for (int x = b; x < response_.cols - b; ++x) {
      if (r[x] < floor || r[x] < d[x]) continue;
      if (m && !m[x]) continue;
      candidates.push_back({static_cast<float>(x), static_cast<float>(y), r[x]});
    }
  }
  return nmsTopK(std::move(candidates), image.cols, image.rows, opts, mask);
}

}  // namespace tptio
