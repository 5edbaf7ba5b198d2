#include "tptio/frontend/shi_tomasi.h"

#include <algorithm>
#include <cmath>
#include <opencv2/imgproc.hpp>
#if defined(__SSE2__)
#include <emmintrin.h>
#endif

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

int reflect101(int i, int n) {
  if (n == 1) return 0;
  while (i < 0 || i >= n) i = i < 0 ? -i : 2 * n - 2 - i;
  return i;
}

#if defined(__SSE2__)
// Fused Shi-Tomasi response: Sobel 3x3 -> products -> B x B box sums -> min eigenvalue, one pass
// over the rows with a ring of B box-summed rows (stays in cache). The Sobel differences the
// counts before summing them (OpenCV sums ~4x7500 first and loses the low bits).
template <int B>
void minEigenFused(const cv::Mat& f, cv::Mat& out, std::vector<float>& buf) {
  constexpr int r = B / 2;
  const int W = f.cols, H = f.rows;
  const int P = W + 2 * r;
  const std::size_t ring_row = static_cast<std::size_t>(W);
  buf.resize(3 * B * ring_row + 3 * static_cast<std::size_t>(P) + 16);
  float* ring = buf.data();  // [B][3][W]
  float* pxx = ring + 3 * B * ring_row;
  float* pxy = pxx + P;
  float* pyy = pxy + P;
  const float s = 1.f / (4.f * B);
  out.create(H, W, CV_32F);
  auto slot = [&](int row, int c) { return ring + (static_cast<std::size_t>(row % B) * 3 + c) * ring_row; };
  auto emit = [&](int y) {
    const float* rx[B];
    const float* rxy[B];
    const float* ry[B];
    for (int k = 0; k < B; ++k) {
      const int src = reflect101(y - r + k, H);
      rx[k] = slot(src, 0);
      rxy[k] = slot(src, 1);
      ry[k] = slot(src, 2);
    }
    float* o = out.ptr<float>(y);
    int x = 0;
    const __m128 half = _mm_set1_ps(0.5f);
    for (; x + 4 <= W; x += 4) {
      __m128 sx = _mm_loadu_ps(rx[0] + x), sxy = _mm_loadu_ps(rxy[0] + x), sy = _mm_loadu_ps(ry[0] + x);
      for (int k = 1; k < B; ++k) {
        sx = _mm_add_ps(sx, _mm_loadu_ps(rx[k] + x));
        sxy = _mm_add_ps(sxy, _mm_loadu_ps(rxy[k] + x));
        sy = _mm_add_ps(sy, _mm_loadu_ps(ry[k] + x));
      }
      const __m128 A = _mm_mul_ps(sx, half), C = _mm_mul_ps(sy, half), d = _mm_sub_ps(A, C);
      const __m128 q = _mm_sqrt_ps(_mm_add_ps(_mm_mul_ps(d, d), _mm_mul_ps(sxy, sxy)));
      _mm_storeu_ps(o + x, _mm_sub_ps(_mm_add_ps(A, C), q));
    }
    for (; x < W; ++x) {
      float sx = rx[0][x], sxy = rxy[0][x], sy = ry[0][x];
      for (int k = 1; k < B; ++k) {
        sx += rx[k][x];
        sxy += rxy[k][x];
        sy += ry[k][x];
      }
      const float A = sx * 0.5f, C = sy * 0.5f;
      o[x] = (A + C) - std::sqrt((A - C) * (A - C) + sxy * sxy);
    }
  };
  const __m128 vs = _mm_set1_ps(s), two = _mm_set1_ps(2.f);
  for (int y = 0; y < H; ++y) {
    const float* a = f.ptr<float>(reflect101(y - 1, H));
    const float* b = f.ptr<float>(y);
    const float* c = f.ptr<float>(reflect101(y + 1, H));
    int x = 1;
    for (; x + 4 <= W - 1; x += 4) {
      const __m128 a0 = _mm_loadu_ps(a + x - 1), a1 = _mm_loadu_ps(a + x), a2 = _mm_loadu_ps(a + x + 1);
      const __m128 b0 = _mm_loadu_ps(b + x - 1), b2 = _mm_loadu_ps(b + x + 1);
      const __m128 c0 = _mm_loadu_ps(c + x - 1), c1 = _mm_loadu_ps(c + x), c2 = _mm_loadu_ps(c + x + 1);
      const __m128 dx = _mm_mul_ps(_mm_add_ps(_mm_add_ps(_mm_sub_ps(a2, a0), _mm_mul_ps(two, _mm_sub_ps(b2, b0))),
                                              _mm_sub_ps(c2, c0)), vs);
      const __m128 dy = _mm_mul_ps(_mm_add_ps(_mm_add_ps(_mm_sub_ps(c0, a0), _mm_mul_ps(two, _mm_sub_ps(c1, a1))),
                                              _mm_sub_ps(c2, a2)), vs);
      _mm_storeu_ps(pxx + r + x, _mm_mul_ps(dx, dx));
      _mm_storeu_ps(pxy + r + x, _mm_mul_ps(dx, dy));
      _mm_storeu_ps(pyy + r + x, _mm_mul_ps(dy, dy));
    }
    for (; x < W - 1; ++x) {
      const float dx = ((a[x + 1] - a[x - 1]) + 2.f * (b[x + 1] - b[x - 1]) + (c[x + 1] - c[x - 1])) * s;
      const float dy = ((c[x - 1] - a[x - 1]) + 2.f * (c[x] - a[x]) + (c[x + 1] - a[x + 1])) * s;
      pxx[r + x] = dx * dx;
      pxy[r + x] = dx * dy;
      pyy[r + x] = dy * dy;
    }
    for (int xe : {0, W - 1}) {
      const int m = reflect101(xe - 1, W), p = reflect101(xe + 1, W);
      const float dx = ((a[p] - a[m]) + 2.f * (b[p] - b[m]) + (c[p] - c[m])) * s;
      const float dy = ((c[m] - a[m]) + 2.f * (c[xe] - a[xe]) + (c[p] - a[p])) * s;
      pxx[r + xe] = dx * dx;
      pxy[r + xe] = dx * dy;
      pyy[r + xe] = dy * dy;
    }
    for (int k = 1; k <= r; ++k) {
      const int lo = r + reflect101(-k, W), hi = r + reflect101(W - 1 + k, W);
      pxx[r - k] = pxx[lo]; pxy[r - k] = pxy[lo]; pyy[r - k] = pyy[lo];
      pxx[r + W - 1 + k] = pxx[hi]; pxy[r + W - 1 + k] = pxy[hi]; pyy[r + W - 1 + k] = pyy[hi];
    }
    float* ox = slot(y, 0);
    float* oxy = slot(y, 1);
    float* oy = slot(y, 2);
    x = 0;
    for (; x + 4 <= W; x += 4) {
      __m128 sx = _mm_loadu_ps(pxx + x), sxy = _mm_loadu_ps(pxy + x), sy = _mm_loadu_ps(pyy + x);
      for (int k = 1; k < B; ++k) {
        sx = _mm_add_ps(sx, _mm_loadu_ps(pxx + x + k));
        sxy = _mm_add_ps(sxy, _mm_loadu_ps(pxy + x + k));
        sy = _mm_add_ps(sy, _mm_loadu_ps(pyy + x + k));
      }
      _mm_storeu_ps(ox + x, sx);
      _mm_storeu_ps(oxy + x, sxy);
      _mm_storeu_ps(oy + x, sy);
    }
    for (; x < W; ++x) {
      float sx = pxx[x], sxy = pxy[x], sy = pyy[x];
      for (int k = 1; k < B; ++k) {
        sx += pxx[x + k];
        sxy += pxy[x + k];
        sy += pyy[x + k];
      }
      ox[x] = sx;
      oxy[x] = sxy;
      oy[x] = sy;
    }
    if (y - r >= 0) emit(y - r);
  }
  for (int y = std::max(0, H - r); y < H; ++y) emit(y);
}
#endif

}  // namespace

