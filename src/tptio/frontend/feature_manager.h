#pragma once
// Bookkeeping of the tracked features: ids, lengths, the maximum count, spacing, and where new
// detections may go. Shared by the radiometric frontend and the OpenCV baseline so that both
// follow the same rules (paper: at most 160 features, NMS radius 8 px).
#include <Eigen/Core>
#include <cstdint>
#include <opencv2/core.hpp>
#include <vector>

#include "tptio/frontend/detector.h"

namespace tptio {

struct FeatureManagerConfig {
  int max_features = 160;          ///< at most this many tracks at once
  int nms_radius = 8;              ///< new detections keep this distance (Chebyshev, px) to every track
  int border = 8;                  ///< no detections closer than this to the image edge
  float min_track_distance = 2.0f; ///< two tracks closer than this (px): the shorter one is dropped
};

struct Track {
  std::int64_t id = -1;
  Eigen::Vector2f uv{0, 0};  ///< current pixel (raw distorted image)
  int length = 1;            ///< frames this id has been seen in
  int slot = -1;             ///< template slot (tracker-owned storage)
  float angle = 0;           ///< last in-plane rotation estimate (rad), informational
  /// Predicted localization std (px) of the patch at detection under the frame's noise (0: unknown).
  float sigma_birth_px = 0;
  Eigen::Vector2d xy{0, 0};  ///< undistorted normalized coordinates of uv (set by the frontend)
  Eigen::Vector2f uv_birth{0, 0};  ///< pixel where the track was detected
  /// Sum of the per-frame gyro predictions (predicted minus previous pixel) since detection: how
  /// far a point at infinity at this pixel would have moved. For a track that stays at its birth
  /// pixel (the only case it is used for) this is the rotation flow of that pixel.
  Eigen::Vector2f rotation_shift{0, 0};
  /// Anchor template (FrontendConfig::anchor_templates): its slot in the frontend's anchor store
  /// (-1: none), and the patch's accumulated linear change since then (the warps' linear parts
  /// composed frame by frame: the gyro's in-plane rotations, or their homography's Jacobians).
  int anchor_slot = -1;
  Eigen::Matrix2f anchor_shape = Eigen::Matrix2f::Identity();
};

class FeatureManager {
 public:
  explicit FeatureManager(const FeatureManagerConfig& config = {}) : config_(config) {}
  const FeatureManagerConfig& config() const { return config_; }
  std::vector<Track>& tracks() { return tracks_; }
  const std::vector<Track>& tracks() const { return tracks_; }
  int freeCapacity() const { return std::max(0, config_.max_features - static_cast<int>(tracks_.size())); }

  /// Removes tracks that came closer than min_track_distance to a longer one (ties: lower id wins).
  /// Returns how many were removed.
  int removeCrowded();
  /// CV_8UC1 of the image size: 255 where a new detection may go, 0 within nms_radius of a track
  /// or within the border.
  const cv::Mat& freeMask(int width, int height);
  /// Appends detections (best first) as new tracks, at most freeCapacity(), skipping any that
  /// violate the spacing to existing tracks or to each other. Returns the indices of the new tracks.
  std::vector<int> addDetections(const std::vector<Keypoint>& keypoints, int width, int height);
  /// Removes tracks whose keep[i] == 0 (keep.size() == tracks().size()).
  void keepOnly(const std::vector<std::uint8_t>& keep);
  std::int64_t nextId() const { return next_id_; }

 private:
  FeatureManagerConfig config_;
  std::vector<Track> tracks_;
  std::int64_t next_id_ = 0;
  cv::Mat mask_;
};

}  // namespace tptio
