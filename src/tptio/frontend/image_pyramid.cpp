#include "tptio/frontend/image_pyramid.h"

#include <opencv2/imgproc.hpp>
#include <stdexcept>
#include <string>

#include "tptio/core/simd.h"

namespace tptio {
namespace {

#ifdef TPTIO_AVX2_DISPATCH
/// The even and odd lanes of the 16 floats at p, in order.
TPTIO_AVX2_FN inline void deinterleave(const float* p, __m256* even, __m256* odd) {
  const __m256 a = _mm256_loadu_ps(p), b = _mm256_loadu_ps(p + 8);
  *even = _mm256_castpd_ps(
      _mm256_permute4x64_pd(_mm256_castps_pd(_mm256_shuffle_ps(a, b, _MM_SHUFFLE(2, 0, 2, 0))), _MM_SHUFFLE(3, 1, 2, 0)));
  *odd = _mm256_castpd_ps(
      _mm256_permute4x64_pd(_mm256_castps_pd(_mm256_shuffle_ps(a, b, _MM_SHUFFLE(3, 1, 3, 1))), _MM_SHUFFLE(3, 1, 2, 0)));
}

/// Per output row: the vertical [1 4 6 4 1] of the five source rows at full width into a row
/// buffer with two reflected entries each side, then the horizontal one at every second pixel.
TPTIO_AVX2_FN void pyrDownAvx2(const cv::Mat& src, cv::Mat& dst, std::vector<float>& buf) {
  const int W = src.cols, H = src.rows, dw = (W + 1) / 2, dh = (H + 1) / 2;
  dst.create(dh, dw, CV_32FC1);
  buf.resize(static_cast<std::size_t>(W) + 4);
  float* t = buf.data() + 2;  // t[-2 .. W + 1]
  const auto reflect = [](int i, int n) { return i < 0 ? -i : (i >= n ? 2 * n - 2 - i : i); };
  const __m256 v4 = _mm256_set1_ps(4.f), v6 = _mm256_set1_ps(6.f), vs = _mm256_set1_ps(1.f / 256.f);
  for (int y = 0; y < dh; ++y) {
    const float* r0 = src.ptr<float>(reflect(2 * y - 2, H));
    const float* r1 = src.ptr<float>(reflect(2 * y - 1, H));
    const float* r2 = src.ptr<float>(2 * y);
    const float* r3 = src.ptr<float>(reflect(2 * y + 1, H));
    const float* r4 = src.ptr<float>(reflect(2 * y + 2, H));
    int x = 0;
    for (; x + 8 <= W; x += 8) {
      const __m256 s04 = _mm256_add_ps(_mm256_loadu_ps(r0 + x), _mm256_loadu_ps(r4 + x));
      const __m256 s13 = _mm256_add_ps(_mm256_loadu_ps(r1 + x), _mm256_loadu_ps(r3 + x));
      _mm256_storeu_ps(t + x, _mm256_add_ps(_mm256_add_ps(s04, _mm256_mul_ps(v4, s13)),
                                            _mm256_mul_ps(v6, _mm256_loadu_ps(r2 + x))));
    }
    for (; x < W; ++x) t[x] = (r0[x] + r4[x]) + 4.f * (r1[x] + r3[x]) + 6.f * r2[x];
    t[-2] = t[2];
    t[-1] = t[1];
    t[W] = t[W - 2];
    t[W + 1] = t[W - 3];
    float* o = dst.ptr<float>(y);
    int j = 0;
    for (; 2 * j + 17 <= W + 1; j += 8) {  // reads t[2j - 2 .. 2j + 17]
      __m256 e0, o0, e1, o1, e2, unused;
      deinterleave(t + 2 * j - 2, &e0, &o0);
      deinterleave(t + 2 * j, &e1, &o1);
      deinterleave(t + 2 * j + 2, &e2, &unused);
      const __m256 s = _mm256_add_ps(_mm256_add_ps(_mm256_add_ps(e0, e2), _mm256_mul_ps(v4, _mm256_add_ps(o0, o1))),
                                     _mm256_mul_ps(v6, e1));
      _mm256_storeu_ps(o + j, _mm256_mul_ps(s, vs));
    }
    for (; j < dw; ++j)
      o[j] = ((t[2 * j - 2] + t[2 * j + 2]) + 4.f * (t[2 * j - 1] + t[2 * j + 1]) + 6.f * t[2 * j]) * (1.f / 256.f);
  }
}
#endif

}  // namespace

void pyrDown32f(const cv::Mat& src, cv::Mat& dst, std::vector<float>* scratch) {
#ifdef TPTIO_AVX2_DISPATCH
  if (src.type() == CV_32FC1 && src.cols >= 16 && src.rows >= 4 && cpuHasAvx2Fma() && src.data != dst.data) {
    std::vector<float> local;
    pyrDownAvx2(src, dst, scratch ? *scratch : local);
    return;
  }
#endif
  cv::pyrDown(src, dst);
}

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
  for (int l = 1; l < num_levels_; ++l) pyrDown32f(levels_[l - 1], levels_[l], &row_scratch_);
}

}  // namespace tptio
