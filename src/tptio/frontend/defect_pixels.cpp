#include "tptio/frontend/defect_pixels.h"

#include <algorithm>
#include <array>
#include <atomic>
#include <cmath>
#include <cstdint>
#include <cstdlib>
#include <opencv2/imgproc.hpp>
#if defined(__SSE2__)
#include <emmintrin.h>
#endif

#include "tptio/core/simd.h"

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

constexpr int kBins = 4096;
using ResidualHistogram = std::array<int, kBins>;

/// The element nth_element(r, r + n/2) would give of the n values counted in `hist`: the
/// smallest value with more than n/2 below or at it; -1 without values.
int histogramMedian(const ResidualHistogram& hist, int n) {
  if (n == 0) return -1;
  int below = 0;
  for (int v = 0; v < kBins; ++v) {
    below += hist[v];
    if (below > n / 2) return v;
  }
  return kBins - 1;
}

/// The replacement threshold, counts: max(min_counts, k_sigma * max(sigma, 0.5)), sigma =
/// 1.4826 * the median residual (0 without one).
int replacementThreshold(const DefectPixelConfig& config, int median_residual) {
  const double sigma = median_residual >= 0 ? 1.4826 * median_residual : 0.0;
  return std::max(0, static_cast<int>(std::ceil(std::max(config.min_counts, config.k_sigma * std::max(sigma, 0.5)))));
}

/// Median of |I - med| over every 4th pixel of every 4th row (the border excluded), from a
/// histogram: the residuals are small integers, and nth_element on ~20k of them cost as much
/// as the replacement pass. Residuals at or above the histogram's end count in its last bin
/// (only a median of that size, far above any sensor's noise, is clamped).
template <typename T>
int medianResidual(const cv::Mat& in, const cv::Mat& med) {
  ResidualHistogram hist{};
  int n = 0;
  for (int y = 1; y < in.rows - 1; y += 4) {
    const T* a = in.ptr<T>(y);
    const T* m = med.ptr<T>(y);
    for (int x = 1; x < in.cols - 1; x += 4, ++n) ++hist[std::min(std::abs(int(a[x]) - int(m[x])), kBins - 1)];
  }
  return histogramMedian(hist, n);
}

#ifdef TPTIO_AVX2_DISPATCH
// ---- The AVX2 pass on 16-bit images: the same output, without a median image ----
//
// |a - m| > thr (m the 3x3 median, a the pixel) is rare, and it needs one of the pixel's four
// direct neighbours more than thr away from it: m < a - thr means at least 5 of the 8 neighbours
// are below a - thr, so at most 3 are not, and one of the four direct ones is. So a cheap test
// on those four (min and max) clears 16 pixels at a time, and only blocks that fail it compute
// their exact medians: the median of 9 as the median of (the largest column minimum, the median
// of the column medians, the smallest column maximum) of the three sorted columns. The frame is
// read once and written once; cv::medianBlur wrote a whole median image and the replacement read
// it back (0.15 ms in bench_kernels, ~0.3 ms in the frontend with the frame cold in the cache).

TPTIO_AVX2_FN inline __m256i load16(const std::uint16_t* p) { return _mm256_loadu_si256(reinterpret_cast<const __m256i*>(p)); }

TPTIO_AVX2_FN inline __m256i med3(__m256i a, __m256i b, __m256i c) {
  return _mm256_max_epu16(_mm256_min_epu16(a, b), _mm256_min_epu16(_mm256_max_epu16(a, b), c));
}

/// The 3x3 medians of pixels x .. x+15 of the row r1 (r0 above it, r2 below; 1 <= x, x + 16 < width).
TPTIO_AVX2_FN inline __m256i median9x16(const std::uint16_t* r0, const std::uint16_t* r1, const std::uint16_t* r2, int x) {
  __m256i lo[3], mid[3], hi[3];
  for (int d = 0; d < 3; ++d) {
    const __m256i a = load16(r0 + x + d - 1), b = load16(r1 + x + d - 1), c = load16(r2 + x + d - 1);
    const __m256i mn = _mm256_min_epu16(a, b), mx = _mm256_max_epu16(a, b);
    lo[d] = _mm256_min_epu16(mn, c);
    hi[d] = _mm256_max_epu16(mx, c);
    mid[d] = _mm256_max_epu16(mn, _mm256_min_epu16(mx, c));
  }
  return med3(_mm256_max_epu16(_mm256_max_epu16(lo[0], lo[1]), lo[2]), med3(mid[0], mid[1], mid[2]),
              _mm256_min_epu16(_mm256_min_epu16(hi[0], hi[1]), hi[2]));
}

