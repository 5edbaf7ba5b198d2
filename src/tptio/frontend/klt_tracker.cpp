#include "tptio/frontend/klt_tracker.h"

#include <Eigen/Eigenvalues>
#include <Eigen/Geometry>
#include <algorithm>
#include <array>
#include <cmath>
#include <limits>
#include <stdexcept>

#include "tptio/core/simd.h"

namespace tptio {

namespace {
constexpr int kMaxPoints = 232;  // Square15 (225) padded to a multiple of 8

// ---- Kernels: scalar (the reference) and AVX2+FMA (x86-64 with GCC/Clang, selected at run time) ----
//
// sampleWarped: a_i = I(R(theta) o_i + t) for the n pattern points (bilinear), their sum; false
// as soon as a point leaves [0, xmax] x [0, ymax].
// sampleTemplate: a_i = I(c + o_i) and the central-difference gradient (gx, gy) of the bilinear
// image there, as G0 = gx, G1 = gy, G2 = -oy gx + ox gy (d x_i / d(v, theta) at identity);
// false when a point leaves [1, xmax] x [1, ymax].
// The SIMD versions run over the padded points (padding = the center, always inside when the
// pattern is) and exclude the padding from every sum.

/// The warp of the pattern into the target: x = m00 ox + m01 oy + tx, y = m10 ox + m11 oy + ty.
struct Warp2 {
  float m00, m01, m10, m11, tx, ty;
};

bool sampleWarpedScalar(const float* data, int stride, float xmax, float ymax, const float* px, const float* py,
                        int n, const Warp2& w, float* a, float* sum) {
  float acc = 0;
  for (int i = 0; i < n; ++i) {
    const float ox = px[i], oy = py[i];
    const float x = w.m00 * ox + w.m01 * oy + w.tx, y = w.m10 * ox + w.m11 * oy + w.ty;
    if (!(x >= 0.f && y >= 0.f && x <= xmax && y <= ymax)) return false;
    a[i] = sampleBilinear(data, stride, x, y);
    acc += a[i];
  }
  *sum = acc;
  return true;
}

bool sampleTemplateScalar(const float* data, int stride, float xmax, float ymax, const float* px, const float* py,
                          int n, float cx, float cy, float* a, float* G0, float* G1, float* G2) {
  for (int i = 0; i < n; ++i) {
    const float ox = px[i], oy = py[i];
    const float x = cx + ox, y = cy + oy;
    if (!(x >= 1.0f && y >= 1.0f && x <= xmax && y <= ymax)) return false;
    a[i] = sampleBilinear(data, stride, x, y);
    const float gx = 0.5f * (sampleBilinear(data, stride, x + 1, y) - sampleBilinear(data, stride, x - 1, y));
    const float gy = 0.5f * (sampleBilinear(data, stride, x, y + 1) - sampleBilinear(data, stride, x, y - 1));
    G0[i] = gx;
    G1[i] = gy;
    G2[i] = -oy * gx + ox * gy;
  }
  return true;
}

// Gauss-Newton right-hand side b = J^T r, r_i = a_i * scale + offset - t_i.
void residualScalar(const float* a, const float* tv, const float* J, int n, int padded, float scale, float offset,
                    float b[3]) {
  const float *J0 = J, *J1 = J + padded, *J2 = J + 2 * padded;
  float b0 = 0, b1 = 0, b2 = 0;
  for (int i = 0; i < n; ++i) {
    const float r = a[i] * scale + offset - tv[i];
    b0 += J0[i] * r;
    b1 += J1[i] * r;
    b2 += J2[i] * r;
  }
  b[0] = b0;
  b[1] = b1;
  b[2] = b2;
}

float sumSquaredDeviationScalar(const float* a, int n, float mean) {
  float var = 0;
  for (int i = 0; i < n; ++i) var += (a[i] - mean) * (a[i] - mean);
  return var;
}

#ifdef TPTIO_AVX2_DISPATCH
#define TPTIO_KLT_AVX2 1

TPTIO_AVX2_FN inline float hsum(__m256 v) {
  __m128 lo = _mm_add_ps(_mm256_castps256_ps128(v), _mm256_extractf128_ps(v, 1));
  lo = _mm_add_ps(lo, _mm_movehl_ps(lo, lo));
  lo = _mm_add_ss(lo, _mm_movehdup_ps(lo));
  return _mm_cvtss_f32(lo);
}
/// All-ones in the lanes k + j < n.
TPTIO_AVX2_FN inline __m256 laneMask(int k, int n) {
  const __m256i lane = _mm256_setr_epi32(0, 1, 2, 3, 4, 5, 6, 7);
  return _mm256_castsi256_ps(_mm256_cmpgt_epi32(_mm256_set1_epi32(n - k), lane));
}
TPTIO_AVX2_FN inline __m256 lerp(__m256 a, __m256 b, __m256 f) { return _mm256_fmadd_ps(f, _mm256_sub_ps(b, a), a); }
TPTIO_AVX2_FN inline __m256 bilerp(__m256 p00, __m256 p01, __m256 p10, __m256 p11, __m256 fx, __m256 fy) {
  return lerp(lerp(p00, p01, fx), lerp(p10, p11, fx), fy);
}
/// q[j] = (c0_j, c1_j, c2_j, c3_j) for the 8 lanes j -> the four column vectors.
TPTIO_AVX2_FN inline void transpose8x4(const __m128 q[8], __m256* c0, __m256* c1, __m256* c2, __m256* c3) {
  const __m256 r0 = _mm256_insertf128_ps(_mm256_castps128_ps256(q[0]), q[4], 1);
  const __m256 r1 = _mm256_insertf128_ps(_mm256_castps128_ps256(q[1]), q[5], 1);
  const __m256 r2 = _mm256_insertf128_ps(_mm256_castps128_ps256(q[2]), q[6], 1);
  const __m256 r3 = _mm256_insertf128_ps(_mm256_castps128_ps256(q[3]), q[7], 1);
  const __m256d t0 = _mm256_castps_pd(_mm256_unpacklo_ps(r0, r1)), t1 = _mm256_castps_pd(_mm256_unpackhi_ps(r0, r1));
  const __m256d t2 = _mm256_castps_pd(_mm256_unpacklo_ps(r2, r3)), t3 = _mm256_castps_pd(_mm256_unpackhi_ps(r2, r3));
  *c0 = _mm256_castpd_ps(_mm256_unpacklo_pd(t0, t2));
  *c1 = _mm256_castpd_ps(_mm256_unpackhi_pd(t0, t2));
  *c2 = _mm256_castpd_ps(_mm256_unpacklo_pd(t1, t3));
  *c3 = _mm256_castpd_ps(_mm256_unpackhi_pd(t1, t3));
}
/// (p[0], p[1], p[stride], p[stride + 1]): the 2x2 pixels of a bilinear sample. 64-bit loads
/// through _mm_loadl_epi64 (an unaligned type; _mm_load_sd on a float* is a misaligned double load).
TPTIO_AVX2_FN inline __m128 loadQuad(const float* p, int stride) {
  return _mm_loadh_pi(_mm_castsi128_ps(_mm_loadl_epi64(reinterpret_cast<const __m128i*>(p))),
                      reinterpret_cast<const __m64*>(p + stride));
}
/// Lanes of (x, y) inside [lo, xmax] x [lo, ymax] (false for NaN).
TPTIO_AVX2_FN inline bool allInside(__m256 x, __m256 y, __m256 lo, __m256 xmax, __m256 ymax) {
  const __m256 in = _mm256_and_ps(_mm256_and_ps(_mm256_cmp_ps(x, lo, _CMP_GE_OQ), _mm256_cmp_ps(y, lo, _CMP_GE_OQ)),
                                  _mm256_and_ps(_mm256_cmp_ps(x, xmax, _CMP_LE_OQ), _mm256_cmp_ps(y, ymax, _CMP_LE_OQ)));
  return _mm256_movemask_ps(in) == 0xFF;
}

/// Warp2 broadcast to 8 lanes.
struct Warp2x8 {
  __m256 m00, m01, m10, m11, tx, ty;
  TPTIO_AVX2_FN explicit Warp2x8(const Warp2& w)
      : m00(_mm256_set1_ps(w.m00)), m01(_mm256_set1_ps(w.m01)), m10(_mm256_set1_ps(w.m10)),
        m11(_mm256_set1_ps(w.m11)), tx(_mm256_set1_ps(w.tx)), ty(_mm256_set1_ps(w.ty)) {}
};

/// Bilinear samples of the 8 pattern points (px[0..7], py[0..7]) under the warp x = M o + t;
/// false when one leaves [0, xmax] x [0, ymax].
TPTIO_AVX2_FN inline bool sampleWarped8(const float* data, int stride, __m256 vxmax, __m256 vymax, const float* px,
                                        const float* py, const Warp2x8& w, __m256* v) {
  const __m256 ox = _mm256_loadu_ps(px), oy = _mm256_loadu_ps(py);
  const __m256 x = _mm256_add_ps(_mm256_add_ps(_mm256_mul_ps(w.m00, ox), _mm256_mul_ps(w.m01, oy)), w.tx);
  const __m256 y = _mm256_add_ps(_mm256_add_ps(_mm256_mul_ps(w.m10, ox), _mm256_mul_ps(w.m11, oy)), w.ty);
  if (!allInside(x, y, _mm256_setzero_ps(), vxmax, vymax)) return false;
  const __m256i ix = _mm256_cvttps_epi32(x), iy = _mm256_cvttps_epi32(y);  // x, y >= 0: truncation = floor
  const __m256 fx = _mm256_sub_ps(x, _mm256_cvtepi32_ps(ix)), fy = _mm256_sub_ps(y, _mm256_cvtepi32_ps(iy));
  // Per lane two 64-bit loads of the 2x2 pixels, then a transpose: faster than AVX2 gathers
  // (measured on Zen 4: 4 gathers of 8 ~2x slower, 64-bit pair gathers ~1.4x).
  alignas(32) std::int32_t idx[8];
  _mm256_store_si256(reinterpret_cast<__m256i*>(idx),
                     _mm256_add_epi32(_mm256_mullo_epi32(iy, _mm256_set1_epi32(stride)), ix));
  __m128 q[8];
  for (int j = 0; j < 8; ++j) q[j] = loadQuad(data + idx[j], stride);
  __m256 p00, p01, p10, p11;
  transpose8x4(q, &p00, &p01, &p10, &p11);
  *v = bilerp(p00, p01, p10, p11, fx, fy);
  return true;
}

TPTIO_AVX2_FN bool sampleWarpedAvx2(const float* data, int stride, float xmax, float ymax, const float* px,
                                    const float* py, int n, int padded, const Warp2& warp, float* a, float* sum) {
  const Warp2x8 w(warp);
  const __m256 vxmax = _mm256_set1_ps(xmax), vymax = _mm256_set1_ps(ymax);
  __m256 acc = _mm256_setzero_ps();
  for (int k = 0; k < padded; k += 8) {
    __m256 v;
    if (!sampleWarped8(data, stride, vxmax, vymax, px + k, py + k, w, &v)) return false;
    _mm256_storeu_ps(a + k, v);
    acc = _mm256_add_ps(acc, k + 8 <= n ? v : _mm256_and_ps(v, laneMask(k, n)));
  }
  *sum = hsum(acc);
  return true;
}

TPTIO_AVX2_FN bool sampleTemplateAvx2(const float* data, int stride, float xmax, float ymax, const float* px,
                                      const float* py, int padded, float cx, float cy, float* a, float* G0, float* G1,
                                      float* G2) {
  const __m256 vcx = _mm256_set1_ps(cx), vcy = _mm256_set1_ps(cy);
  const __m256 lo = _mm256_set1_ps(1.0f), vxmax = _mm256_set1_ps(xmax), vymax = _mm256_set1_ps(ymax);
  const __m256 half = _mm256_set1_ps(0.5f);
  const __m256i vstride = _mm256_set1_epi32(stride);
  for (int k = 0; k < padded; k += 8) {
    const __m256 ox = _mm256_loadu_ps(px + k), oy = _mm256_loadu_ps(py + k);
    const __m256 x = _mm256_add_ps(vcx, ox), y = _mm256_add_ps(vcy, oy);
    if (!allInside(x, y, lo, vxmax, vymax)) return false;
    const __m256i ix = _mm256_cvttps_epi32(x), iy = _mm256_cvttps_epi32(y);
    const __m256 fx = _mm256_sub_ps(x, _mm256_cvtepi32_ps(ix)), fy = _mm256_sub_ps(y, _mm256_cvtepi32_ps(iy));
    // The 4x4 neighbourhood minus its corners: the bilinear samples at (x, y), (x +- 1, y) and
    // (x, y +- 1) share the fractional parts, so they are the same weights on shifted pixels.
    // Per lane: columns ix-1..ix+2 of rows iy and iy+1, columns ix, ix+1 of rows iy-1 and iy+2.
    alignas(32) std::int32_t idx[8];
    _mm256_store_si256(reinterpret_cast<__m256i*>(idx), _mm256_add_epi32(_mm256_mullo_epi32(iy, vstride), ix));
    __m128 q0[8], q1[8], qv[8];
    for (int j = 0; j < 8; ++j) {
      const float* p = data + idx[j];
      q0[j] = _mm_loadu_ps(p - 1);
      q1[j] = _mm_loadu_ps(p + stride - 1);
      qv[j] = _mm_loadh_pi(_mm_castsi128_ps(_mm_loadl_epi64(reinterpret_cast<const __m128i*>(p - stride))),
                           reinterpret_cast<const __m64*>(p + 2 * stride));
    }
    __m256 l0, c00, c01, r0, l1, c10, c11, r1, t0, t1, d0, d1;
    transpose8x4(q0, &l0, &c00, &c01, &r0);
    transpose8x4(q1, &l1, &c10, &c11, &r1);
    transpose8x4(qv, &t0, &t1, &d0, &d1);
    const __m256 v = bilerp(c00, c01, c10, c11, fx, fy);
    const __m256 gx = _mm256_mul_ps(half, _mm256_sub_ps(bilerp(c01, r0, c11, r1, fx, fy), bilerp(l0, c00, l1, c10, fx, fy)));
    const __m256 gy = _mm256_mul_ps(half, _mm256_sub_ps(bilerp(c10, c11, d0, d1, fx, fy), bilerp(t0, t1, c00, c01, fx, fy)));
    _mm256_storeu_ps(a + k, v);
    _mm256_storeu_ps(G0 + k, gx);
    _mm256_storeu_ps(G1 + k, gy);
    _mm256_storeu_ps(G2 + k, _mm256_sub_ps(_mm256_mul_ps(ox, gy), _mm256_mul_ps(oy, gx)));
  }
  return true;
}

/// One Gauss-Newton iteration's image work in a single pass: samples the warped pattern and
/// accumulates, with d_i = a_i - ref (ref = the first sample, which keeps the one-pass variance
/// well conditioned), S1 = sum d_i, S2 = sum d_i^2 and P_k = sum_i J_ki d_i. False when a point
/// leaves [0, xmax] x [0, ymax].
TPTIO_AVX2_FN bool sampleAccumulateAvx2(const float* data, int stride, float xmax, float ymax, const float* px,
                                        const float* py, int n, int padded, const Warp2& warp,
                                        const float* J, float* ref_out, float* s1, float* s2, float P[3]) {
  const Warp2x8 w(warp);
  const __m256 vxmax = _mm256_set1_ps(xmax), vymax = _mm256_set1_ps(ymax);
  __m256 acc1 = _mm256_setzero_ps(), acc2 = _mm256_setzero_ps();
  __m256 p0 = _mm256_setzero_ps(), p1 = _mm256_setzero_ps(), p2 = _mm256_setzero_ps();
  __m256 vref = _mm256_setzero_ps();
  for (int k = 0; k < padded; k += 8) {
    __m256 v;
    if (!sampleWarped8(data, stride, vxmax, vymax, px + k, py + k, w, &v)) return false;
    if (k == 0) vref = _mm256_permutevar8x32_ps(v, _mm256_setzero_si256());  // broadcast lane 0
    __m256 d = _mm256_sub_ps(v, vref);
    p0 = _mm256_fmadd_ps(_mm256_loadu_ps(J + k), d, p0);  // J = 0 in the padding
    p1 = _mm256_fmadd_ps(_mm256_loadu_ps(J + padded + k), d, p1);
    p2 = _mm256_fmadd_ps(_mm256_loadu_ps(J + 2 * padded + k), d, p2);
    if (k + 8 > n) d = _mm256_and_ps(d, laneMask(k, n));
    acc1 = _mm256_add_ps(acc1, d);
    acc2 = _mm256_fmadd_ps(d, d, acc2);
  }
  *ref_out = _mm256_cvtss_f32(vref);
  *s1 = hsum(acc1);
  *s2 = hsum(acc2);
  P[0] = hsum(p0);
  P[1] = hsum(p1);
  P[2] = hsum(p2);
  return true;
}

TPTIO_AVX2_FN inline __m256d lowToDouble(__m256 v) { return _mm256_cvtps_pd(_mm256_castps256_ps128(v)); }
TPTIO_AVX2_FN inline __m256d highToDouble(__m256 v) { return _mm256_cvtps_pd(_mm256_extractf128_ps(v, 1)); }
TPTIO_AVX2_FN inline double hsumd(__m256d v) {
  __m128d s = _mm_add_pd(_mm256_castpd256_pd128(v), _mm256_extractf128_pd(v, 1));
  return _mm_cvtsd_f64(_mm_add_sd(s, _mm_unpackhi_pd(s, s)));
}

/// The normalized template, its Jacobian (zero padding) and the 6 distinct Hessian entries
/// (h00 h01 h02 h11 h12 h22, double) from the samples and gradients; the arithmetic of
/// PatchTracker::makeTemplate's reference path (double sums for the mean, variance and Hessian).
/// False for a flat patch.
TPTIO_AVX2_FN bool normalizeTemplateAvx2(const float* a, const float* G0, const float* G1, const float* G2, int n,
                                         int padded, bool affine, float* v, float* J0, float* J1, float* J2,
                                         double h[6], double* norm, float sums[6]) {
  __m256d sum_d = _mm256_setzero_pd();
  __m256 g0 = _mm256_setzero_ps(), g1 = _mm256_setzero_ps(), g2 = _mm256_setzero_ps();
  for (int k = 0; k < padded; k += 8) {
    const __m256 m = laneMask(k, n);
    const __m256 x = _mm256_and_ps(_mm256_loadu_ps(a + k), m);
    sum_d = _mm256_add_pd(sum_d, _mm256_add_pd(lowToDouble(x), highToDouble(x)));
    g0 = _mm256_add_ps(g0, _mm256_and_ps(_mm256_loadu_ps(G0 + k), m));
    g1 = _mm256_add_ps(g1, _mm256_and_ps(_mm256_loadu_ps(G1 + k), m));
    g2 = _mm256_add_ps(g2, _mm256_and_ps(_mm256_loadu_ps(G2 + k), m));
  }
  const float mean = static_cast<float>(hsumd(sum_d) / n);
  const __m256 vmean = _mm256_set1_ps(mean);
  const __m256 gb0 = _mm256_set1_ps(hsum(g0) / n), gb1 = _mm256_set1_ps(hsum(g1) / n), gb2 = _mm256_set1_ps(hsum(g2) / n);
  if (affine) {
    __m256d var_d = _mm256_setzero_pd();
    for (int k = 0; k < padded; k += 8) {
      const __m256 d = _mm256_and_ps(_mm256_sub_ps(_mm256_loadu_ps(a + k), vmean), laneMask(k, n));
      const __m256d lo = lowToDouble(d), hi = highToDouble(d);
      var_d = _mm256_fmadd_pd(lo, lo, _mm256_fmadd_pd(hi, hi, var_d));
    }
    const double var = hsumd(var_d);
    if (var < 1e-6 * n) return false;  // flat patch (counts are >= 1 apart when textured)
    *norm = std::sqrt(var);
    const __m256 inv_norm = _mm256_set1_ps(static_cast<float>(1.0 / std::sqrt(var)));
    __m256 tg0 = _mm256_setzero_ps(), tg1 = _mm256_setzero_ps(), tg2 = _mm256_setzero_ps();
    for (int k = 0; k < padded; k += 8) {
      const __m256 t =
          _mm256_and_ps(_mm256_mul_ps(_mm256_sub_ps(_mm256_loadu_ps(a + k), vmean), inv_norm), laneMask(k, n));
      _mm256_storeu_ps(v + k, t);
      tg0 = _mm256_fmadd_ps(t, _mm256_loadu_ps(G0 + k), tg0);
      tg1 = _mm256_fmadd_ps(t, _mm256_loadu_ps(G1 + k), tg1);
      tg2 = _mm256_fmadd_ps(t, _mm256_loadu_ps(G2 + k), tg2);
    }
    const __m256 vt0 = _mm256_set1_ps(hsum(tg0)), vt1 = _mm256_set1_ps(hsum(tg1)), vt2 = _mm256_set1_ps(hsum(tg2));
    // d t_i = (dG_i - dGbar)/s - t_i (sum_j t_j dG_j)/s.
    for (int k = 0; k < padded; k += 8) {
      const __m256 m = laneMask(k, n), t = _mm256_loadu_ps(v + k);
      _mm256_storeu_ps(J0 + k, _mm256_and_ps(_mm256_mul_ps(_mm256_fnmadd_ps(t, vt0, _mm256_sub_ps(_mm256_loadu_ps(G0 + k), gb0)), inv_norm), m));
      _mm256_storeu_ps(J1 + k, _mm256_and_ps(_mm256_mul_ps(_mm256_fnmadd_ps(t, vt1, _mm256_sub_ps(_mm256_loadu_ps(G1 + k), gb1)), inv_norm), m));
      _mm256_storeu_ps(J2 + k, _mm256_and_ps(_mm256_mul_ps(_mm256_fnmadd_ps(t, vt2, _mm256_sub_ps(_mm256_loadu_ps(G2 + k), gb2)), inv_norm), m));
    }
  } else {
    if (!(mean > 1e-6f)) return false;
    *norm = mean;
    const __m256 inv_mean = _mm256_set1_ps(1.0f / mean);
    // t_i = a_i / m:  d t_i = dG_i / m - t_i dGbar / m.
    for (int k = 0; k < padded; k += 8) {
      const __m256 m = laneMask(k, n);
      const __m256 t = _mm256_and_ps(_mm256_mul_ps(_mm256_loadu_ps(a + k), inv_mean), m);
      _mm256_storeu_ps(v + k, t);
      _mm256_storeu_ps(J0 + k, _mm256_and_ps(_mm256_mul_ps(_mm256_fnmadd_ps(t, gb0, _mm256_loadu_ps(G0 + k)), inv_mean), m));
      _mm256_storeu_ps(J1 + k, _mm256_and_ps(_mm256_mul_ps(_mm256_fnmadd_ps(t, gb1, _mm256_loadu_ps(G1 + k)), inv_mean), m));
      _mm256_storeu_ps(J2 + k, _mm256_and_ps(_mm256_mul_ps(_mm256_fnmadd_ps(t, gb2, _mm256_loadu_ps(G2 + k)), inv_mean), m));
    }
  }
  __m256d hd[6];
  for (auto& x : hd) x = _mm256_setzero_pd();
  __m256 sj0 = _mm256_setzero_ps(), sj1 = _mm256_setzero_ps(), sj2 = _mm256_setzero_ps();
  __m256 sv0 = _mm256_setzero_ps(), sv1 = _mm256_setzero_ps(), sv2 = _mm256_setzero_ps();
  for (int k = 0; k < padded; k += 8) {
    const __m256 j0 = _mm256_loadu_ps(J0 + k), j1 = _mm256_loadu_ps(J1 + k), j2 = _mm256_loadu_ps(J2 + k);
    const __m256 t = _mm256_loadu_ps(v + k);  // J and v are zero in the padding
    sj0 = _mm256_add_ps(sj0, j0);
    sj1 = _mm256_add_ps(sj1, j1);
    sj2 = _mm256_add_ps(sj2, j2);
    sv0 = _mm256_fmadd_ps(j0, t, sv0);
    sv1 = _mm256_fmadd_ps(j1, t, sv1);
    sv2 = _mm256_fmadd_ps(j2, t, sv2);
    for (int half = 0; half < 2; ++half) {
      const __m256d x0 = half ? highToDouble(j0) : lowToDouble(j0);
      const __m256d x1 = half ? highToDouble(j1) : lowToDouble(j1);
      const __m256d x2 = half ? highToDouble(j2) : lowToDouble(j2);
      hd[0] = _mm256_fmadd_pd(x0, x0, hd[0]);
      hd[1] = _mm256_fmadd_pd(x0, x1, hd[1]);
      hd[2] = _mm256_fmadd_pd(x0, x2, hd[2]);
      hd[3] = _mm256_fmadd_pd(x1, x1, hd[3]);
      hd[4] = _mm256_fmadd_pd(x1, x2, hd[4]);
      hd[5] = _mm256_fmadd_pd(x2, x2, hd[5]);
    }
  }
  for (int e = 0; e < 6; ++e) h[e] = hsumd(hd[e]);
  sums[0] = hsum(sj0);
  sums[1] = hsum(sj1);
  sums[2] = hsum(sj2);
  sums[3] = hsum(sv0);
  sums[4] = hsum(sv1);
  sums[5] = hsum(sv2);
  return true;
}

/// The final check's ZNCC of the warped pattern against the template values tv (zero in the
/// padding), sampling and summing in one pass (the reference samples, then sums in a scalar
/// loop): with d_i = a_i - a_0 and e_i = t_i - t_0, cov = sum d e - (sum d)(sum e) / n etc.
/// False when a point leaves [0, xmax] x [0, ymax].
TPTIO_AVX2_FN bool sampleZnccAvx2(const float* data, int stride, float xmax, float ymax, const float* px,
                                  const float* py, int n, int padded, const Warp2& warp,
                                  const float* tv, float* zncc) {
  const Warp2x8 w(warp);
  const __m256 vxmax = _mm256_set1_ps(xmax), vymax = _mm256_set1_ps(ymax);
  __m256 sd = _mm256_setzero_ps(), sdd = _mm256_setzero_ps(), sdt = _mm256_setzero_ps();
  __m256 st = _mm256_setzero_ps(), stt = _mm256_setzero_ps(), vref = _mm256_setzero_ps();
  const __m256 tref = _mm256_set1_ps(tv[0]);  // mean-normalized values are ~1: one-pass sums need a reference
  for (int k = 0; k < padded; k += 8) {
    __m256 v;
    if (!sampleWarped8(data, stride, vxmax, vymax, px + k, py + k, w, &v)) return false;
    if (k == 0) vref = _mm256_permutevar8x32_ps(v, _mm256_setzero_si256());
    __m256 d = _mm256_sub_ps(v, vref);
    __m256 t = _mm256_sub_ps(_mm256_loadu_ps(tv + k), tref);
    if (k + 8 > n) {
      const __m256 m = laneMask(k, n);
      d = _mm256_and_ps(d, m);
      t = _mm256_and_ps(t, m);
    }
    sd = _mm256_add_ps(sd, d);
    sdd = _mm256_fmadd_ps(d, d, sdd);
    sdt = _mm256_fmadd_ps(d, t, sdt);
    st = _mm256_add_ps(st, t);
    stt = _mm256_fmadd_ps(t, t, stt);
  }
  const float S = hsum(sd), T = hsum(st);
  const float saa = hsum(sdd) - S * S / n, stt_c = hsum(stt) - T * T / n, sat = hsum(sdt) - S * T / n;
  *zncc = (saa > 0 && stt_c > 0) ? sat / std::sqrt(saa * stt_c) : 0.f;
  return true;
}
#endif

}  // namespace

namespace {

/// The Gauss-Newton Hessian's smallest eigenvalue is positive and above 1e-4 of its largest.
/// direct: the closed-form eigenvalues (Eigen's computeDirect), the fast path's choice.
template <int N>
bool wellConditioned(const Eigen::Matrix<double, N, N>& H, bool direct) {
  Eigen::SelfAdjointEigenSolver<Eigen::Matrix<double, N, N>> es;
  if (direct)
    es.computeDirect(H, Eigen::EigenvaluesOnly);
  else
    es.compute(H, Eigen::EigenvaluesOnly);
  const auto ev = es.eigenvalues();
  return ev(0) > 1e-4 * ev(N - 1) && ev(N - 1) > 0;
}

}  // namespace

bool kltSimdAvailable() { return cpuHasAvx2Fma(); }

PatchPatternType parsePatchPattern(const std::string& name) {
  if (name == "disc52") return PatchPatternType::Disc52;
  if (name == "square9") return PatchPatternType::Square9;
  if (name == "square11") return PatchPatternType::Square11;
  if (name == "square13") return PatchPatternType::Square13;
  if (name == "square15") return PatchPatternType::Square15;
  throw std::invalid_argument("unknown patch pattern '" + name + "' (disc52, square9, square11, square13, square15)");
}
std::string toString(PatchPatternType p) {
  switch (p) {
    case PatchPatternType::Disc52: return "disc52";
    case PatchPatternType::Square9: return "square9";
    case PatchPatternType::Square11: return "square11";
    case PatchPatternType::Square13: return "square13";
    case PatchPatternType::Square15: return "square15";
  }
  return "?";
}
std::string toString(WarpModel w) { return w == WarpModel::SE2 ? "se2" : "translation"; }
std::string toString(PhotometricModel m) {
  return m == PhotometricModel::Affine ? "affine" : "mean-normalized";
}
WarpModel parseWarpModel(const std::string& name) {
  if (name == "translation") return WarpModel::Translation;
  if (name == "se2") return WarpModel::SE2;
  throw std::invalid_argument("unknown warp '" + name + "' (translation, se2)");
}
PhotometricModel parsePhotometricModel(const std::string& name) {
  if (name == "affine") return PhotometricModel::Affine;
  if (name == "mean-normalized") return PhotometricModel::MeanNormalized;
  throw std::invalid_argument("unknown photometric model '" + name + "' (affine, mean-normalized)");
}
const char* toString(TrackStatus s) {
  switch (s) {
    case TrackStatus::Ok: return "ok";
    case TrackStatus::OutOfImage: return "out_of_image";
    case TrackStatus::NotConverged: return "not_converged";
    case TrackStatus::LowZncc: return "low_zncc";
    case TrackStatus::BadTemplate: return "bad_template";
  }
  return "?";
}

std::vector<Eigen::Vector2f> makePatchPattern(PatchPatternType type, float spacing) {
  std::vector<Eigen::Vector2f> p;
  if (type == PatchPatternType::Disc52) {
    for (int iy = 0; iy < 8; ++iy)
      for (int ix = 0; ix < 8; ++ix) {
        const float x = ix - 3.5f, y = iy - 3.5f;
        if (std::abs(x) + std::abs(y) > 5.5f) continue;  // 3 points off each corner
        p.emplace_back(x * spacing, y * spacing);
      }
  } else {
    const int h = type == PatchPatternType::Square9    ? 4
                  : type == PatchPatternType::Square11 ? 5
                  : type == PatchPatternType::Square13 ? 6
                                                       : 7;
    for (int y = -h; y <= h; ++y)
      for (int x = -h; x <= h; ++x) p.emplace_back(x * spacing, y * spacing);
  }
  return p;
}

void PatchTemplates::reset(int slots, int levels, int points) {
  slots_ = slots;
  levels_ = levels;
  points_ = points;
  padded_ = padPoints(points);
  const std::size_t n = static_cast<std::size_t>(slots) * levels;
  if (values_.size() < n * padded_) values_.resize(n * padded_);
  if (jac_.size() < n * padded_ * 3) jac_.resize(n * padded_ * 3);
  if (sums_.size() < n * 6) sums_.resize(n * 6);
  if (hinv_.size() < n * 9) hinv_.resize(n * 9);
  if (hinv_prior_.size() < n * 9) hinv_prior_.resize(n * 9);
  if (angle_prior_.size() < n) angle_prior_.resize(n);
  if (position_std_.size() < n) position_std_.resize(n);
  if (valid_.size() < n) valid_.resize(n);
  if (finest_.size() < static_cast<std::size_t>(slots)) finest_.resize(static_cast<std::size_t>(slots));
  std::fill(valid_.begin(), valid_.begin() + n, 0);
}

void PatchTemplates::copySlot(const PatchTemplates& from, int from_slot, int to_slot) {
  if (from.levels_ != levels_ || from.padded_ != padded_ || from_slot < 0 || from_slot >= from.slots_ || to_slot < 0 ||
      to_slot >= slots_)
    throw std::invalid_argument("PatchTemplates::copySlot: different layouts or slot out of range");
  const std::size_t a = from.index(from_slot, 0), b = index(to_slot, 0), L = static_cast<std::size_t>(levels_);
  const std::size_t P = static_cast<std::size_t>(padded_);
  std::copy_n(&from.values_[a * P], L * P, &values_[b * P]);
  std::copy_n(&from.jac_[a * P * 3], L * P * 3, &jac_[b * P * 3]);
  std::copy_n(&from.sums_[a * 6], L * 6, &sums_[b * 6]);
  std::copy_n(&from.hinv_[a * 9], L * 9, &hinv_[b * 9]);
  std::copy_n(&from.hinv_prior_[a * 9], L * 9, &hinv_prior_[b * 9]);
  std::copy_n(&from.angle_prior_[a], L, &angle_prior_[b]);
  std::copy_n(&from.position_std_[a], L, &position_std_[b]);
  std::copy_n(&from.valid_[a], L, &valid_[b]);
  finest_[static_cast<std::size_t>(to_slot)] = from.finest_[static_cast<std::size_t>(from_slot)];
}

PatchTracker::PatchTracker(const KltConfig& config) : config_(config) {
  pattern_ = makePatchPattern(config.pattern, config.pattern_spacing);
  if (PatchTemplates::padPoints(static_cast<int>(pattern_.size())) > kMaxPoints)
    throw std::invalid_argument("pattern too large");
  for (const auto& o : pattern_) radius_ = std::max(radius_, o.norm());
  if (config_.levels < 1) config_.levels = 1;
  // The sparse lattice: grid indices k = o / spacing with k - k_max even on both axes (the
  // outermost rows and columns stay, so the footprint is the same).
  const float spacing = config_.pattern_spacing > 0 ? config_.pattern_spacing : 1.f;
  int k_max = 0;
  for (const auto& o : pattern_)
    k_max = std::max({k_max, static_cast<int>(std::lround(std::abs(o.x()) / spacing)),
                      static_cast<int>(std::lround(std::abs(o.y()) / spacing))});
  std::vector<Eigen::Vector2f> sparse;
  for (const auto& o : pattern_) {
    const long kx = std::lround(o.x() / spacing), ky = std::lround(o.y() / spacing);
    if ((kx - k_max) % 2 == 0 && (ky - k_max) % 2 == 0) sparse.push_back(o);
  }
  auto fill = [](const std::vector<Eigen::Vector2f>& pts, Lattice& l) {
    l.n = static_cast<int>(pts.size());
    l.padded = PatchTemplates::padPoints(l.n);
    l.px.assign(l.padded, 0.f);
    l.py.assign(l.padded, 0.f);
    for (int i = 0; i < l.n; ++i) {
      l.px[i] = pts[i].x();
      l.py[i] = pts[i].y();
    }
  };
  fill(pattern_, full_);
  fill(sparse.size() >= 8 ? sparse : pattern_, sparse_);  // too few for a 3-parameter fit: keep them all
  simd_ = config_.simd && kltSimdAvailable();
}

bool PatchTracker::makeTemplate(const ImagePyramid& pyr, const Eigen::Vector2f& uv,
                                PatchTemplates& out, int slot) const {
  const int levels = std::min(pyr.levels(), out.levels());
  for (int l = 0; l < out.levels(); ++l) out.setValid(slot, l, false);
  for (int l = 0; l < levels; ++l) makeLevel(pyr, uv, out, slot, l, lattice(l, 0));
  out.setFinestLevel(slot, 0);
  return out.valid(slot, 0);
}

bool PatchTracker::makeLevel(const ImagePyramid& pyr, const Eigen::Vector2f& uv, PatchTemplates& out, int slot,
                             int l, const Lattice& lat) const {
  const bool se2 = config_.warp == WarpModel::SE2;
  out.setValid(slot, l, false);
  alignas(32) std::array<float, kMaxPoints> a;
  alignas(32) std::array<float, kMaxPoints * 3> G;  // SoA: gx | gy | d/dtheta, np each
  const int n = lat.n, np = lat.padded;
  const float* px = lat.px.data();
  const float* py = lat.py.data();
  float* G0 = G.data();
  float* G1 = G0 + np;
  float* G2 = G1 + np;
  const cv::Mat& img = pyr.level(l);
  const float* data = img.ptr<float>();
  const int stride = static_cast<int>(img.step1());
  const float s = ImagePyramid::levelScale(l);
  const float cx = uv.x() * s, cy = uv.y() * s;
  // Central differences of the bilinear image need one extra pixel on each side.
  const float xmax = img.cols - 2.001f, ymax = img.rows - 2.001f;
#ifdef TPTIO_KLT_AVX2
  const bool inside = simd_ ? sampleTemplateAvx2(data, stride, xmax, ymax, px, py, np, cx, cy, a.data(), G0, G1, G2)
                            : sampleTemplateScalar(data, stride, xmax, ymax, px, py, n, cx, cy, a.data(), G0, G1, G2);
#else
  const bool inside = sampleTemplateScalar(data, stride, xmax, ymax, px, py, n, cx, cy, a.data(), G0, G1, G2);
#endif
  if (!inside) return false;
  float* v = out.values(slot, l);
  float* J0 = out.jacobian(slot, l);
  float* J1 = J0 + np;
  float* J2 = J1 + np;
  double h00 = 0, h01 = 0, h02 = 0, h11 = 0, h12 = 0, h22 = 0;
  double norm = 1;  // what the raw samples are divided by: ||a - mean|| (affine) or mean
  float* sm = out.sums(slot, l);
#ifdef TPTIO_KLT_AVX2
  if (simd_) {
    double h[6];
    if (!normalizeTemplateAvx2(a.data(), G0, G1, G2, n, np, config_.photometric == PhotometricModel::Affine, v, J0,
                               J1, J2, h, &norm, sm))
      return false;
    h00 = h[0], h01 = h[1], h02 = h[2], h11 = h[3], h12 = h[4], h22 = h[5];
  } else
#endif
  {
    double sum = 0;
    float gsum[3] = {0, 0, 0};
    for (int i = 0; i < n; ++i) {
      sum += a[i];
      gsum[0] += G0[i];
      gsum[1] += G1[i];
      gsum[2] += G2[i];
    }
    const float mean = static_cast<float>(sum / n);
    const float gbar[3] = {gsum[0] / n, gsum[1] / n, gsum[2] / n};
    if (config_.photometric == PhotometricModel::Affine) {
      double var = 0;
      for (int i = 0; i < n; ++i) var += double(a[i] - mean) * double(a[i] - mean);
      if (var < 1e-6 * n) return false;  // flat patch (counts are >= 1 apart when textured)
      norm = std::sqrt(var);
      const float inv_norm = static_cast<float>(1.0 / std::sqrt(var));
      float tg[3] = {0, 0, 0};
      for (int i = 0; i < n; ++i) {
        v[i] = (a[i] - mean) * inv_norm;
        tg[0] += v[i] * G0[i];
        tg[1] += v[i] * G1[i];
        tg[2] += v[i] * G2[i];
      }
      // d t_i = (dG_i - dGbar)/s - t_i (sum_j t_j dG_j)/s.
      for (int i = 0; i < n; ++i) {
        J0[i] = (G0[i] - gbar[0] - v[i] * tg[0]) * inv_norm;
        J1[i] = (G1[i] - gbar[1] - v[i] * tg[1]) * inv_norm;
        J2[i] = (G2[i] - gbar[2] - v[i] * tg[2]) * inv_norm;
      }
    } else {
      if (!(mean > 1e-6f)) return false;
      norm = mean;
      const float inv_mean = 1.0f / mean;
      // t_i = a_i / m:  d t_i = dG_i / m - t_i dGbar / m.
      for (int i = 0; i < n; ++i) {
        v[i] = a[i] * inv_mean;
        J0[i] = (G0[i] - v[i] * gbar[0]) * inv_mean;
        J1[i] = (G1[i] - v[i] * gbar[1]) * inv_mean;
        J2[i] = (G2[i] - v[i] * gbar[2]) * inv_mean;
      }
    }
    for (int i = n; i < np; ++i) v[i] = J0[i] = J1[i] = J2[i] = 0.f;  // the kernels rely on zero padding
    // Gauss-Newton Hessian in double (the 6 distinct entries).
    for (int i = 0; i < n; ++i) {
      const double j0 = J0[i], j1 = J1[i], j2 = J2[i];
      h00 += j0 * j0;
      h01 += j0 * j1;
      h02 += j0 * j2;
      h11 += j1 * j1;
      h12 += j1 * j2;
      h22 += j2 * j2;
    }
    for (int k = 0; k < 6; ++k) sm[k] = 0.f;
    for (int i = 0; i < n; ++i) {
      sm[0] += J0[i];
      sm[1] += J1[i];
      sm[2] += J2[i];
      sm[3] += J0[i] * v[i];
      sm[4] += J1[i] * v[i];
      sm[5] += J2[i] * v[i];
    }
  }
  Eigen::Matrix3d H;
  H << h00, h01, h02, h01, h11, h12, h02, h12, h22;
  float* hi = out.hessianInverse(slot, l);
  Eigen::Map<Eigen::Matrix<float, 3, 3, Eigen::RowMajor>> Hi(hi);
  Hi.setZero();
  Eigen::Map<Eigen::Matrix<float, 3, 3, Eigen::RowMajor>> Hp(out.hessianInversePrior(slot, l));
  Hp.setZero();
  out.setAnglePrior(slot, l, 0.f);
  {
    // Translation std per unit of pixel noise: noise sigma on a raw sample is sigma / norm on
    // the normalized one, so cov(t) = (sigma / norm)^2 H_tt^-1 (the angle given, as the gyro gives it).
    const double lmin = 0.5 * (h00 + h11) - std::sqrt(0.25 * (h00 - h11) * (h00 - h11) + h01 * h01);
    out.setPositionStdPerNoise(slot, l, lmin > 0 ? static_cast<float>(1.0 / (norm * std::sqrt(lmin)))
                                                 : std::numeric_limits<float>::infinity());
  }
  if (se2) {
    // Scale the rotation column by the pattern radius so that the conditioning test compares
    // like units (pixels of motion at the patch rim).
    Eigen::Matrix3d D = Eigen::Vector3d(1, 1, radius_).asDiagonal();
    const Eigen::Matrix3d Hs = D.inverse() * H * D.inverse();
    if (!wellConditioned(Hs, simd_)) return false;
    Hi = H.inverse().cast<float>();
    if (config_.angle_prior_weight > 0) {
      // The guess angle as a prior, weighted relative to the patch's own rotation information.
      const double lambda = config_.angle_prior_weight * h22;
      Eigen::Matrix3d Hprior = H;
      Hprior(2, 2) += lambda;
      Hp = Hprior.inverse().cast<float>();
      out.setAnglePrior(slot, l, static_cast<float>(lambda));
    }
  } else {
    const Eigen::Matrix2d H2 = H.topLeftCorner<2, 2>();
    if (!wellConditioned(H2, simd_)) return false;
    Hi.topLeftCorner<2, 2>() = H2.inverse().cast<float>();
  }
  out.setValid(slot, l, true);
  return true;
}

bool PatchTracker::chooseFinestLevel(const ImagePyramid& pyr, const Eigen::Vector2f& uv, PatchTemplates& out,
                                     int slot, double noise_sigma) const {
  bool weak = config_.coarse_finish_std_px > 0 && noise_sigma > 0 && out.levels() > 1 && out.valid(slot, 1) &&
              !(noise_sigma * out.positionStdPerNoise(slot, 0) <= config_.coarse_finish_std_px);
  // Level 1 was made as an intermediate level; as the finest one it samples the whole pattern.
  if (weak && &lattice(1, 1) != &lattice(1, 0)) weak = makeLevel(pyr, uv, out, slot, 1, lattice(1, 1));
  out.setFinestLevel(slot, weak ? 1 : 0);
  return weak;
}

TrackResult PatchTracker::track(const ImagePyramid& target, const PatchTemplates& templates, int slot,
                                const Eigen::Vector2f& guess_uv, float guess_angle,
                                int coarsest_level, bool angle_prior, const Eigen::Matrix2f* shape,
                                int stop_level) const {
  TrackResult res;
  const bool se2 = config_.warp == WarpModel::SE2;
  const bool affine = config_.photometric == PhotometricModel::Affine;
  const bool prior = angle_prior && se2 && config_.angle_prior_weight > 0;
  const int top = std::max(0, std::min({coarsest_level, target.levels() - 1, templates.levels() - 1}));
  const int fin = std::min(templates.finestLevel(slot), top);
  if (!templates.valid(slot, fin)) return res;  // BadTemplate
  const int last = std::min(std::max(fin, stop_level), top);  // the loop's finest level (fin: the full alignment)

  float angle = guess_angle;
  // The warp's linear part M = S R(angle - guess_angle), S the given shape or R(guess_angle); the
  // increment composes as t <- t + M v.
  const Eigen::Matrix2f S = shape ? *shape : Eigen::Rotation2Df(guess_angle).toRotationMatrix();
  Warp2 W{};
  auto setLinear = [&]() {
    if (angle == guess_angle) {  // the translation warp always: M = S
      W.m00 = S(0, 0);
      W.m01 = S(0, 1);
      W.m10 = S(1, 0);
      W.m11 = S(1, 1);
      return;
    }
    const float c = std::cos(angle - guess_angle), s = std::sin(angle - guess_angle);
    W.m00 = S(0, 0) * c + S(0, 1) * s;
    W.m01 = -S(0, 0) * s + S(0, 1) * c;
    W.m10 = S(1, 0) * c + S(1, 1) * s;
    W.m11 = -S(1, 0) * s + S(1, 1) * c;
  };
  setLinear();
  const float s_top = ImagePyramid::levelScale(top);
  float& tx = W.tx;
  float& ty = W.ty;
  tx = guess_uv.x() * s_top;
  ty = guess_uv.y() * s_top;
  float last_step = std::numeric_limits<float>::infinity();
  alignas(32) std::array<float, kMaxPoints> a;
  auto sample = [&](const Lattice& lat, const float* data, int stride, float xmax, float ymax, float* sum) {
#ifdef TPTIO_KLT_AVX2
    if (simd_)
      return sampleWarpedAvx2(data, stride, xmax, ymax, lat.px.data(), lat.py.data(), lat.n, lat.padded, W, a.data(),
                              sum);
#endif
    return sampleWarpedScalar(data, stride, xmax, ymax, lat.px.data(), lat.py.data(), lat.n, W, a.data(), sum);
  };

  for (int l = top; l >= last; --l) {
    if (l < top) {
      tx *= 2.0f;
      ty *= 2.0f;
    }
    if (!templates.valid(slot, l)) continue;
    const Lattice& lat = lattice(l, fin);
    const int n = lat.n, np = lat.padded;
    const cv::Mat& img = target.level(l);
    const float* data = img.ptr<float>();
    const int stride = static_cast<int>(img.step1());
    const float xmax = img.cols - 1.001f, ymax = img.rows - 1.001f;
    const float* tv = templates.values(slot, l);
    const float* J = templates.jacobian(slot, l);
    const float* Hi = prior ? templates.hessianInversePrior(slot, l) : templates.hessianInverse(slot, l);
    const float lambda = prior ? templates.anglePrior(slot, l) : 0.f;
    last_step = std::numeric_limits<float>::infinity();
    const float tol = l == fin ? config_.step_tolerance : config_.coarse_step_tolerance;
    for (int it = 0; it < config_.max_iterations; ++it) {
      // b = J^T r. Reference: sample, mean, (variance,) residuals in separate passes. Fast path:
      // one pass (sampleAccumulateAvx2) and the template sums, b_k = scale (P_k - (S1/n) c_k) - d_k
      // (affine) or (P_k + ref c_k) / mean - d_k (mean-normalized) -- the same sums regrouped.
      float b[3];
      bool inside = true, degenerate = false;
#ifdef TPTIO_KLT_AVX2
      if (simd_) {
        float ref = 0, S1 = 0, S2 = 0, P[3];
        inside = sampleAccumulateAvx2(data, stride, xmax, ymax, lat.px.data(), lat.py.data(), n, np, W, J,
                                      &ref, &S1, &S2, P);
        if (inside) {
          const float* sm = templates.sums(slot, l);
          const float mean_offset = S1 / n;
          if (affine) {
            const float var = S2 - S1 * mean_offset;
            degenerate = !(var > 0.f);
            const float scale = 1.0f / std::sqrt(var);
            for (int k = 0; k < 3; ++k) b[k] = scale * (P[k] - mean_offset * sm[k]) - sm[3 + k];
          } else {
            const float mean = ref + mean_offset;
            degenerate = !(mean > 0.f);
            const float inv_mean = 1.0f / mean;
            for (int k = 0; k < 3; ++k) b[k] = (P[k] + ref * sm[k]) * inv_mean - sm[3 + k];
          }
        }
      } else
#endif
      {
        float sum = 0;
        inside = sample(lat, data, stride, xmax, ymax, &sum);
        if (inside) {
          const float mean = sum / n;
          float scale = 0, offset = 0;
          if (affine) {
            const float var = sumSquaredDeviationScalar(a.data(), n, mean);
            degenerate = !(var > 0.f);
            scale = 1.0f / std::sqrt(var);
            offset = -mean * scale;
          } else {
            degenerate = !(mean > 0.f);
            scale = 1.0f / mean;
          }
          if (!degenerate) residualScalar(a.data(), tv, J, n, np, scale, offset, b);
        }
      }
      if (!inside) {
        if (l == fin) {
          res.status = TrackStatus::OutOfImage;
          res.uv = Eigen::Vector2f(tx, ty) / ImagePyramid::levelScale(fin);
          res.angle = angle;
          return res;
        }
        break;  // a coarse level that does not fit: refine at the finer levels
      }
      if (degenerate) break;
      const float b0 = b[0], b1 = b[1], b2 = b[2] + lambda * (angle - guess_angle);
      // inc = -H^-1 b ; T <- T * exp(inc)
      const float vx = -(Hi[0] * b0 + Hi[1] * b1 + Hi[2] * b2);
      const float vy = -(Hi[3] * b0 + Hi[4] * b1 + Hi[5] * b2);
      const float w = se2 ? -(Hi[6] * b0 + Hi[7] * b1 + Hi[8] * b2) : 0.f;
      float dx = vx, dy = vy;
      if (se2 && std::abs(w) > 1e-6f) {
        // SE(2) exp: t = V(w) v.
        const float sw = std::sin(w), cw = std::cos(w);
        const float A = sw / w, B = (1.0f - cw) / w;
        dx = A * vx - B * vy;
        dy = B * vx + A * vy;
      }
      tx += W.m00 * dx + W.m01 * dy;
      ty += W.m10 * dx + W.m11 * dy;
      if (se2) {
        angle += w;
        setLinear();
      }
      ++res.iterations;
      last_step = std::sqrt(vx * vx + vy * vy) + std::abs(w) * radius_;
      if (!std::isfinite(last_step)) {
        res.status = TrackStatus::NotConverged;
        return res;
      }
      if (last_step < tol) break;
    }
  }
  if (last > fin) {  // stopped above the finest level: the position there, for a finer alignment to go on from
    res.uv = Eigen::Vector2f(tx, ty) / ImagePyramid::levelScale(last);
    res.angle = angle;
    res.status = TrackStatus::Ok;
    return res;
  }
  res.uv = Eigen::Vector2f(tx, ty) / ImagePyramid::levelScale(fin);
  res.angle = angle;

  // Final check at the finest level: ZNCC of the aligned patch against the template.
  const cv::Mat& img = target.level(fin);
  const float* tv = templates.values(slot, fin);
  const Lattice& lat = lattice(fin, fin);
  const int n = lat.n;
  bool inside = false;
#ifdef TPTIO_KLT_AVX2
  if (simd_) {
    inside = sampleZnccAvx2(img.ptr<float>(), static_cast<int>(img.step1()), img.cols - 1.001f, img.rows - 1.001f,
                            lat.px.data(), lat.py.data(), n, lat.padded, W, tv, &res.zncc);
  } else
#endif
  {
    float sum = 0;
    inside = sample(lat, img.ptr<float>(), static_cast<int>(img.step1()), img.cols - 1.001f, img.rows - 1.001f, &sum);
    if (inside) {
      float tmean = 0;
      if (!affine) {
        for (int i = 0; i < n; ++i) tmean += tv[i];
        tmean /= n;
      }
      const float mean = sum / n;
      float saa = 0, stt = 0, sat = 0;
      for (int i = 0; i < n; ++i) {
        const float da = a[i] - mean, dt = tv[i] - tmean;
        saa += da * da;
        stt += dt * dt;
        sat += da * dt;
      }
      res.zncc = (saa > 0 && stt > 0) ? sat / std::sqrt(saa * stt) : 0.f;
    }
  }
  if (!inside) {
    res.status = TrackStatus::OutOfImage;
    return res;
  }
  if (!(last_step <= config_.max_final_step)) {
    res.status = TrackStatus::NotConverged;
  } else if (res.zncc < config_.min_zncc) {
    res.status = TrackStatus::LowZncc;
  } else {
    res.status = TrackStatus::Ok;
  }
  return res;
}

}  // namespace tptio
