#include "tptio/frontend/feature_manager.h"

#include <algorithm>
#include <cmath>
#include <numeric>

namespace tptio {

int FeatureManager::removeCrowded() {
  const float d = config_.min_track_distance;
  if (d <= 0 || tracks_.size() < 2) return 0;
  std::vector<int> order(tracks_.size());
  std::iota(order.begin(), order.end(), 0);
  std::stable_sort(order.begin(), order.end(), [&](int a, int b) {
    if (tracks_[a].length != tracks_[b].length) return tracks_[a].length > tracks_[b].length;
    return tracks_[a].id < tracks_[b].id;
  });
  // O(n^2) over at most a few hundred tracks: cheaper than any grid at this size.
  std::vector<std::uint8_t> keep(tracks_.size(), 0);
  std::vector<int> kept;
  kept.reserve(tracks_.size());
  int removed = 0;
  const float d2 = d * d;
  for (int i : order) {
    bool ok = true;
    for (int k : kept)
      if ((tracks_[k].uv - tracks_[i].uv).squaredNorm() < d2) {
        ok = false;
        break;
      }
    if (ok) {
      keep[i] = 1;
      kept.push_back(i);
    } else {
      ++removed;
    }
  }
  if (removed) keepOnly(keep);
  return removed;
}

const cv::Mat& FeatureManager::freeMask(int width, int height) {
  mask_.create(height, width, CV_8UC1);
  mask_.setTo(0);
  const int b = std::max(0, config_.border);
  if (width > 2 * b && height > 2 * b) mask_(cv::Rect(b, b, width - 2 * b, height - 2 * b)).setTo(255);
  const int r = std::max(0, config_.nms_radius);
  for (const auto& t : tracks_) {
    const int x = static_cast<int>(std::lround(t.uv.x())), y = static_cast<int>(std::lround(t.uv.y()));
    const int x0 = std::max(0, x - r), x1 = std::min(width - 1, x + r);
    const int y0 = std::max(0, y - r), y1 = std::min(height - 1, y + r);
    if (x0 <= x1 && y0 <= y1) mask_(cv::Range(y0, y1 + 1), cv::Range(x0, x1 + 1)).setTo(0);
  }
  return mask_;
}

std::vector<int> FeatureManager::addDetections(const std::vector<Keypoint>& keypoints, int width, int height) {
  std::vector<int> added;
  const cv::Mat& mask = freeMask(width, height);
  cv::Mat blocked = mask.clone();  // detections added here block their own neighbourhood too
  const int r = std::max(0, config_.nms_radius);
  for (const auto& kp : keypoints) {
    if (freeCapacity() == 0) break;
    const int x = static_cast<int>(std::lround(kp.x)), y = static_cast<int>(std::lround(kp.y));
    if (x < 0 || y < 0 || x >= width || y >= height || !blocked.at<uchar>(y, x)) continue;
    Track t;
    t.id = next_id_++;
    t.uv = {kp.x, kp.y};
    t.uv_birth = t.uv;
    t.length = 1;
    added.push_back(static_cast<int>(tracks_.size()));
    tracks_.push_back(t);
    const int x0 = std::max(0, x - r), x1 = std::min(width - 1, x + r);
    const int y0 = std::max(0, y - r), y1 = std::min(height - 1, y + r);
    blocked(cv::Range(y0, y1 + 1), cv::Range(x0, x1 + 1)).setTo(0);
  }
  return added;
}

void FeatureManager::keepOnly(const std::vector<std::uint8_t>& keep) {
  std::size_t j = 0;
  for (std::size_t i = 0; i < tracks_.size(); ++i)
    if (keep[i]) tracks_[j++] = tracks_[i];
  tracks_.resize(j);
}

}  // namespace tptio
