#pragma once
// Inverse-compositional radiometric patch tracker (the paper's Section III-C).
//
// A feature is a small patch (a pattern of sample offsets o_i around its pixel). The warp maps
// the pattern of the reference frame into the target frame, x_i = R(theta) o_i + t, with
// t the feature's pixel in the target frame: SE(2) (the paper) or translation only (theta is
// then held at its initial value, e.g. the in-plane rotation the gyro predicts).
//
// Residual per sample: r_i = n(I_1(x_i)) - n(I_0(c + o_i)), where n() is the photometric
// normalization over the patch:
//  * MeanNormalized (the paper): n(a_i) = a_i / mean(a) -- invariant to a gain change;
//  * Affine: n(a_i) = (a_i - mean(a)) / ||a - mean(a)|| (zero mean, unit norm) -- invariant to
//    gain AND offset, so the global level jump after a NUC does not bias or kill a track.
// Inverse compositional (Baker & Matthews): the Jacobian of the normalized template w.r.t. the
// warp increment (including the derivative of the normalization itself) and the inverse of the
// Gauss-Newton Hessian are computed once per patch and level; each iteration only samples the
// target image. Update: T <- T * exp(-H^-1 J^T r). Coarse to fine over an ImagePyramid:
// the estimate of level l+1 initializes level l.
#include <Eigen/Core>
#include <cstdint>
#include <string>
#include <vector>

#include "tptio/frontend/image_pyramid.h"

