#include "tptio/frontend/defect_pixels.h"

#include <algorithm>
#include <array>
#include <atomic>
#include <cmath>
#include <cstdlib>
#include <opencv2/imgproc.hpp>
#if defined(__SSE2__)
#include <emmintrin.h>
#endif

namespace tptio {
namespace {

/// out = |in - med| > thr ? med : in, per pixel; returns how many were replaced. Branch-free, so
/// that the compiler vectorizes it.
template <typename T>
int replaceFar(const T* in, const T* med, T* out, int n, int thr) {
  int replaced = 0;
  for (int x = 0; x < n; ++x) {
    const int a = in[x], m = med[x];
    const int d = a > m ? a - m : m - a;
    const bool far = d > thr;
    out[x] = static_cast<T>(far ? m : a);
    replaced += far;
  }
  return replaced;
}

#if defined(__SSE2__)
/// The 16-bit case on 8 pixels at a time in 16-bit lanes (the generic version widens to 32 bits):
/// |a - m| = (a -sat m) | (m -sat a), and d > thr <=> d -sat thr != 0. Same output.
int replaceFar(const unsigned short* in, const unsigned short* med, unsigned short* out, int n, int thr) {
  int replaced = 0, x = 0;
  const __m128i vthr = _mm_set1_epi16(static_cast<short>(std::min(thr, 65535)));
  const __m128i zero = _mm_setzero_si128();
  while (x + 8 <= n) {
    // Per-lane counts of replaced pixels (a lane's "near" mask is -1 where kept); flushed
    // before a 16-bit lane could overflow. (No popcount: the baseline x86-64 build has none.)
    __m128i kept = zero;
    const int end = std::min(n - 7, x + 8 * 32767);
    int blocks = 0;
    for (; x < end; x += 8, ++blocks) {
      const __m128i a = _mm_loadu_si128(reinterpret_cast<const __m128i*>(in + x));
      const __m128i m = _mm_loadu_si128(reinterpret_cast<const __m128i*>(med + x));
      const __m128i d = _mm_or_si128(_mm_subs_epu16(a, m), _mm_subs_epu16(m, a));
      const __m128i near = _mm_cmpeq_epi16(_mm_subs_epu16(d, vthr), zero);  // all ones where kept
      _mm_storeu_si128(reinterpret_cast<__m128i*>(out + x), _mm_or_si128(_mm_and_si128(near, a), _mm_andnot_si128(near, m)));
      kept = _mm_sub_epi16(kept, near);
    }
    alignas(16) unsigned short lanes[8];
    _mm_store_si128(reinterpret_cast<__m128i*>(lanes), kept);
    int kept_total = 0;
    for (unsigned short l : lanes) kept_total += l;
    replaced += 8 * blocks - kept_total;
  }
  return replaced + replaceFar<unsigned short>(in + x, med + x, out + x, n - x, thr);
}
#endif

/// Median of |I - med| over every 4th pixel of every 4th row (the border excluded), from a
/// histogram: the residuals are small integers, and nth_element on ~20k of them cost as much
/// as the replacement pass. Residuals at or above the histogram's end count in its last bin
/// (only a median of that size, far above any sensor's noise, is clamped).
template <typename T>
int medianResidual(const cv::Mat& in, const cv::Mat& med) {
  constexpr int kBins = 4096;
  std::array<int, kBins> hist{};
  int n = 0;
  for (int y = 1; y < in.rows - 1; y += 4) {
    const T* a = in.ptr<T>(y);
    const T* m = med.ptr<T>(y);
    for (int x = 1; x < in.cols - 1; x += 4, ++n) ++hist[std::min(std::abs(int(a[x]) - int(m[x])), kBins - 1)];
  }
  if (n == 0) return -1;
  // The element nth_element(r, r + n/2) would give: the smallest value with more than n/2 below or at it.
  int below = 0;
  for (int v = 0; v < kBins; ++v) {
    below += hist[v];
    if (below > n / 2) return v;
  }
  return kBins - 1;
}

}  // namespace

int correctDefectivePixels(const cv::Mat& in, cv::Mat& out, const DefectPixelConfig& config, cv::Mat* scratch,
                           WorkerPool* pool) {
  cv::Mat local;
  cv::Mat& med = scratch ? *scratch : local;
  cv::medianBlur(in, med, 3);
  // Robust sigma of the residual from a sparse sample: 1.4826 * median |I - med|.
  const bool u16 = in.depth() == CV_16U;
  const int median_residual = u16 ? medianResidual<unsigned short>(in, med) : medianResidual<unsigned char>(in, med);
  const double sigma = median_residual >= 0 ? 1.4826 * median_residual : 0.0;
  const int thr = std::max(0, static_cast<int>(std::ceil(std::max(config.min_counts, config.k_sigma * std::max(sigma, 0.5)))));
  out.create(in.size(), in.type());
  // The replacement in row bands (cv::medianBlur on a row range does not read the rows around it,
  // and band-wise medians with one more row each side measured no faster, so it stays whole).
  std::atomic<int> replaced{0};
  parallelBands(pool, in.rows, [&](int r0, int r1) {
    int n = 0;
    for (int y = r0; y < r1; ++y) {
      if (u16)
        n += replaceFar(in.ptr<unsigned short>(y), med.ptr<unsigned short>(y), out.ptr<unsigned short>(y), in.cols, thr);
      else
        n += replaceFar(in.ptr<unsigned char>(y), med.ptr<unsigned char>(y), out.ptr<unsigned char>(y), in.cols, thr);
    }
    replaced += n;
  });
  return replaced.load();
}

}  // namespace tptio
