#include "tptio/frontend/shi_tomasi.h"

#include <algorithm>
#include <cmath>
#include <opencv2/imgproc.hpp>

namespace tptio {
namespace {

/// The q-th percentile of m (CV_32FC1), from every 4th pixel of every 4th row (enough for a
/// percentile of a 640x512 map and 16x cheaper than all of them).
float percentile(const cv::Mat& m, double q, std::vector<float>* sample) {
  sample->clear();
  for (int y = 0; y < m.rows; y += 4) {
    const float* r = m.ptr<float>(y);
    for (int x = 0; x < m.cols; x += 4) sample->push_back(r[x]);
  }
  if (sample->empty()) return 0.f;
  const auto k = static_cast<std::size_t>(std::clamp(q / 100.0, 0.0, 1.0) * (sample->size() - 1));
  std::nth_element(sample->begin(), sample->begin() + static_cast<std::ptrdiff_t>(k), sample->end());
  return (*sample)[k];
}

}  // namespace

void ShiTomasiDetector::noiseAwareResponse() {
  if (config_.presmooth_sigma > 0)
    cv::GaussianBlur(f_, smooth_, cv::Size(), config_.presmooth_sigma, config_.presmooth_sigma,
                     cv::BORDER_REFLECT_101);
  else
    smooth_ = f_;
  cv::Sobel(smooth_, ix_, CV_32F, 1, 0, config_.sobel_size, 1.0, 0.0, cv::BORDER_REFLECT_101);
  cv::Sobel(smooth_, iy_, CV_32F, 0, 1, config_.sobel_size, 1.0, 0.0, cv::BORDER_REFLECT_101);
  cv::multiply(ix_, ix_, ixx_);
  cv::multiply(ix_, iy_, ixy_);
  cv::multiply(iy_, iy_, iyy_);
  const cv::Size block(config_.block_size, config_.block_size);
  cv::boxFilter(ixx_, ixx_, -1, block, cv::Point(-1, -1), false, cv::BORDER_REFLECT_101);
  cv::boxFilter(ixy_, ixy_, -1, block, cv::Point(-1, -1), false, cv::BORDER_REFLECT_101);
  cv::boxFilter(iyy_, iyy_, -1, block, cv::Point(-1, -1), false, cv::BORDER_REFLECT_101);
  const float nx = percentile(ixx_, config_.noise_percentile, &sample_);
  const float ny = percentile(iyy_, config_.noise_percentile, &sample_);
  noise_energy_ = 0.5 * (static_cast<double>(nx) + ny);
  response_.create(f_.size(), CV_32F);
  for (int y = 0; y < f_.rows; ++y) {
    const float* a = ixx_.ptr<float>(y);
    const float* b = ixy_.ptr<float>(y);
    const float* c = iyy_.ptr<float>(y);
    float* r = response_.ptr<float>(y);
    for (int x = 0; x < f_.cols; ++x) {
      const float a2 = a[x] - nx, c2 = c[x] - ny, h = 0.5f * (a2 - c2);
      r[x] = 0.5f * (a2 + c2) - std::sqrt(h * h + b[x] * b[x]);
    }
  }
}

std::vector<Keypoint> ShiTomasiDetector::detect(const cv::Mat& image, const cv::Mat& mask,
                                                const DetectorOptions& opts) {
  if (image.empty()) return {};
  image.convertTo(f_, CV_32F);
  const bool noise_aware = config_.noise_aware;
  if (noise_aware) {
    noiseAwareResponse();
  } else {
    noise_energy_ = 0;
    cv::cornerMinEigenVal(f_, response_, config_.block_size, config_.sobel_size, cv::BORDER_REFLECT_101);
  }
  double max_response = 0;
  cv::minMaxLoc(response_, nullptr, &max_response);
  if (!(max_response > 0)) return {};
  float floor = static_cast<float>(config_.quality_level * max_response);
  if (config_.median_ratio > 0)
    floor = std::max(floor, static_cast<float>(config_.median_ratio) * percentile(response_, 50.0, &sample_));
  if (noise_aware && config_.min_snr > 0)
    floor = std::max(floor, static_cast<float>(config_.min_snr * noise_energy_));
  // A noise-free constant or synthetic image has zero noise energy: then any positive response
  // is structure, and the relative quality floor alone applies.
  floor = std::max(floor, std::nextafter(0.f, 1.f));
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
