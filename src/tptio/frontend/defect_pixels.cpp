#include "tptio/frontend/defect_pixels.h"

#include <algorithm>
#include <cmath>
#include <cstdlib>
#include <opencv2/imgproc.hpp>
#include <vector>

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

/// |I - med| at every 4th pixel of every 4th row (the border excluded).
template <typename T>
void sampleResidual(const cv::Mat& in, const cv::Mat& med, std::vector<int>* r) {
  for (int y = 1; y < in.rows - 1; y += 4) {
    const T* a = in.ptr<T>(y);
    const T* m = med.ptr<T>(y);
    for (int x = 1; x < in.cols - 1; x += 4) r->push_back(std::abs(int(a[x]) - int(m[x])));
  }
}

}  // namespace

int correctDefectivePixels(const cv::Mat& in, cv::Mat& out, const DefectPixelConfig& config, cv::Mat* scratch) {
  cv::Mat local;
  cv::Mat& med = scratch ? *scratch : local;
  cv::medianBlur(in, med, 3);
  // Robust sigma of the residual from a sparse sample: 1.4826 * median |I - med|.
  std::vector<int> r;
  r.reserve((in.rows / 4 + 1) * (in.cols / 4 + 1));
  const bool u16 = in.depth() == CV_16U;
  if (u16)
    sampleResidual<unsigned short>(in, med, &r);
  else
    sampleResidual<unsigned char>(in, med, &r);
  double sigma = 0;
  if (!r.empty()) {
    std::nth_element(r.begin(), r.begin() + r.size() / 2, r.end());
    sigma = 1.4826 * r[r.size() / 2];
  }
  const int thr = static_cast<int>(std::ceil(std::max(config.min_counts, config.k_sigma * std::max(sigma, 0.5))));
  out.create(in.size(), in.type());
  int replaced = 0;
  for (int y = 0; y < in.rows; ++y) {
    if (u16)
      replaced += replaceFar(in.ptr<unsigned short>(y), med.ptr<unsigned short>(y), out.ptr<unsigned short>(y), in.cols, thr);
    else
      replaced += replaceFar(in.ptr<unsigned char>(y), med.ptr<unsigned char>(y), out.ptr<unsigned char>(y), in.cols, thr);
  }
  return replaced;
}

}  // namespace tptio