namespace tptio {

enum class PatchPatternType {
  Disc52,    ///< 8x8 grid at half-pixel offsets minus 3 points per corner (52 samples, Basalt-like)
  Square9,   ///< dense 9x9 (81 samples)
  Square11,  ///< dense 11x11 (121 samples)
  Square13,  ///< dense 13x13 (169 samples)
  Square15,  ///< dense 15x15 (225 samples)
};
enum class WarpModel { Translation, SE2 };
enum class PhotometricModel { MeanNormalized, Affine };

PatchPatternType parsePatchPattern(const std::string& name);  ///< "disc52", "square9", "square11", "square13", "square15"
std::string toString(PatchPatternType p);
std::string toString(WarpModel w);
std::string toString(PhotometricModel m);
WarpModel parseWarpModel(const std::string& name);                ///< "translation", "se2"
PhotometricModel parsePhotometricModel(const std::string& name);  ///< "affine", "mean-normalized"

struct KltConfig {
  PatchPatternType pattern = PatchPatternType::Square11;  ///< 15x15 px footprint at spacing 1.5: thermal texture is weak
  float pattern_spacing = 1.5f;  ///< distance between samples in pixels of each level (2.0 tracks longer but breaks the large-rotation test)
  /// Translation: the patch angle is the guess's, i.e. the gyro's in-plane rotation (the
  /// frontends pass it). On weak thermal texture a free per-patch angle (SE2, the paper's) is
  /// poorly determined and couples into the position: SE2 -> translation took the 20 s suite
  /// (12 scenarios, each the mean of 2 seeds) from median 0.59 % / worst 7.6 % to 0.48 % / 5.1 %
  /// of the path.
  WarpModel warp = WarpModel::Translation;
  PhotometricModel photometric = PhotometricModel::Affine;
  /// Weak patches end at level 1: a patch whose level-0 alignment std under the frame's noise
  /// (noise sigma x PatchTemplates::positionStdPerNoise; see chooseFinestLevel) exceeds this
  /// (px) is aligned down to level 1 only and checked (ZNCC, convergence) there. On texture at
  /// the noise level (a nearly isothermal hall) the full-resolution patch locks onto noise and
  /// the fixed pattern and the track dies within a frame or two; the 2x2-averaged level halves
  /// the noise and keeps the scene's own structure. 0: every patch down to level 0. Only in a
  /// scene without well-localized corners (FrontendConfig::coarse_finish_max_strong). Session 13:
  /// `tptio bench tracking --scenario low_contrast_hall` (10 s) mean track length 3.0 -> 43.1
  /// (LK 10.0), error median 0.353 -> 0.343 px, outliers 17.6 -> 13.6 %, gain-jump survival
  /// 70 -> 100 %; nuc_storm unchanged. 36-run suite: low_contrast_hall 2.43 / 2.81 / 1.46 ->
  /// 1.16 / 1.63 / 1.52 % of the path (10 -> 30 features in the window), fast_rotation
  /// 1.13 / 1.21 / 0.76 -> 1.37 / 1.36 / 0.93 %, the rest unchanged; but on fresh seeds 4-6 the
  /// hall went 2.14 / 3.25 / 0.82 -> 3.58 / 1.55 / 3.14 % (six-seed mean 2.15 -> 2.10 %: the
  /// odometry's gain is within the seeds' spread; the tracking's is not).
  float coarse_finish_std_px = 0.05f;
  /// Levels from this one up sample a sparse sub-lattice of the pattern (every other row and
  /// column, the outer ones kept: square11 -> 6x6 = 36 samples over the same 15x15 px of the
  /// level). A coarse level only has to bring the patch into the next finer level's basin, and
  /// its image is already 4x / 8x averaged; the samples cost per Gauss-Newton iteration and
  /// per template (a track runs ~1.9 iterations at each of levels 2 and 3 of ~9.5 sample passes).
  /// Session 17, off -> 2: bench_kernels KltMakeTemplates 305 -> 231 us, KltTrack 278 -> 234 us
  /// per 160 patches; `tptio bench tracking` demo 10 s tracking stage 0.75 -> 0.63 ms, track
  /// length 56.1 -> 53.4, outliers 0.85 -> 0.82 %; nuc_storm seeds 1-3 NUC survival in view
  /// 93.5 / 81.0 / 78.9 -> 92.9 / 81.9 / 76.9 %; 72-run suite (`tptio run`, 12 scenarios x
  /// seeds 1-6, 20 s): median 0.275 -> 0.250 %, geometric mean 0.316 -> 0.305 %, worst 5.38 ->
  /// 2.91 % (the hall, which swings by 2x on rounding alone). 0: every level the whole pattern.
  int sparse_from_level = 2;
  int levels = 4;                ///< pyramid levels (0 = full resolution); 640x512 -> 80x64 at level 3
  int max_iterations = 10;       ///< Gauss-Newton iterations per level
  float step_tolerance = 0.01f;  ///< the finest level: converged when an update moves the patch less (px of that level)
  float coarse_step_tolerance = 0.05f;  ///< the same for coarser levels (level px); finer levels refine
  float max_final_step = 0.2f;   ///< last step at the finest level (0, or 1: coarse_finish_std_px) larger than this: not converged (px of that level)
  float min_zncc = 0.4f;         ///< final ZNCC at the finest level (low: noisy low-contrast patches; the FB check guards)
  /// SE2 with the guess angle as a prior (track(..., angle_prior = true): the gyro's in-plane
  /// rotation): its weight relative to the patch's own rotation information (the Hessian's angle
  /// entry). 0: the angle is free. The frame-to-frame template is retaken every frame, so the angle is one
  /// frame's rotation, which the gyro predicts far better than a small noisy patch measures it.
  float angle_prior_weight = 0.f;
  /// AVX2+FMA kernels for sampling and accumulation when the CPU has them (checked at run time;
  /// the build stays baseline x86-64). Same arithmetic as the scalar path up to summation order
  /// and fused multiply-adds, so results agree to float rounding, not bit for bit.
  bool simd = true;
};

/// Whether this CPU runs the AVX2+FMA kernels (false on other architectures).
bool kltSimdAvailable();

/// Pattern offsets in pixels of a level, centered on the feature.
std::vector<Eigen::Vector2f> makePatchPattern(PatchPatternType type, float spacing);

/// Templates of many patches (slot = one patch), one per pyramid level: normalized sample values,
/// the Jacobian of the normalized values w.r.t. the warp increment, and the inverse Hessian.
/// Per (slot, level) the values are paddedPoints() floats and the Jacobian is three such rows
/// (d/dvx, d/dvy, d/dtheta; structure of arrays for the SIMD kernels); the padding is zero.
/// Storage is flat and grows only, so tracking allocates nothing per patch.
class PatchTemplates {
 public:
  void reset(int slots, int levels, int points);
  /// Copies every level of `from`'s slot `from_slot` into `to_slot` (same levels and points).
  void copySlot(const PatchTemplates& from, int from_slot, int to_slot);
  int slots() const { return slots_; }
  int levels() const { return levels_; }
  int paddedPoints() const { return padded_; }
  /// Points rounded up to a multiple of the SIMD width.
  static int padPoints(int points) { return (points + 7) / 8 * 8; }
  float* values(int slot, int level) { return &values_[index(slot, level) * padded_]; }
  const float* values(int slot, int level) const { return &values_[index(slot, level) * padded_]; }
  float* jacobian(int slot, int level) { return &jac_[index(slot, level) * padded_ * 3]; }
  const float* jacobian(int slot, int level) const { return &jac_[index(slot, level) * padded_ * 3]; }
  /// (sum_i J_ki, sum_i J_ki t_i) for k = 0..2: what the fused SIMD iteration needs besides J.
  float* sums(int slot, int level) { return &sums_[index(slot, level) * 6]; }
  const float* sums(int slot, int level) const { return &sums_[index(slot, level) * 6]; }
  float* hessianInverse(int slot, int level) { return &hinv_[index(slot, level) * 9]; }
  const float* hessianInverse(int slot, int level) const { return &hinv_[index(slot, level) * 9]; }
  /// Inverse of the Hessian plus the angle prior (KltConfig::angle_prior_weight; zero when off).
  float* hessianInversePrior(int slot, int level) { return &hinv_prior_[index(slot, level) * 9]; }
  const float* hessianInversePrior(int slot, int level) const { return &hinv_prior_[index(slot, level) * 9]; }
  /// The angle prior's weight in the normalized residual's units (0 when off).
  float anglePrior(int slot, int level) const { return angle_prior_[index(slot, level)]; }
  void setAnglePrior(int slot, int level, float lambda) { angle_prior_[index(slot, level)] = lambda; }
  /// Translation std (px of the level) of the alignment per count of white pixel noise on the
  /// raw image, from the Gauss-Newton Hessian (angle given): multiply by the noise sigma.
  /// Infinite for a degenerate patch.
  float positionStdPerNoise(int slot, int level) const { return position_std_[index(slot, level)]; }
  void setPositionStdPerNoise(int slot, int level, float s) { position_std_[index(slot, level)] = s; }
  bool valid(int slot, int level) const { return valid_[index(slot, level)] != 0; }
  void setValid(int slot, int level, bool v) { valid_[index(slot, level)] = v ? 1 : 0; }
  /// The finest level the patch is aligned at (KltConfig::coarse_finish_std_px); 0 or 1.
  int finestLevel(int slot) const { return finest_[static_cast<std::size_t>(slot)]; }
  void setFinestLevel(int slot, int level) { finest_[static_cast<std::size_t>(slot)] = static_cast<std::uint8_t>(level); }

