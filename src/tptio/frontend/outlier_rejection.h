#pragma once
// Geometric outlier rejection of frame-to-frame feature matches on bearing vectors.
#include <cstdint>
#include <vector>

#include "tptio/core/lie.h"

namespace tptio {

struct RansacConfig {
  /// Inlier threshold as an angle (rad) on the unit sphere, i.e. roughly pixels / focal length.
  double threshold = 1.5 / 500.0;
  double confidence = 0.99;
  int max_iterations = 200;
  std::uint64_t seed = 7;  ///< deterministic sampling
};

/// Epipolar angular error of a match (f0 in frame 0, f1 in frame 1, unit bearings) under
/// R_c1_c0 and the translation direction t (frame 1): the angle between f1 and the epipolar
/// plane spanned by t and R f0. Zero when t is parallel to R f0 (no constraint).
double epipolarAngularError(const Vec3& f0, const Vec3& f1, const Mat3& R_c1_c0, const Vec3& t);

/// 2-point RANSAC for the translation direction with a known rotation (from the gyro): each
/// match gives the linear constraint t . ((R f0) x f1) = 0, two matches fix t. Returns an inlier
/// mask (1 = inlier). With fewer than 3 matches everything is an inlier. `t_out` (optional) is the
/// refined unit translation direction (least squares over the inliers).
std::vector<std::uint8_t> ransacTranslationKnownRotation(const std::vector<Vec3>& f0,
                                                         const std::vector<Vec3>& f1, const Mat3& R_c1_c0,
                                                         const RansacConfig& config, Vec3* t_out = nullptr);

/// 5-point essential-matrix RANSAC (OpenCV) on undistorted normalized coordinates; for when no
/// rotation prior is known. Fewer than 8 matches: everything is an inlier.
std::vector<std::uint8_t> ransacEssential(const std::vector<Vec2>& xy0, const std::vector<Vec2>& xy1,
                                          const RansacConfig& config);

}  // namespace tptio
