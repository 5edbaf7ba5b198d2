#pragma once
// The features of the sliding window: per track id, its observations by window slot and its
// inverse depth in the anchor (first observing) camera frame.
#include <cstdint>
#include <map>
#include <vector>

#include "tptio/core/types.h"

namespace tptio::backend {

struct WindowObservation {
  int slot = 0;               ///< window slot of the frame (0 = oldest)
  Vec2 xy = Vec2::Zero();     ///< undistorted normalized coordinates
  Vec2 vel = Vec2::Zero();    ///< image-plane velocity, normalized units per second
};

/// Camera motion at a frame from the IMU, for the observations' image velocities (the
/// time-offset correction x - td v of the reprojection factor needs the velocity AT the frame
/// time; see FeatureTable::addFrame).
struct FrameMotion {
  Mat3 R_c_cprev = Mat3::Identity();  ///< previous frame's camera axes into this frame's (gyro)
  Vec3 omega_c = Vec3::Zero();        ///< camera angular rate at the frame time, camera frame, rad/s
};

/// Image-plane velocity (normalized units per second) of the static point seen at normalized
/// coordinates xy from a camera rotating with angular rate omega_c (camera frame): the
/// depth-independent rotational part of the optical flow, u = -omega x m, v = u_xy - xy u_z.
Vec2 rotationalImageVelocity(const Vec2& xy, const Vec3& omega_c);

struct FeatureTrack {
  std::int64_t id = -1;
  std::vector<WindowObservation> obs;  ///< increasing slots; obs.front() is the anchor
  double inv_depth = -1.0;             ///< <= 0: not triangulated
  /// > 0: the inverse depth was not triangulated but assumed to be this (the mean of its prior):
  /// a track seen under rotation without parallax (EstimatorConfig::low_parallax_min_rotation_deg).
  /// Dropped with its anchor frame.
  double assumed_inv_depth = 0.0;
  bool outlier = false;
  int anchor() const { return obs.front().slot; }
  int lastSlot() const { return obs.back().slot; }
  const WindowObservation* at(int slot) const {
    for (const auto& o : obs)
      if (o.slot == slot) return &o;
    return nullptr;
  }
};

/// Camera poses T_w_c of the window slots, used to move depths between anchors.
struct CameraPoses {
  std::vector<Mat3> R_w_c;
  std::vector<Vec3> p_w_c;
};

class FeatureTable {
 public:
  /// Adds the observations of the frame in `slot` (= the newest). Returns the number of its
  /// features that continue a track already in the table.
  /// Velocity of an observation: without `motion`, the backward difference to the previous slot
  /// (the mean velocity over the last frame interval, i.e. that of half a frame earlier: biased
  /// under changing rotation). With `motion`: the rotational flow at the frame time from the
  /// gyro rate, plus the translational flow (slowly varying) as the backward difference of the
  /// rotation-compensated position; a new track gets the rotational part until its second
  /// observation adds the translational part to both.
  int addFrame(int slot, Timestamp t, Timestamp t_prev, const FrameFeatures& frame,
               const FrameMotion* motion = nullptr);
  /// Mean parallax (normalized units) between slots a and b over tracks seen in both, outliers
  /// left out (a sensor-pinned track's zero parallax would hold off keyframes); sets *count to
  /// their number.
  double parallax(int a, int b, int* count) const;
  /// Removes the frame in `slot`; tracks anchored there get a new anchor (depth moved using
  /// `poses` when known), slots above `slot` shift down by one.
  void removeSlot(int slot, const CameraPoses* poses);
  /// Keeps only tracks with observations in slot >= keep_from, renumbering slots from 0.
  void keepFrom(int keep_from);
  void clear() { tracks_.clear(); }

  std::map<std::int64_t, FeatureTrack>& tracks() { return tracks_; }
  const std::map<std::int64_t, FeatureTrack>& tracks() const { return tracks_; }

 private:
  std::map<std::int64_t, FeatureTrack> tracks_;
};

}  // namespace tptio::backend
