#include "tptio/frontend/image_normalization.h"

#include <algorithm>
#include <cmath>
#include <vector>

#include "tptio/core/error.h"

namespace tptio {

PercentileBounds robustPercentiles(const cv::Mat& image, double low, double high) {
  if (image.empty() || image.channels() != 1 ||
      (image.depth() != CV_16U && image.depth() != CV_8U && image.depth() != CV_32F))
    throw InputError("robustPercentiles: expected a non-empty CV_16UC1, CV_8UC1 or CV_32FC1 image");
  const int bins = image.depth() == CV_8U ? 256 : 65536;
  std::vector<size_t> hist(bins, 0);
  for (int r = 0; r < image.rows; ++r) {
    if (image.depth() == CV_16U) {
      const auto* p = image.ptr<uint16_t>(r);
      for (int c = 0; c < image.cols; ++c) ++hist[p[c]];
    } else if (image.depth() == CV_32F) {
      // Float counts: the bin of the 16-bit value they round to (nearest even, clipped), i.e.
      // the percentiles of the 16-bit image that correction would have written.
      const auto* p = image.ptr<float>(r);
      for (int c = 0; c < image.cols; ++c) {
        const float v = std::nearbyint(std::min(65535.f, std::max(0.f, p[c])));
        ++hist[v == v ? static_cast<int>(v) : 0];
      }
    } else {
      const auto* p = image.ptr<uint8_t>(r);
      for (int c = 0; c < image.cols; ++c) ++hist[p[c]];
    }
  }
  const size_t n = image.total();
  // Same index arithmetic as numpy: floor(p * (n - 1)) in double.
  const size_t ilo = static_cast<size_t>(std::floor(low * static_cast<double>(n - 1)));
  const size_t ihi = static_cast<size_t>(std::floor(high * static_cast<double>(n - 1)));
  PercentileBounds b;
  size_t cum = 0;
  bool have_lo = false;
  for (int v = 0; v < bins; ++v) {
    cum += hist[v];  // values < v+1 occupy sorted indices [0, cum)
    if (!have_lo && cum > ilo) {
      b.lo = v;
      have_lo = true;
    }
    if (cum > ihi) {
      b.hi = v;
      break;
    }
  }
  return b;
}

namespace {

template <typename T>
void normalizeRows(const cv::Mat& image, float lo, float scale, cv::Mat* out) {
  for (int r = 0; r < image.rows; ++r) {
    const T* p = image.ptr<T>(r);
    float* o = out->ptr<float>(r);
    for (int c = 0; c < image.cols; ++c) o[c] = std::min(1.f, std::max(0.f, (static_cast<float>(p[c]) - lo) * scale));
  }
}

}  // namespace

void normalizeForNetwork(const cv::Mat& image, cv::Mat* out) {
  const PercentileBounds b = robustPercentiles(image);
  const float lo = static_cast<float>(b.lo);
  const float scale = static_cast<float>(1.0 / std::max(b.hi - b.lo, 1.0));
  out->create(image.size(), CV_32FC1);
  if (image.depth() == CV_16U) normalizeRows<uint16_t>(image, lo, scale, out);
  else if (image.depth() == CV_32F) normalizeRows<float>(image, lo, scale, out);
  else normalizeRows<uint8_t>(image, lo, scale, out);
}

cv::Mat normalizeForNetwork(const cv::Mat& image) {
  cv::Mat out;
  normalizeForNetwork(image, &out);
  return out;
}

cv::Mat to8BitStretch(const cv::Mat& image) {
  cv::Mat n = normalizeForNetwork(image), out;
  n.convertTo(out, CV_8UC1, 255.0);  // saturate_cast rounds to nearest
  return out;
}

}  // namespace tptio