 private:
  std::size_t index(int slot, int level) const {
    return static_cast<std::size_t>(slot) * levels_ + level;
  }
  int slots_ = 0, levels_ = 0, points_ = 0, padded_ = 0;
  std::vector<float> values_, jac_, sums_, hinv_, hinv_prior_, angle_prior_, position_std_;
  std::vector<std::uint8_t> valid_, finest_;
};

enum class TrackStatus : std::uint8_t {
  Ok,
  OutOfImage,     ///< the patch left the image (or the border) at level 0
  NotConverged,   ///< Gauss-Newton still moving at the end of level 0
  LowZncc,        ///< converged to a patch that does not look like the template
  BadTemplate,    ///< no usable template at level 0 (flat patch / border)
};
const char* toString(TrackStatus s);

struct TrackResult {
  TrackStatus status = TrackStatus::BadTemplate;
  Eigen::Vector2f uv{0, 0};  ///< level-0 pixel in the target image
  float angle = 0;           ///< in-plane rotation of the patch (rad), target vs reference
  float zncc = 0;
  int iterations = 0;        ///< summed over levels
};

class PatchTracker {
 public:
  explicit PatchTracker(const KltConfig& config);
  const KltConfig& config() const { return config_; }
  int numPoints() const { return static_cast<int>(pattern_.size()); }
  /// Samples of the pattern used at `level` (KltConfig::sparse_from_level).
  int numPoints(int level) const { return lattice(level, 0).n; }
  /// Pattern radius (max |o_i|) in level pixels.
  float patternRadius() const { return radius_; }
  /// Whether the AVX2 kernels run (config().simd and the CPU has them).
  bool usesSimd() const { return simd_; }