/// The 3x3 median at (x, y) with the border replicated (cv::medianBlur's border), by the same
/// sorted-column rule as median9x16 (branch-free; nth_element on the 9 cost ~40 ns a pixel).
int median9At(const cv::Mat& in, int x, int y) {
  const std::uint16_t* r[3];
  for (int d = 0; d < 3; ++d) r[d] = in.ptr<std::uint16_t>(std::clamp(y + d - 1, 0, in.rows - 1));
  int lo = 0, hi = 65535, mid[3];
  for (int d = 0; d < 3; ++d) {
    const int c = std::clamp(x + d - 1, 0, in.cols - 1);
    const int a = r[0][c], b = r[1][c], e = r[2][c];
    const int mn = std::min(a, b), mx = std::max(a, b);
    lo = std::max(lo, std::min(mn, e));
    hi = std::min(hi, std::max(mx, e));
    mid[d] = std::max(mn, std::min(mx, e));
  }
  const auto med3 = [](int a, int b, int c) { return std::max(std::min(a, b), std::min(std::max(a, b), c)); };
  return med3(lo, med3(mid[0], mid[1], mid[2]), hi);
}

/// medianResidual() on a 16-bit image, the medians of its sample rows 16 at a time.
TPTIO_AVX2_FN int medianResidualAvx2(const cv::Mat& in) {
  ResidualHistogram hist{};
  int n = 0;
  alignas(32) std::uint16_t d[16];
  for (int y = 1; y < in.rows - 1; y += 4) {
    const std::uint16_t *r0 = in.ptr<std::uint16_t>(y - 1), *r1 = in.ptr<std::uint16_t>(y), *r2 = in.ptr<std::uint16_t>(y + 1);
    int x = 1;
    for (; x + 16 < in.cols; x += 16) {  // the samples x, x + 4, x + 8, x + 12
      const __m256i a = load16(r1 + x), m = median9x16(r0, r1, r2, x);
      const __m256i r = _mm256_min_epu16(_mm256_or_si256(_mm256_subs_epu16(a, m), _mm256_subs_epu16(m, a)),
                                         _mm256_set1_epi16(kBins - 1));
      _mm256_store_si256(reinterpret_cast<__m256i*>(d), r);
      for (int j = 0; j < 16; j += 4, ++n) ++hist[d[j]];
    }
    for (; x < in.cols - 1; x += 4, ++n) ++hist[std::min(std::abs(int(r1[x]) - median9At(in, x, y)), kBins - 1)];
  }
  _mm256_zeroupper();  // as in replaceFarAvx2
  return histogramMedian(hist, n);
}

/// Pixels x .. x+15 of the row r1 into o (r0 above, r2 below); returns how many lanes from
/// `first` on were replaced (lanes below it were done by the block before: the row's last block
/// overlaps it, so that only the first and last columns are done one by one).
TPTIO_AVX2_FN inline int replaceBlock(const std::uint16_t* r0, const std::uint16_t* r1, const std::uint16_t* r2,
                                      std::uint16_t* o, int x, int first, __m256i vthr) {
  const __m256i a = load16(r1 + x);
  const __m256i up = load16(r0 + x), down = load16(r2 + x), left = load16(r1 + x - 1), right = load16(r1 + x + 1);
  const __m256i mn = _mm256_min_epu16(_mm256_min_epu16(up, down), _mm256_min_epu16(left, right));
  const __m256i mx = _mm256_max_epu16(_mm256_max_epu16(up, down), _mm256_max_epu16(left, right));
  // nonzero where min < a - thr or max > a + thr (saturated: a - thr < 0, a + thr > 65535 never hold)
  const __m256i cand = _mm256_or_si256(_mm256_subs_epu16(_mm256_subs_epu16(a, vthr), mn),
                                       _mm256_subs_epu16(mx, _mm256_adds_epu16(a, vthr)));
  if (_mm256_testz_si256(cand, cand)) {
    _mm256_storeu_si256(reinterpret_cast<__m256i*>(o + x), a);
    return 0;
  }
  const __m256i m = median9x16(r0, r1, r2, x);
  const __m256i d = _mm256_or_si256(_mm256_subs_epu16(a, m), _mm256_subs_epu16(m, a));
  const __m256i near = _mm256_cmpeq_epi16(_mm256_subs_epu16(d, vthr), _mm256_setzero_si256());  // ones where kept
  _mm256_storeu_si256(reinterpret_cast<__m256i*>(o + x), _mm256_blendv_epi8(m, a, near));
  const unsigned far_bytes = ~static_cast<unsigned>(_mm256_movemask_epi8(near)) & (0xffffffffu << (2 * first));
  return __builtin_popcount(far_bytes) / 2;
}

