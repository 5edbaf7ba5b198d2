#include "tptio/frontend/detector.h"

#include <algorithm>
#include <cstdint>
#include <cstdlib>
#include <cstring>

namespace tptio {

namespace {

/// Rounded pixel of a keypoint, as every NMS here uses it.
inline int roundPx(float v) { return static_cast<int>(v + 0.5f); }

/// Order-preserving map of a float to uint32 (larger float -> larger key), complemented so that
/// ascending keys are descending scores.
inline uint32_t descendingKey(float v) {
  if (v == 0.f) v = 0.f;  // -0 ties with +0, as in the comparison
  uint32_t u;
  std::memcpy(&u, &v, sizeof u);
  u = (u & 0x80000000u) ? ~u : (u | 0x80000000u);
  return ~u;
}

/// Indices of `c` in the order of std::stable_sort by descending score (ties keep the input
/// order): an LSD radix sort on the 32-bit score key, stable and O(n); a pass whose byte is the
/// same for all candidates is skipped.
std::vector<int> stableOrderByDescendingScore(const std::vector<Keypoint>& c) {
  const size_t n = c.size();
  struct Item {
    uint32_t key;
    int index;
  };
  std::vector<Item> a(n), tmp(n);
  for (size_t i = 0; i < n; ++i) a[i] = {descendingKey(c[i].score), static_cast<int>(i)};
  for (int shift = 0; shift < 32; shift += 8) {
    size_t count[257] = {0};
    for (const Item& it : a) ++count[((it.key >> shift) & 255u) + 1];
    if (n == 0 || count[((a[0].key >> shift) & 255u) + 1] == n) continue;
    for (int d = 0; d < 256; ++d) count[d + 1] += count[d];
    for (const Item& it : a) tmp[count[(it.key >> shift) & 255u]++] = it;
    a.swap(tmp);
  }
  std::vector<int> order(n);
  for (size_t i = 0; i < n; ++i) order[i] = a[i].index;
  return order;
}

}  // namespace

std::vector<Keypoint> nmsTopK(std::vector<Keypoint> candidates, int width, int height,
                              const DetectorOptions& opts, const cv::Mat& mask) {
  const int n = static_cast<int>(candidates.size());
  const std::vector<int> order = stableOrderByDescendingScore(candidates);
  const int r = std::max(0, opts.nms_radius);
  const int b = std::max(0, opts.border);
  // Kept points on a grid of r x r cells: two points in one cell are at most r - 1 apart
  // (Chebyshev), so a cell holds at most one kept point and a candidate needs only the 3 x 3
  // neighbouring cells. Same result as blocking a (2r+1)^2 box per kept point on a dense map.
  const int cell = std::max(1, r);
  const int gw = width / cell + 1, gh = height / cell + 1;
  std::vector<int> grid(r > 0 ? static_cast<size_t>(gw) * gh : 0, -1);
  std::vector<Keypoint> kept;
  const int want = opts.max_keypoints > 0 ? opts.max_keypoints : n;
  kept.reserve(std::min(want, n));
  for (int i = 0; i < n && static_cast<int>(kept.size()) < want; ++i) {
    const Keypoint& kp = candidates[order[i]];
    const int x = roundPx(kp.x), y = roundPx(kp.y);
    if (x < b || y < b || x >= width - b || y >= height - b) continue;
    if (kp.score < opts.threshold) continue;
    if (!mask.empty() && mask.at<uchar>(y, x) == 0) continue;
    if (r > 0) {
      const int gx = x / cell, gy = y / cell;
      bool blocked = false;
      for (int yy = std::max(0, gy - 1); yy <= std::min(gh - 1, gy + 1) && !blocked; ++yy)
        for (int xx = std::max(0, gx - 1); xx <= std::min(gw - 1, gx + 1); ++xx) {
          const int k = grid[static_cast<size_t>(yy) * gw + xx];
          if (k >= 0 && std::abs(roundPx(kept[k].x) - x) <= r && std::abs(roundPx(kept[k].y) - y) <= r) {
            blocked = true;
            break;
          }
        }
      if (blocked) continue;
      grid[static_cast<size_t>(gy) * gw + gx] = static_cast<int>(kept.size());
    }
    kept.push_back(kp);
  }
  return kept;
}

std::vector<Keypoint> nmsTopKOccupancyMap(std::vector<Keypoint> candidates, int width, int height,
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
    const int x = roundPx(kp.x), y = roundPx(kp.y);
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