  /// Builds the templates of a patch centered at level-0 pixel `uv` of `pyr` into `slot` of `out`
  /// for every level (finest level 0). Returns whether the level-0 template is usable.
  bool makeTemplate(const ImagePyramid& pyr, const Eigen::Vector2f& uv, PatchTemplates& out,
                    int slot) const;
  /// Sets the finest level of the patch in `slot` by KltConfig::coarse_finish_std_px under the
  /// pixel noise `noise_sigma` (counts; 0: level 0). Returns whether it is level 1.
  /// A weak patch's level 1 is remade on the whole pattern (KltConfig::sparse_from_level 1); pyr
  /// and uv: those given to makeTemplate.
  bool chooseFinestLevel(const ImagePyramid& pyr, const Eigen::Vector2f& uv, PatchTemplates& out, int slot,
                         double noise_sigma) const;

  /// Aligns the template in `slot` to `target`, starting from the level-0 guess (uv, angle) at
  /// level `coarsest_level` (clamped to the pyramid) and refining down to the slot's finest
  /// level (0, or 1 for a weak patch: PatchTemplates::finestLevel); uv is always level 0's.
  /// angle_prior: the guess angle is a measurement (the gyro's), held with
  /// KltConfig::angle_prior_weight (SE2 only; no effect when the weight is 0).
  /// shape: the fixed linear part S of the warp at the guess (not optimized), x_i = S R(theta -
  /// guess_angle) o_i + t: e.g. the local Jacobian of the gyro's infinite homography, which a
  /// large rotation makes far from a rotation (a patch carried from the image's edge to its
  /// centre shrinks), times a scale change. nullptr: R(guess_angle).
  /// stop_level: refine no finer than this level. Above the slot's finest level the answer is the
  /// position reached there, unchecked (no final ZNCC or convergence test; status Ok unless the
  /// template is unusable or the iteration diverged): the start of another alignment at the
  /// finer levels (the frontend's anchor template), or of this one again with coarsest_level =
  /// the finest, which then continues exactly where it stopped.
  TrackResult track(const ImagePyramid& target, const PatchTemplates& templates, int slot,
                    const Eigen::Vector2f& guess_uv, float guess_angle, int coarsest_level,
                    bool angle_prior = false, const Eigen::Matrix2f* shape = nullptr, int stop_level = 0) const;

 private:
  /// A sampling pattern as the kernels take it: offsets padded with zeros (the center) to a
  /// multiple of 8.
  struct Lattice {
    std::vector<float> px, py;
    int n = 0, padded = 0;
  };
  /// The lattice of `level` in a patch whose finest level is `finest`: sparse on the levels that
  /// only lead to a finer one.
  const Lattice& lattice(int level, int finest) const {
    return config_.sparse_from_level > 0 && level >= config_.sparse_from_level && level > finest ? sparse_ : full_;
  }
  /// One level of makeTemplate on `lat`; false (and the level invalid) for a flat or border patch.
  bool makeLevel(const ImagePyramid& pyr, const Eigen::Vector2f& uv, PatchTemplates& out, int slot, int level,
                 const Lattice& lat) const;

  KltConfig config_;
  std::vector<Eigen::Vector2f> pattern_;
  Lattice full_, sparse_;
  float radius_ = 0;
  bool simd_ = false;
};

}  // namespace tptio