/// Rows [y0, y1) of out = |in - median3x3| > thr ? median : in; returns how many were replaced.
/// Needs a width of at least 18.
TPTIO_AVX2_FN int replaceFarAvx2(const cv::Mat& in, cv::Mat& out, int thr, int y0, int y1) {
  const int W = in.cols, H = in.rows;
  const __m256i vthr = _mm256_set1_epi16(static_cast<short>(std::min(thr, 65535)));
  int replaced = 0;
  auto scalarAt = [&](int x, int y) {
    const int a = in.ptr<std::uint16_t>(y)[x], m = median9At(in, x, y);
    const bool far = std::abs(a - m) > thr;
    out.ptr<std::uint16_t>(y)[x] = static_cast<std::uint16_t>(far ? m : a);
    replaced += far;
  };
  for (int y = y0; y < y1; ++y) {
    // The border rows replicate themselves (cv::medianBlur's border), so they take the same path.
    const std::uint16_t* r0 = in.ptr<std::uint16_t>(std::max(y - 1, 0));
    const std::uint16_t* r1 = in.ptr<std::uint16_t>(y);
    const std::uint16_t* r2 = in.ptr<std::uint16_t>(std::min(y + 1, H - 1));
    std::uint16_t* o = out.ptr<std::uint16_t>(y);
    scalarAt(0, y);
    int x = 1;
    for (; x + 16 < W; x += 16) replaced += replaceBlock(r0, r1, r2, o, x, 0, vthr);
    if (x < W - 1) replaced += replaceBlock(r0, r1, r2, o, W - 17, x - (W - 17), vthr);
    scalarAt(W - 1, y);
  }
  // GCC's automatic vzeroupper missed this function's return (its loop calls the scalar border
  // median); the dirty upper halves then slowed every SSE instruction after it: the fixed-pattern
  // correction, the pyramid and the gyro prediction took 0.15 ms more per frame in the frontend.
  _mm256_zeroupper();
  return replaced;
}
#endif

}  // namespace

int correctDefectivePixels(const cv::Mat& in, cv::Mat& out, const DefectPixelConfig& config, cv::Mat* scratch,
                           WorkerPool* pool) {
#ifdef TPTIO_AVX2_DISPATCH
  if (config.simd && in.type() == CV_16UC1 && in.rows >= 2 && in.cols >= 18 && cpuHasAvx2Fma() && in.data != out.data) {
    const int thr = replacementThreshold(config, medianResidualAvx2(in));
    out.create(in.size(), in.type());
    std::atomic<int> replaced{0};
    parallelBands(pool, in.rows, [&](int r0, int r1) { replaced += replaceFarAvx2(in, out, thr, r0, r1); });
    return replaced.load();
  }
#endif
  cv::Mat local;
  cv::Mat& med = scratch ? *scratch : local;
  cv::medianBlur(in, med, 3);
  // Robust sigma of the residual from a sparse sample: 1.4826 * median |I - med|.
  const bool u16 = in.depth() == CV_16U;
  const int thr =
      replacementThreshold(config, u16 ? medianResidual<unsigned short>(in, med) : medianResidual<unsigned char>(in, med));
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
