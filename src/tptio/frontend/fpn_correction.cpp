#include "tptio/frontend/fpn_correction.h"

#include <algorithm>
#include <cmath>
#include <limits>
#include <opencv2/core/hal/intrin.hpp>
#include <opencv2/imgproc.hpp>
#include <type_traits>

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

}  // namespace

void FpnCorrector::reset() {
  estimate_.release();
  updates_ = 0;
}

double FpnCorrector::confidence() const {
  if (updates_ == 0) return 0.0;
  return updates_ / (updates_ + std::max(0.0, config_.confidence_frames));
}

void FpnCorrector::update(const cv::Mat& image, double noise_sigma) {
  if (image.empty() || image.channels() != 1 || (image.depth() != CV_16U && image.depth() != CV_8U)) return;
  if (estimate_.size() != image.size()) reset();
  if (estimate_.empty()) estimate_ = cv::Mat::zeros(image.size(), CV_32F);
  const int k = 2 * std::max(1, config_.highpass_radius) + 1;
  cv::boxFilter(image, mean_, CV_32F, cv::Size(k, k), cv::Point(-1, -1), true, cv::BORDER_REFLECT);
  const double sigma = std::max(0.0, noise_sigma);
  constexpr float inf = std::numeric_limits<float>::infinity();
  const float gate = config_.gate_sigmas > 0
                         ? static_cast<float>(std::max(config_.min_gate_counts, config_.gate_sigmas * sigma)) : inf;
  ++updates_;
  const float rate = static_cast<float>(std::max(1.0 / updates_, 1.0 / std::max(1.0, config_.time_constant_frames)));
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
