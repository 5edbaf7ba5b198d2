#pragma once
// The paper's frontend: IMU-aided radiometric KLT on the float pyramid of the 16-bit frames,
// with forward-backward and geometric checks, frozen-frame skipping and the shared feature
// manager. See frontend.h for the interface and klt_tracker.h for the alignment.
#include <memory>
#include <string>

#include "tptio/core/worker_pool.h"
#include "tptio/frontend/detector.h"
#include "tptio/frontend/frontend.h"
#include "tptio/frontend/image_pyramid.h"

namespace tptio {

class RadiometricFrontend : public Frontend {
 public:
  RadiometricFrontend(std::string name, const CameraModel& camera, const SE3& T_c_i, const FrontendConfig& config);
  std::string name() const override { return name_; }
  const FeatureManager& features() const { return manager_; }
  /// The detector in use (for logging).
  const Detector& detector() const { return *detector_; }
  /// The fixed-pattern correction's state (diagnostics: its estimate against the simulator's pattern).
  const FpnCorrector& fpnCorrection() const { return fpn_; }

 protected:
  FrameFeatures processFrame(Timestamp t, const cv::Mat& image, bool have_imu) override;

 private:
  /// noise_sigma: the frame's pixel noise std (counts), for the detection gate and the coarse finish.
  void detectNew(const cv::Mat& image, double noise_sigma);
  /// The detections to add (best first), spread over the detection grid (see FrontendConfig).
  std::vector<Keypoint> spreadOverGrid(const std::vector<Keypoint>& candidates, int capacity, int width,
                                       int height);
  /// The candidates (order kept) whose level-0 template localizes to FrontendConfig::max_detection_std_px
  /// under the image noise `noise_sigma` (counts).
  std::vector<Keypoint> trackableOnly(const std::vector<Keypoint>& candidates, double noise_sigma);
  /// The noise sigma to give PatchTracker::chooseFinestLevel (each new template's finest level),
  /// or 0 (every patch to level 0) while the frame has FrontendConfig::coarse_finish_max_strong
  /// well-localized tracks or more.
  double coarseFinishNoise(double noise_sigma) const;
  /// Tracks whose predicted localization std at detection (Track::sigma_birth_px) is within limit_px.
  int tracksLocalizedWithin(double limit_px) const;
  FrameFeatures output(Timestamp t) const;

  std::string name_;
  PatchTracker tracker_;
  std::unique_ptr<Detector> detector_;
  FeatureManager manager_;
  FrozenFrameDetector frozen_;
  ImagePyramid pyr_prev_, pyr_cur_;
  cv::Mat corrected_, median_scratch_;
  FpnCorrector fpn_;
  cv::Mat fpn_corrected_;
  /// One thread: a moving frame's fixed-pattern update waits for the next frame's correction, to
  /// run in its pass (FpnCorrector::updateThenCorrectToFloat); the frame it adds, its noise.
  cv::Mat fpn_pending_;
  bool fpn_pending_valid_ = false;
  double fpn_pending_noise_ = 0;
  std::vector<float> step_flow_;  ///< |uv - previous uv| of the tracks kept this frame (fixed-pattern motion test; scratch)
  PatchTemplates tmpl_prev_, tmpl_cur_;
  /// Anchor templates (FrontendConfig::anchor_templates), one slot per track (Track::anchor_slot).
  PatchTemplates anchors_;
  std::vector<std::uint8_t> anchor_used_;  ///< slots of anchors_ held by a track (see markAnchors)
  /// Marks the anchor slots of the manager's tracks as used, the others as free.
  void markAnchors();
  /// A free anchor slot, marked used (-1: none).
  int takeAnchorSlot();
  /// Makes template slot `tmpl_slot` of tmpl_cur_ the anchor of `tr` (a slot is taken if it has none).
  void setAnchor(Track& tr, int tmpl_slot);
  PatchTemplates tmpl_gate_;  ///< one level-0 template: the detection gate's scratch
  bool have_prev_ = false;
  bool after_freeze_ = false;  ///< frozen frames were skipped since the previous tracked frame
  Timestamp t_prev_ = 0;
  int next_slot_ = 0;
  WorkerPool pool_;  ///< FrontendConfig::threads: alignments, image bands, the fixed-pattern update
  // Per-frame scratch (reused).
  std::vector<Vec2> pred_uv_;
  std::vector<Eigen::Vector2f> prev_uv_;
  std::vector<Vec2> residual_uv_, residual_d_, tried_offset_;
  std::vector<Eigen::Matrix2f> pred_shape_;
  int frames_since_detection_ = 1 << 20;  ///< FrontendConfig::detection_interval (large: detect on the first frame)
  std::vector<std::size_t> near_;
  std::vector<double> fit_residual_, fit_sorted_;  ///< scratch of the retry's neighbour fit
  struct CooldownSpot {
    Vec2 uv;          ///< current-frame pixel (moved with the rotation prediction)
    int frames_left;
  };
  std::vector<CooldownSpot> cooldown_;  ///< where fresh detections just failed: no detections there for a while
  std::vector<CooldownSpot> pinned_;    ///< sensor pixels of fixed-pattern-noise corners (not moved)
  cv::Mat mask_cooldown_;
  std::vector<int> cell_count_;  ///< features per detection-grid cell (scratch)
  std::vector<double> pred_angle_;
  std::vector<std::uint8_t> keep_;
  std::vector<Vec3> f0_, f1_;
  std::vector<Vec2> xy0_, xy1_;
  std::vector<int> idx_;
};

}  // namespace tptio