void minEigenResponse(const cv::Mat& image, int block_size, cv::Mat& response, std::vector<float>* scratch) {
#if defined(__SSE2__)
  std::vector<float> local;
  std::vector<float>& buf = scratch ? *scratch : local;
  const int r = block_size / 2;
  if (image.type() == CV_32FC1 && image.cols > r + 1 && image.rows > r + 1 && image.cols >= 4) {
    switch (block_size) {
      case 3: minEigenFused<3>(image, response, buf); return;
      case 5: minEigenFused<5>(image, response, buf); return;
      case 7: minEigenFused<7>(image, response, buf); return;
      default: break;
    }
  }
#else
  (void)scratch;
#endif
  cv::cornerMinEigenVal(image, response, block_size, 3, cv::BORDER_REFLECT_101);
}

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
  if (image.type() == CV_32FC1)
    f_ = image;  // read only below
  else
    image.convertTo(f_, CV_32F);
  const bool noise_aware = config_.noise_aware;
  if (noise_aware) {
    noiseAwareResponse();
  } else {
    noise_energy_ = 0;
    if (config_.sobel_size == 3)
      minEigenResponse(f_, config_.block_size, response_, &response_scratch_);
    else
      cv::cornerMinEigenVal(f_, response_, config_.block_size, config_.sobel_size, cv::BORDER_REFLECT_101);
  }
  double max_response = 0;
  cv::minMaxLoc(response_, nullptr, &max_response);
  if (!(max_response > 0)) return {};
  float floor = static_cast<float>(config_.quality_level * opts.relative_floor_scale * max_response);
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
  const int x_end = response_.cols - b;
  for (int y = b; y < response_.rows - b; ++y) {
    const float* r = response_.ptr<float>(y);
    const float* d = dilated_.ptr<float>(y);
    const uchar* m = mask.empty() ? nullptr : mask.ptr<uchar>(y);
    const auto consider = [&](int x) {
      if (r[x] < floor || r[x] < d[x]) return;
      if (m && !m[x]) return;
      candidates.push_back({static_cast<float>(x), static_cast<float>(y), r[x]});
    };
    int x = b;
#if defined(__SSE2__)
    // Nearly every pixel fails the floor or the local-maximum test: four at a time, and only
    // the lanes that pass both go on (the same points in the same order).
    const __m128 vfloor = _mm_set1_ps(floor);
    for (; x + 4 <= x_end; x += 4) {
      const __m128 v = _mm_loadu_ps(r + x);
      int bits = _mm_movemask_ps(_mm_and_ps(_mm_cmpge_ps(v, vfloor), _mm_cmpge_ps(v, _mm_loadu_ps(d + x))));
      while (bits) {
        const int k = __builtin_ctz(static_cast<unsigned>(bits));
        consider(x + k);
        bits &= bits - 1;
      }
    }
#endif
    for (; x < x_end; ++x) consider(x);
  }
  return nmsTopK(std::move(candidates), image.cols, image.rows, opts, mask);
}

}  // namespace tptio
