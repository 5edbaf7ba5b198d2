#pragma once
// Keypoint detector interface shared by ThermalPoint and the classical baselines, and the
// non-maximum suppression + top-k that all of them use, so they are compared like for like.
#include <opencv2/core.hpp>
#include <memory>
#include <string>
#include <vector>

namespace tptio {

struct Keypoint {
  float x = 0, y = 0;  ///< pixel coordinates of the input image
  float score = 0;     ///< detector response (larger is better; scale is detector specific)
};

struct DetectorOptions {
  int max_keypoints = 160;  ///< top-k after NMS (<= 0: no limit)
  int nms_radius = 8;       ///< minimum spacing in pixels (paper: 8)
  int border = 8;           ///< keypoints closer than this to the image edge are dropped
  float threshold = 0.f;    ///< detector-specific minimum score
  /// Scales a floor relative to the frame's best response (Shi-Tomasi's quality_level); the
  /// frontend lowers it in a frame starved of features. Detectors without such a floor ignore it.
  float relative_floor_scale = 1.f;
};

class Detector {
 public:
  virtual ~Detector() = default;
  virtual std::string name() const = 0;
  /// image: CV_16UC1 or CV_8UC1 (CV_32FC1 counts too where takesFloat()). mask: empty, or
  /// CV_8UC1 where 0 forbids detections. Returns keypoints best first, at most
  /// opts.max_keypoints, spaced by opts.nms_radius.
  virtual std::vector<Keypoint> detect(const cv::Mat& image, const cv::Mat& mask,
                                       const DetectorOptions& opts) = 0;
  /// Whether detect() takes a CV_32FC1 image of counts: the radiometric frontend then gives it
  /// the tracker's float level 0 and makes no 16-bit copy of the corrected frame.
  virtual bool takesFloat() const { return false; }
  /// Whether DetectorOptions::relative_floor_scale changes what detect() returns.
  virtual bool hasRelativeFloor() const { return false; }
};

/// Greedy NMS by score: keeps a candidate when no kept one is within `radius` pixels
/// (Chebyshev distance, like SuperPoint's box NMS), drops those outside `border` or masked
/// out, returns at most `max_keypoints` (<= 0: all), best first; equal scores keep the input
/// order (as std::stable_sort). O(n): a radix sort of the scores, kept points checked on an
/// r x r grid (no image-sized map).
std::vector<Keypoint> nmsTopK(std::vector<Keypoint> candidates, int width, int height,
                              const DetectorOptions& opts, const cv::Mat& mask = cv::Mat());

/// The previous implementation of nmsTopK (full stable sort, an image-sized occupancy map in
/// which each kept point blocks its box): the same output, kept as the reference of the tests
/// and of `tptio bench detectors` (thermalpoint-ref).
std::vector<Keypoint> nmsTopKOccupancyMap(std::vector<Keypoint> candidates, int width, int height,
                                          const DetectorOptions& opts, const cv::Mat& mask = cv::Mat());

}  // namespace tptio
