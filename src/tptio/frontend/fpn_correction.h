#pragma once
// Scene-based fixed-pattern-noise (FPN) correction. After the camera's own flat-field correction a
// microbolometer keeps a residual offset pattern (column stripes, per-pixel offsets) of tens of
// millikelvin: as strong as the texture of a nearly isothermal scene. The pattern is fixed on the
// sensor, so patches on weak texture are held back toward zero motion: in low_contrast_hall the
// tracked flow is about half the true flow (`tptio bench tracking`, "tracked / true flow"), and the
// estimator reads that as a shorter path.
//
// The estimate is the classic temporal high-pass of scene-based NUC: while the image moves, the
// scene passes over each pixel and averages out of the pixel's spatial high-pass (the image minus
// its local box mean), the sensor-fixed pattern does not. Updates are a running mean, then an
// exponential average (the pattern drifts); a pixel whose innovation exceeds a few noise sigmas
// is left out of that frame's update (gated), so that scene edges crossing it do not burn in. The correction subtracts the estimate, scaled by the
// confidence n / (n + confidence_frames) after n updates: a young estimate is mostly the last
// frames' scene. Updates stop while the image does not move (the scene would become the pattern),
// and the estimate restarts after a NUC (the camera replaces its offset table).
// The output is 16-bit (rounded), or float counts for the tracker's pyramid (correctToFloat).
#include <cstdint>
#include <opencv2/core.hpp>
#include <vector>

#include "tptio/core/worker_pool.h"

namespace tptio {

struct FpnCorrectionConfig {
  bool enabled = true;
  /// Box half-width of the local mean removed before averaging, px. 8 (a 17 px box, the tracker's
  /// 15 px patch and a little): the pattern's structure at the patch's scale is what holds a weak
  /// patch back, and a 7 px box leaves it in. Session 22, with the anchor templates, 3 -> 8 (72-run
  /// suite): median 0.245 -> 0.255 %, geometric mean 0.283 -> 0.263 %, worst 2.04 -> 1.15 %
  /// (low_contrast_hall 1.06 / 0.47 / 1.85 / 0.54 / 2.04 / 1.15 -> 0.28 / 0.45 / 0.38 / 0.59 /
  /// 1.12 / 1.03 %); 6: 0.250 / 0.268 / 1.30; 10: 0.240 / 0.273 / 2.13.
  int highpass_radius = 8;
  double time_constant_frames = 100;   ///< exponential averaging after this many updates (running mean before)
  /// A pixel whose innovation (high-pass minus estimate) exceeds this many noise sigmas is not
  /// updated this frame: scene structure, not the pattern (0: off). Clipping the innovation to 3
  /// sigmas instead let scene edges in (fast_rotation, 36-run suite: 6.6 / 4.3 / 10.1 % of the path).
  double gate_sigmas = 3.0;
  double min_gate_counts = 1.0;        ///< the gate never below this many counts (noise-free images)
  double confidence_frames = 10;       ///< the estimate is applied with weight n / (n + this) after n updates
  /// The frontend updates only when the image moved at least this far since the last frame: the
  /// gyro's rotation at the principal point, or the median tracked step (translation).
  double min_motion_px = 0.5;
  bool reset_after_freeze = true;      ///< restart after a NUC (frozen frames)
  /// 16-bit frames on an AVX2 CPU: the box mean made inside the update's pass (the same
  /// estimate up to float rounding; false: cv::boxFilter, then the update).
  bool fused_update = true;
};

class FpnCorrector {
 public:
  explicit FpnCorrector(const FpnCorrectionConfig& config = {}) : config_(config) {}

  /// Adds one moving frame (CV_16UC1 or CV_8UC1) to the estimate; `noise_sigma` is the frame's
  /// temporal noise in counts (sets the gate). A frame of another size restarts it.
  void update(const cv::Mat& image, double noise_sigma);
  /// out = image - confidence * estimate, same type as `image`, rounded and clipped to its range.
  /// Without an estimate (or of another size) a copy. `out` may not alias `image`. pool: in row
  /// bands on its threads (same output).
  void correct(const cv::Mat& image, cv::Mat& out, WorkerPool* pool = nullptr) const;
  /// The same as float counts (CV_32FC1), neither rounded nor clipped: the tracker's level 0 in
  /// one pass (correct() + a conversion read and wrote the frame twice more).
  void correctToFloat(const cv::Mat& image, cv::Mat& out, WorkerPool* pool = nullptr) const;
  /// update(*previous, previous_noise_sigma) (skipped when `previous` is null), then
  /// correctToFloat(image, out): one pass over both frames where it can (16-bit frames of the
  /// estimate's size, AVX2, fused_update, no pool or a pool of one thread), else the two calls.
  /// The same estimate and output either way, bit for bit. So a frame's update can wait for the
  /// next frame's correction: the estimate is read once per frame instead of twice.
  void updateThenCorrectToFloat(const cv::Mat* previous, double previous_noise_sigma, const cv::Mat& image,
                                cv::Mat& out, WorkerPool* pool = nullptr);
  void reset();

  int updates() const { return updates_; }
  double confidence() const;
  /// The pattern estimate, counts (CV_32FC1; empty before the first update).
  const cv::Mat& estimate() const { return estimate_; }

 private:
  void apply(const cv::Mat& image, cv::Mat& out, bool to_float, WorkerPool* pool) const;
  /// The update's gate and rate for this frame (counts the update).
  void nextUpdate(double noise_sigma, float* gate, float* rate);

  FpnCorrectionConfig config_;
  cv::Mat estimate_;                    // CV_32F
  cv::Mat mean_;                        // scratch: the local box mean, CV_32F
  std::vector<std::int32_t> col_sums_, row_sums_;  // scratch of the fused 16-bit update
  int updates_ = 0;
};

}  // namespace tptio
