#include "tptio/frontend/frozen_frame.h"

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <vector>
#include <opencv2/core/hal/intrin.hpp>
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

/// Sum over x in [1, n-2] of |a - 2b + c| of the three rows' second differences (the kernel of
/// estimateNoiseSigma), on 16-bit rows in integers: exact, as the float version is (every
/// partial sum is an integer below 2^24), and vectorized (the float loop is not: GCC keeps a
/// sequential double sum).
std::int64_t absLaplacianRow(const std::uint16_t* a, const std::uint16_t* b, const std::uint16_t* c, int n) {
  std::int64_t sum = 0;
  int x = 1;
#if CV_SIMD128
  cv::v_uint32x4 acc = cv::v_setzero_u32();
  auto second = [](const std::uint16_t* p, cv::v_int32x4* lo, cv::v_int32x4* hi) {
    cv::v_uint32x4 l0, l1, c0, c1, r0, r1;
    cv::v_expand(cv::v_load(p - 1), l0, l1);
    cv::v_expand(cv::v_load(p), c0, c1);
    cv::v_expand(cv::v_load(p + 1), r0, r1);
    *lo = cv::v_reinterpret_as_s32(l0 + r0) - cv::v_reinterpret_as_s32(c0 + c0);
    *hi = cv::v_reinterpret_as_s32(l1 + r1) - cv::v_reinterpret_as_s32(c1 + c1);
  };
  // |v| <= 16 * 65535 per pixel: a lane sums at most 2^11 of them before it could overflow.
  for (int blocks = 0; x + 9 <= n; x += 8) {
    cv::v_int32x4 al, ah, bl, bh, cl, ch;
    second(a + x, &al, &ah);
    second(b + x, &bl, &bh);
    second(c + x, &cl, &ch);
    acc += cv::v_abs(al + cl - (bl + bl)) + cv::v_abs(ah + ch - (bh + bh));
    if (++blocks == 1024) {
      sum += cv::v_reduce_sum(acc);
      acc = cv::v_setzero_u32();
      blocks = 0;
    }
  }
  sum += cv::v_reduce_sum(acc);
#endif
  for (; x < n - 1; ++x) {
    const int v = a[x - 1] - 2 * a[x] + a[x + 1] - 2 * (b[x - 1] - 2 * b[x] + b[x + 1]) + c[x - 1] - 2 * c[x] + c[x + 1];
    sum += std::abs(v);
  }
  return sum;
}

}  // namespace

double estimateNoiseSigma(const cv::Mat& image, int row_step) {
  if (image.rows < 3 || image.cols < 3) return 0.0;
  row_step = std::max(1, row_step);
  // E|N * n| = sqrt(2/pi) * sigma * ||N||_2 with ||N||_2 = 6 for this kernel.
  const auto sigmaOf = [](double sum, long count) { return count ? std::sqrt(M_PI / 2.0) * sum / (6.0 * count) : 0.0; };
  if (image.type() == CV_16UC1) {
    std::int64_t sum = 0;
    long count = 0;
    for (int y = 1; y < image.rows - 1; y += row_step) {
      sum += absLaplacianRow(image.ptr<std::uint16_t>(y - 1), image.ptr<std::uint16_t>(y), image.ptr<std::uint16_t>(y + 1),
                             image.cols);
      count += image.cols - 2;
    }
    return sigmaOf(static_cast<double>(sum), count);
  }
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
  return sigmaOf(sum, count);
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
