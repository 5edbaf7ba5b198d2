#include "tptio/frontend/fpn_correction.h"

#include <algorithm>
#include <cmath>
#include <limits>
#include <opencv2/core/hal/intrin.hpp>
#include <opencv2/imgproc.hpp>
#include <cstdint>
#include <type_traits>
#include <vector>

#include "tptio/core/simd.h"

namespace tptio {
namespace {

// out = image - w * estimate, rows [y0, y1): of the input's type (O = T), rounded to nearest even
// and clipped to its range, or float counts (O = float), neither. OpenCV's universal intrinsics
// for the 16-bit path (the one thermal cameras use): the plain loops do not auto-vectorize
// (float -> unsigned conversion and the gate are branches to GCC), and the scalar versions cost
// ~1.5 ms per 640x512 frame. Scalar tails and 8-bit images round the same way.
template <typename T, typename O>
void subtractScaled(const cv::Mat& image, const cv::Mat& estimate, float w, cv::Mat& out, int y0, int y1) {
  constexpr bool to_float = std::is_same_v<O, float>;
  constexpr float hi = static_cast<float>(std::numeric_limits<T>::max());
  for (int y = y0; y < y1; ++y) {
    const T* __restrict in = image.ptr<T>(y);
    const float* __restrict f = estimate.ptr<float>(y);
    O* __restrict o = out.ptr<O>(y);
    int x = 0;
#if CV_SIMD128
    if constexpr (std::is_same_v<T, std::uint16_t>) {
      const cv::v_float32x4 vw = cv::v_setall_f32(w), vzero = cv::v_setzero_f32(), vhi = cv::v_setall_f32(hi);
      for (; x + 8 <= image.cols; x += 8) {
        cv::v_uint32x4 p0, p1;
        cv::v_expand(cv::v_load(in + x), p0, p1);
        cv::v_float32x4 a = cv::v_cvt_f32(cv::v_reinterpret_as_s32(p0)) - vw * cv::v_load(f + x);
        cv::v_float32x4 b = cv::v_cvt_f32(cv::v_reinterpret_as_s32(p1)) - vw * cv::v_load(f + x + 4);
        if constexpr (to_float) {
          cv::v_store(o + x, a);
          cv::v_store(o + x + 4, b);
        } else {
          a = cv::v_min(cv::v_max(a, vzero), vhi);
          b = cv::v_min(cv::v_max(b, vzero), vhi);
          cv::v_store(o + x, cv::v_pack_u(cv::v_round(a), cv::v_round(b)));
        }
      }
    }
#endif
    for (; x < image.cols; ++x) {
      const float v = static_cast<float>(in[x]) - w * f[x];
      if constexpr (to_float)
        o[x] = v;
      else
        o[x] = static_cast<T>(std::nearbyint(std::min(std::max(v, 0.0f), hi)));
    }
  }
}

// estimate += rate * d where |d| <= gate, d = image - mean - estimate (the innovation).
template <typename T>
void accumulate(const cv::Mat& image, const cv::Mat& mean, cv::Mat& estimate, float rate, float gate) {
  for (int y = 0; y < image.rows; ++y) {
    const T* __restrict in = image.ptr<T>(y);
    const float* __restrict m = mean.ptr<float>(y);
    float* __restrict f = estimate.ptr<float>(y);
    int x = 0;
#if CV_SIMD128
    if constexpr (std::is_same_v<T, std::uint16_t>) {
      const cv::v_float32x4 vrate = cv::v_setall_f32(rate), vgate = cv::v_setall_f32(gate),
                            vzero = cv::v_setzero_f32();
      auto step = [&](const cv::v_float32x4& i, float* fp, const float* mp) {
        const cv::v_float32x4 fv = cv::v_load(fp);
        const cv::v_float32x4 d = i - cv::v_load(mp) - fv;
        cv::v_store(fp, fv + cv::v_select(cv::v_abs(d) <= vgate, d * vrate, vzero));
      };
      for (; x + 8 <= image.cols; x += 8) {
        cv::v_uint32x4 p0, p1;
        cv::v_expand(cv::v_load(in + x), p0, p1);
        step(cv::v_cvt_f32(cv::v_reinterpret_as_s32(p0)), f + x, m + x);
        step(cv::v_cvt_f32(cv::v_reinterpret_as_s32(p1)), f + x + 4, m + x + 4);
      }
    }
#endif
    for (; x < image.cols; ++x) {
      const float d = static_cast<float>(in[x]) - m[x] - f[x];
      if (std::abs(d) <= gate) f[x] += rate * d;
    }
  }
}

#ifdef TPTIO_AVX2_DISPATCH

/// col += in (or -= in), int32 += uint16.
TPTIO_AVX2_FN void addRowAvx2(const std::uint16_t* in, int W, std::int32_t* col, bool subtract) {
  int x = 0;
  for (; x + 8 <= W; x += 8) {
    const __m256i v = _mm256_cvtepu16_epi32(_mm_loadu_si128(reinterpret_cast<const __m128i*>(in + x)));
    __m256i* c = reinterpret_cast<__m256i*>(col + x);
    const __m256i old = _mm256_loadu_si256(c);
    _mm256_storeu_si256(c, subtract ? _mm256_sub_epi32(old, v) : _mm256_add_epi32(old, v));
  }
  for (; x < W; ++x) col[x] += subtract ? -static_cast<std::int32_t>(in[x]) : static_cast<std::int32_t>(in[x]);
}

/// accumulate() on a 16-bit frame with its (2r+1)^2 box mean (BORDER_REFLECT, as cv::boxFilter
/// normalized) made on the fly: running column sums in int32 (exact) advanced one row at a time,
/// the row's horizontal window summed from them, the innovation gated and added, all in one pass
/// over the frame. cv::boxFilter into a float image and then accumulate() took ~0.24 ms per
/// 640x512 frame, of which the box filter 0.15 ms. The mean is exact up to one float rounding
/// (sum * (1 / k^2)); cv::boxFilter's rounds differently in the last bit, which can flip the gate
/// of a pixel whose innovation sits on it.
///
/// With `next` (the following frame, 16-bit, the same size) it also writes out = next - w * the
/// updated estimate as float counts, row by row right after that row's update: correctToFloat()
/// of the next frame in the same pass. Its arithmetic is subtractScaled's, kept from being
/// contracted to a fused multiply-add (an empty asm on the product), so the output is the same
/// bit for bit.
TPTIO_AVX2_FN void accumulateBoxedAvx2(const cv::Mat& image, int r, cv::Mat& estimate, float rate, float gate,
                                           std::vector<std::int32_t>& col, std::vector<std::int32_t>& row,
                                           const cv::Mat* next = nullptr, cv::Mat* out = nullptr, float w = 0.f) {
  const int W = image.cols, H = image.rows, k = 2 * r + 1;
  const float inv = 1.0f / static_cast<float>(k * k);
  const auto reflect = [](int i, int n) {
    while (i < 0 || i >= n) i = i < 0 ? -i - 1 : 2 * n - i - 1;
    return i;
  };
  col.assign(W, 0);
  // The row of column sums (W + 2r, reflected ends), then its sums of 4 neighbours: a window of
  // k is q = k / 4 of those and k - 4q single entries (17: 4 + 1 loads instead of 17; exact).
  const int n_row = W + 2 * r, q = k / 4;
  row.assign(2 * static_cast<std::size_t>(n_row), 0);
  std::int32_t* const sums4 = row.data() + n_row;
  for (int dy = -r; dy <= r; ++dy) addRowAvx2(image.ptr<std::uint16_t>(reflect(dy, H)), W, col.data(), false);
  const __m256 vinv = _mm256_set1_ps(inv), vrate = _mm256_set1_ps(rate), vgate = _mm256_set1_ps(gate);
  const __m256 vw = _mm256_set1_ps(w);
  const __m256 vabs = _mm256_castsi256_ps(_mm256_set1_epi32(0x7fffffff));
  for (int y = 0; y < H; ++y) {
    // The row of column sums with r reflected entries on each side.
    std::copy(col.begin(), col.end(), row.begin() + r);
    for (int j = 0; j < r; ++j) {
      row[r - 1 - j] = col[reflect(j, W)];
      row[r + W + j] = col[reflect(W - 1 - j, W)];
    }
    const std::uint16_t* in = image.ptr<std::uint16_t>(y);
    float* f = estimate.ptr<float>(y);
    const std::uint16_t* nrow = next ? next->ptr<std::uint16_t>(y) : nullptr;
    float* orow = next ? out->ptr<float>(y) : nullptr;
    if (q > 0) {
      const std::int32_t* rw = row.data();
      int i = 0;
      for (; i + 8 + 3 <= n_row; i += 8) {
        const __m256i a0 = _mm256_loadu_si256(reinterpret_cast<const __m256i*>(rw + i));
        const __m256i a1 = _mm256_loadu_si256(reinterpret_cast<const __m256i*>(rw + i + 1));
        const __m256i a2 = _mm256_loadu_si256(reinterpret_cast<const __m256i*>(rw + i + 2));
        const __m256i a3 = _mm256_loadu_si256(reinterpret_cast<const __m256i*>(rw + i + 3));
        _mm256_storeu_si256(reinterpret_cast<__m256i*>(sums4 + i),
                            _mm256_add_epi32(_mm256_add_epi32(a0, a1), _mm256_add_epi32(a2, a3)));
      }
      for (; i + 3 < n_row; ++i) sums4[i] = rw[i] + rw[i + 1] + rw[i + 2] + rw[i + 3];
    }
    int x = 0;
    for (; x + 8 <= W; x += 8) {
      __m256i sum = _mm256_setzero_si256();
      for (int m = 0; m < q; ++m)
        sum = _mm256_add_epi32(sum, _mm256_loadu_si256(reinterpret_cast<const __m256i*>(sums4 + x + 4 * m)));
      for (int j = 4 * q; j < k; ++j)
        sum = _mm256_add_epi32(sum, _mm256_loadu_si256(reinterpret_cast<const __m256i*>(row.data() + x + j)));
      const __m256 mean = _mm256_mul_ps(_mm256_cvtepi32_ps(sum), vinv);
      const __m256 v =
          _mm256_cvtepi32_ps(_mm256_cvtepu16_epi32(_mm_loadu_si128(reinterpret_cast<const __m128i*>(in + x))));
      const __m256 fv = _mm256_loadu_ps(f + x);
      const __m256 d = _mm256_sub_ps(_mm256_sub_ps(v, mean), fv);
      const __m256 keep = _mm256_cmp_ps(_mm256_and_ps(d, vabs), vgate, _CMP_LE_OQ);
      const __m256 fnew = _mm256_add_ps(fv, _mm256_and_ps(keep, _mm256_mul_ps(d, vrate)));
      _mm256_storeu_ps(f + x, fnew);
      if (nrow) {
        const __m256 nv =
            _mm256_cvtepi32_ps(_mm256_cvtepu16_epi32(_mm_loadu_si128(reinterpret_cast<const __m128i*>(nrow + x))));
        __m256 p = _mm256_mul_ps(vw, fnew);
        asm("" : "+x"(p));
        _mm256_storeu_ps(orow + x, _mm256_sub_ps(nv, p));
      }
    }
    for (; x < W; ++x) {
      std::int32_t sum = 0;
      for (int j = 0; j < k; ++j) sum += row[x + j];
      const float d = static_cast<float>(in[x]) - static_cast<float>(sum) * inv - f[x];
      if (std::abs(d) <= gate) f[x] += rate * d;
      if (nrow) {
        float p = w * f[x];
        asm("" : "+x"(p));
        orow[x] = static_cast<float>(nrow[x]) - p;
      }
    }
    if (y + 1 < H) {
      addRowAvx2(image.ptr<std::uint16_t>(reflect(y + 1 + r, H)), W, col.data(), false);
      addRowAvx2(image.ptr<std::uint16_t>(reflect(y - r, H)), W, col.data(), true);
    }
  }
}
#endif

}  // namespace

void FpnCorrector::reset() {
  estimate_.release();
  updates_ = 0;
}

double FpnCorrector::confidence() const {
  if (updates_ == 0) return 0.0;
  return updates_ / (updates_ + std::max(0.0, config_.confidence_frames));
}

void FpnCorrector::nextUpdate(double noise_sigma, float* gate, float* rate) {
  const double sigma = std::max(0.0, noise_sigma);
  constexpr float inf = std::numeric_limits<float>::infinity();
  *gate = config_.gate_sigmas > 0 ? static_cast<float>(std::max(config_.min_gate_counts, config_.gate_sigmas * sigma)) : inf;
  ++updates_;
  *rate = static_cast<float>(std::max(1.0 / updates_, 1.0 / std::max(1.0, config_.time_constant_frames)));
}

void FpnCorrector::updateThenCorrectToFloat(const cv::Mat* previous, double previous_noise_sigma, const cv::Mat& image,
                                            cv::Mat& out, WorkerPool* pool) {
#ifdef TPTIO_AVX2_DISPATCH
  const int r = std::max(1, config_.highpass_radius);
  if (previous && previous->type() == CV_16UC1 && image.type() == CV_16UC1 && previous->size() == image.size() &&
      estimate_.size() == image.size() && cpuHasAvx2Fma() && config_.fused_update && r < image.rows &&
      r < image.cols && (!pool || pool->threads() <= 1) && image.data != out.data && previous->data != out.data) {
    float gate = 0, rate = 0;
    nextUpdate(previous_noise_sigma, &gate, &rate);
    out.create(image.size(), CV_32FC1);
    accumulateBoxedAvx2(*previous, r, estimate_, rate, gate, col_sums_, row_sums_, &image, &out,
                        static_cast<float>(confidence()));
    return;
  }
#endif
  if (previous) update(*previous, previous_noise_sigma);
  correctToFloat(image, out, pool);
}

void FpnCorrector::update(const cv::Mat& image, double noise_sigma) {
  if (image.empty() || image.channels() != 1 || (image.depth() != CV_16U && image.depth() != CV_8U)) return;
  if (estimate_.size() != image.size()) reset();
  if (estimate_.empty()) estimate_ = cv::Mat::zeros(image.size(), CV_32F);
  const int r = std::max(1, config_.highpass_radius), k = 2 * r + 1;
  float gate = 0, rate = 0;
  nextUpdate(noise_sigma, &gate, &rate);
#ifdef TPTIO_AVX2_DISPATCH
  // (r < rows and cols: the reflection then needs one bounce, as cv::boxFilter's)
  if (image.depth() == CV_16U && cpuHasAvx2Fma() && config_.fused_update && r < image.rows && r < image.cols) {
    accumulateBoxedAvx2(image, r, estimate_, rate, gate, col_sums_, row_sums_);
    return;
  }
#endif
  cv::boxFilter(image, mean_, CV_32F, cv::Size(k, k), cv::Point(-1, -1), true, cv::BORDER_REFLECT);
  if (image.depth() == CV_16U)
    accumulate<std::uint16_t>(image, mean_, estimate_, rate, gate);
  else
    accumulate<std::uint8_t>(image, mean_, estimate_, rate, gate);
}

void FpnCorrector::correct(const cv::Mat& image, cv::Mat& out, WorkerPool* pool) const {
  apply(image, out, false, pool);
}

void FpnCorrector::correctToFloat(const cv::Mat& image, cv::Mat& out, WorkerPool* pool) const {
  apply(image, out, true, pool);
}

void FpnCorrector::apply(const cv::Mat& image, cv::Mat& out, bool to_float, WorkerPool* pool) const {
  const double w = confidence();
  if (estimate_.empty() || estimate_.size() != image.size() || w <= 0.0 || image.channels() != 1 ||
      (image.depth() != CV_16U && image.depth() != CV_8U)) {
    if (to_float)
      image.convertTo(out, CV_32F);
    else
      image.copyTo(out);
    return;
  }
  out.create(image.size(), to_float ? CV_32FC1 : image.type());
  const float wf = static_cast<float>(w);
  const bool u16 = image.depth() == CV_16U;
  parallelBands(pool, image.rows, [&](int y0, int y1) {
    if (u16 && to_float)
      subtractScaled<std::uint16_t, float>(image, estimate_, wf, out, y0, y1);
    else if (u16)
      subtractScaled<std::uint16_t, std::uint16_t>(image, estimate_, wf, out, y0, y1);
    else if (to_float)
      subtractScaled<std::uint8_t, float>(image, estimate_, wf, out, y0, y1);
    else
      subtractScaled<std::uint8_t, std::uint8_t>(image, estimate_, wf, out, y0, y1);
  });
}

}  // namespace tptio
