#pragma once
// Shi-Tomasi ("good features to track") on the float image: minimum eigenvalue of the
// structure tensor, computed on the raw 16-bit counts (no 8-bit view), then the shared
// nmsTopK. The default detector until ThermalPoint is selected.
//
// Optionally noise-aware (noise_aware), for nearly isothermal scenes, where plain min-eigenvalue
// ranks noise above structure: temporal noise and column FPN give every window gradient energy,
// and along an edge that energy alone makes the smaller eigenvalue large (the edge fills the
// other), so edges and noise outrank the few real corners and take the feature budget. Then:
//  1. the image is smoothed (presmooth_sigma) before the gradients: pixel noise falls, scene
//     corners (a few px across after the optics) keep their response;
//  2. the expected noise energy per window, a low percentile of the window sums of Ix^2 and
//     Iy^2 over the image (flat regions exist in every view), is subtracted from the tensor's
//     diagonal, per axis (column FPN inflates Ix^2 only);
//  3. a candidate needs min eigenvalue > min_snr x that noise energy: below it a "corner" is
//     as likely a noise pattern, which tracks nowhere.
// Measured (tptio run, 20 s, 640x512, with the detection grid): low_contrast_hall 32 -> 17 % of
// the path (tracks 2x longer, median error 0.62 -> 0.32 px), but fpn_heavy 0.035 -> 0.073 m and
// nuc_storm 0.029 -> 0.043 m (in fpn_heavy the features crowd onto the hot objects, where the
// fixed pattern is strongest): off by default.
#include <vector>

#include "tptio/frontend/detector.h"

namespace tptio {

struct ShiTomasiConfig {
  int block_size = 5;            ///< structure tensor window (pixels; 7 measured with noise_aware)
  int sobel_size = 3;            ///< derivative aperture
  /// Candidates need at least this fraction of the frame's best response (over the whole image,
  /// so the floor does not depend on the mask): it drops the weakest, noise-dominated corners.
  /// 20 s suite (`tptio run`, 12 scenarios x seeds 1, 2, 3; ATE posyaw, % of the path), same binary:
  /// 0.001 (before): median 0.38, geometric mean 0.429, worst 4.7 %; 0.002: 0.375 / 0.430 / 4.7;
  /// 0.003: 0.29 / 0.401 / 4.7 (corridors and mine_tunnel better, lab_loop 0.09 -> 0.25 % on
  /// seed 1; on seed 3 alone, not used to choose it, median 0.325 -> 0.375, geometric mean 0.474
  /// -> 0.427); 0.005 (seeds 1, 2): fast_rotation seed 2 diverged (103 %); 0.01 (goodFeaturesToTrack
  /// users' value, seeds 1, 2): corridors 0.15-0.18 % but lab_loop 0.35-0.39 % and a 160x128 demo
  /// view with fewer than 10 features in 70 % of its frames.
  double quality_level = 0.003;
  /// Candidates also need at least this multiple of the median response over the image (0: off):
  /// a floor set by the typical, mostly flat and noise-dominated, window rather than by the
  /// single strongest corner (one hot object moves a relative floor by orders of magnitude).
  /// Measured (30, quality_level 0.001, same binary): geometric mean 0.41 -> 0.36 %, the hall 3.8 -> 1.8 %,
  /// but mine_tunnel seed 2 1.9 -> 7.4 %: off.
  double median_ratio = 0.0;
  /// false: plain OpenCV cornerMinEigenVal, none of 1.-3.
  bool noise_aware = false;
  /// Gaussian sigma (px) applied before the gradients (noise_aware; 0: none).
  double presmooth_sigma = 1.5;
  /// Percentile (of all windows) of the per-axis gradient energy taken as the noise energy.
  double noise_percentile = 25;
  /// Minimum (noise-compensated min eigenvalue) / (noise energy); <= 0: no noise floor.
  double min_snr = 5.0;
};

/// The plain Shi-Tomasi response (minimum eigenvalue of the block_size^2 structure tensor of 3x3
/// Sobel gradients, reflect-101 borders): cv::cornerMinEigenVal(image, response, block_size, 3,
/// cv::BORDER_REFLECT_101) up to float rounding, in one fused pass that keeps block_size rows of
/// box sums in cache (SSE2; block sizes 3, 5, 7, else OpenCV's): 640x512, block 5, one thread:
/// 0.81 vs 2.52 ms per frame. image: CV_32FC1. response may be image itself (a row is written
/// block_size/2 rows after the last read of it). scratch: reused between calls (may be null).
void minEigenResponse(const cv::Mat& image, int block_size, cv::Mat& response, std::vector<float>* scratch = nullptr);

class ShiTomasiDetector : public Detector {
 public:
  explicit ShiTomasiDetector(const ShiTomasiConfig& config = {}) : config_(config) {}
  std::string name() const override { return "shi-tomasi"; }
  /// image: CV_16UC1, CV_8UC1 or CV_32FC1. Score = min eigenvalue (counts^2, noise compensated
  /// when noise_aware), local 3x3 maxima only.
  std::vector<Keypoint> detect(const cv::Mat& image, const cv::Mat& mask,
                               const DetectorOptions& opts) override;
  bool takesFloat() const override { return true; }
  bool hasRelativeFloor() const override { return config_.quality_level > 0; }
  /// Noise energy per window (mean of the two axes) of the last detect(); 0 in plain mode.
  double noiseEnergy() const { return noise_energy_; }

 private:
  void noiseAwareResponse();
  ShiTomasiConfig config_;
  cv::Mat f_, smooth_, ix_, iy_, ixx_, ixy_, iyy_, response_, dilated_;
  std::vector<float> sample_, response_scratch_;
  double noise_energy_ = 0;
};

}  // namespace tptio
