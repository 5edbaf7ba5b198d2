#include "tptio/frontend/defect_pixels.h"

#include <algorithm>
#include <cmath>
#include <cstdlib>
#include <opencv2/imgproc.hpp>
#include <vector>

namespace tptio {

int correctDefectivePixels(const cv::Mat& in, cv::Mat& out, const DefectPixelConfig& config, cv::Mat* scratch) {
  cv::Mat local;
  cv::Mat& med = scratch ? *scratch : local;
  cv::medianBlur(in, med, 3);
  // Robust sigma of the residual from a sparse sample: 1.4826 * median |I - med|.
  std::vector<int> r;
  r.reserve((in.rows / 4 + 1) * (in.cols / 4 + 1));
  const bool u16 = in.depth() == CV_16U;
  for (int y = 1; y < in.rows - 1; y += 4)
    for (int x = 1; x < in.cols - 1; x += 4) {
      const int a = u16 ? in.at<unsigned short>(y, x) : in.at<unsigned char>(y, x);
      const int b = u16 ? med.at<unsigned short>(y, x) : med.at<unsigned char>(y, x);
      r.push_back(std::abs(a - b));
    }
  double sigma = 0;
  if (!r.empty()) {
    std::nth_element(r.begin(), r.begin() + r.size() / 2, r.end());
    sigma = 1.4826 * r[r.size() / 2];
  }
  const int thr = static_cast<int>(std::ceil(std::max(config.min_counts, config.k_sigma * std::max(sigma, 0.5))));
  in.copyTo(out);
  int replaced = 0;
  for (int y = 0; y < in.rows; ++y) {
    if (u16) {
      const auto* a = in.ptr<unsigned short>(y);
      const auto* m = med.ptr<unsigned short>(y);
      auto* o = out.ptr<unsigned short>(y);
      for (int x = 0; x < in.cols; ++x)
        if (std::abs(int(a[x]) - int(m[x])) > thr) {
          o[x] = m[x];
          ++replaced;
        }
    } else {
      const auto* a = in.ptr<unsigned char>(y);
      const auto* m = med.ptr<unsigned char>(y);
      auto* o = out.ptr<unsigned char>(y);
      for (int x = 0; x < in.cols; ++x)
        if (std::abs(int(a[x]) - int(m[x])) > thr) {
          o[x] = m[x];
          ++replaced;
        }
    }
  }
  return replaced;
}

}  // namespace tptio
