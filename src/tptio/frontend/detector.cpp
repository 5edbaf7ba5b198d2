#include "tptio/frontend/detector.h"

#include <algorithm>

namespace tptio {

std::vector<Keypoint> nmsTopK(std::vector<Keypoint> candidates, int width, int height,
                              const DetectorOptions& opts, const cv::Mat& mask) {
  std::stable_sort(candidates.begin(), candidates.end(),
                   [](const Keypoint& a, const Keypoint& b) { return a.score > b.score; });
  const int r = std::max(0, opts.nms_radius);
  // Occupancy grid at full resolution: a kept point blocks a (2r+1)^2 box.
  cv::Mat blocked(height, width, CV_8UC1, cv::Scalar(0));
  std::vector<Keypoint> kept;
  const int b = std::max(0, opts.border);
  for (const auto& kp : candidates) {
    if (opts.max_keypoints > 0 && static_cast<int>(kept.size()) >= opts.max_keypoints) break;
    const int x = static_cast<int>(kp.x + 0.5f), y = static_cast<int>(kp.y + 0.5f);
    if (x < b || y < b || x >= width - b || y >= height - b) continue;
    if (kp.score < opts.threshold) continue;
    if (!mask.empty() && mask.at<uchar>(y, x) == 0) continue;
    if (blocked.at<uchar>(y, x)) continue;
    kept.push_back(kp);
    if (r > 0) {
      const int x0 = std::max(0, x - r), x1 = std::min(width - 1, x + r);
      const int y0 = std::max(0, y - r), y1 = std::min(height - 1, y + r);
      blocked(cv::Range(y0, y1 + 1), cv::Range(x0, x1 + 1)).setTo(1);
    }
  }
  return kept;
}

}  // namespace tptio
