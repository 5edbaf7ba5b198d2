#pragma once
// The frontend: detection + frame-to-frame tracking + feature management, producing one
// FrameFeatures per camera frame for the estimator. Two implementations behind one interface:
//  * "radiometric" (default): the paper's IMU-aided radiometric KLT on the 16-bit data
//    (RadiometricFrontend, radiometric_frontend.h), with variants by name (makeFrontend);
//  * "opencv-lk": the peers' baseline (VINS-Mono / OpenVINS): per-frame 8-bit stretch,
//    goodFeaturesToTrack + calcOpticalFlowPyrLK + fundamental-matrix RANSAC (opencv_lk_frontend.h).
#include <memory>
#include <opencv2/core.hpp>
#include <string>
#include <vector>

#include "tptio/camera/camera.h"
#include "tptio/core/lie.h"
#include "tptio/core/types.h"
#include "tptio/frontend/defect_pixels.h"
#include "tptio/frontend/feature_manager.h"
#include "tptio/frontend/fpn_correction.h"
#include "tptio/frontend/frozen_frame.h"
#include "tptio/frontend/klt_tracker.h"
#include "tptio/frontend/outlier_rejection.h"
#include "tptio/frontend/shi_tomasi.h"

namespace tptio {

enum class GeometricCheck {
  Auto,        ///< 2-point with the gyro rotation when IMU samples came with the frame, else essential
  None,
  TwoPoint,    ///< translation direction with the known (gyro) rotation, on bearings
  Essential,   ///< 5-point essential matrix (OpenCV) on undistorted normalized coordinates
};
GeometricCheck parseGeometricCheck(const std::string& name);  ///< auto, none, two-point, essential

/// How the baseline makes its 8-bit view of a 16-bit frame (what VINS-Mono/OpenVINS users do).
enum class EightBitStretch {
  MinMax,      ///< per-frame min..max -> 0..255
  Percentile,  ///< per-frame 1st..99th percentile -> 0..255 (clipped)
};

/// All frontend parameters, with the defaults used by `tptio track` / `tptio run`.
struct FrontendConfig {
  // Feature management (both frontends).
  int max_features = 160;           ///< paper's tracking test: 160
  /// Radiometric: new detections only every this many frames (1: every frame) while the frame
  /// keeps at least detection_min_fraction x max_features tracks, and at once after a freeze.
  int detection_interval = 1;
  double detection_min_fraction = 0.5;
  int nms_radius = 8;               ///< paper: 8 px between features
  int border = 8;                   ///< px, no detections closer to the edge
  float min_track_distance = 2.0f;  ///< px, merged tracks: the shorter is dropped
  std::string detector = "shi-tomasi";
  std::string detector_model;       ///< ThermalPoint model path (empty: its default)
  float detector_threshold = 0.f;   ///< DetectorOptions::threshold
  bool thermalpoint_half_resolution = false;  ///< ThermalPoint on the image downsampled by 2
  int thermalpoint_threads = 0;     ///< ThermalPoint: OpenCV threads (process-wide; <= 0: keep)
  ShiTomasiConfig shi_tomasi;       ///< parameters of the shi-tomasi detector (noise floor etc.)
  /// New detections spread over a grid of cells (radiometric frontend): first up to an equal
  /// share of max_features per cell, counting the tracks already there, then the remaining
  /// capacity by score. Without it, a few high-contrast objects (a hot screen, a person) take the
  /// whole budget, and the pose is constrained from one part of the view. 0: by score only.
  /// Off: tptio run, 20 s, 640x512, 8x6 against off: low_contrast_hall 38 -> 32 % of the path,
  /// demo 0.037 -> 0.035 m, nuc_storm 0.031 -> 0.029, drone_aggressive 0.134 -> 0.120, but
  /// fast_rotation 0.51 -> 2.4 m (4x3: 1.7 m): border cells get features that fast pans lose.
  int detection_grid_cols = 0;
  int detection_grid_rows = 6;
  // Radiometric tracker.
  KltConfig klt;
  /// Threads of the radiometric frontend (the caller's included; 1: none started): the features'
  /// alignments, the defect-pixel and fixed-pattern passes in row bands, and the fixed-pattern
  /// update beside the detection. Each item writes only its own output, so the tracks are the
  /// same on any count. 1 by default: in replay `tptio run` decodes the next frame on the second
  /// of this machine's 2 cores meanwhile, and 2 threads measured no faster there (frontend 4.5-5.1
  /// ms per frame either way; starting the decode after the tracking instead gave the frontend
  /// 3.3-3.8 ms but the estimator then waited ~0.9 ms for the frame: not kept). `tptio bench
  /// tracking --scenario nuc_storm` (frames in memory): 3.1 -> 1.9 ms per frame at 159 features.
  int threads = 1;
  /// Radiometric frontends: the 3x3 binomial on pyramid level 0 before detection and tracking
  /// (ImagePyramid::smoothBase: aliased content near the Nyquist frequency does not move with
  /// the scene and biases sub-pixel alignment). Session 18, `tptio bench tracking` 10 s seed 1:
  /// noise-free demo median error 0.100 -> 0.094 px (0.063 -> 0.043 without the lag), track
  /// length 47 -> 62; nuc_storm seeds 1-3 error 0.103-0.104 -> 0.093-0.095 px, outliers
  /// 0.60-0.67 -> 0.31-0.56 %, track length 50-52 -> 75-81; low_contrast_hall track length
  /// 41 -> 66, but outliers 12.6 -> 14.1 %.
  /// But in every frame it costs the odometry (72-run suite, `tptio run` 12 scenarios x seeds
  /// 1-6: median 0.270 -> 0.370 % of the path, geometric mean 0.311 -> 0.334 %; lab_loop
  /// 0.06-0.52 -> 0.13-0.59 %; the hall 1.05-6.14 -> 0.93-2.03 %), and 0.15 ms. Off. A milder
  /// kernel (1 6 1) / 8: noise-free demo 0.097 px, suite median 0.315 %, geometric mean
  /// 0.340 %, lab_loop_moving_start seed 3 failed (107 %, one reset).
  bool klt_presmooth = false;
  /// ... only in the frames after one with too few strong tracks (coarse_finish_max_strong,
  /// where weak patches end at level 1: a scene of weak texture only). low_contrast_hall 10 s:
  /// track length 41 -> 61, outliers 12.6 -> 12.5 %, error 0.338 -> 0.339 px. Same suite: median
  /// 0.270 %, geometric mean 0.313 % (0.311), the hall 1.05-6.14 -> 1.30-3.48 % (chaotic: see
  /// docs/results_log.md), elsewhere within 0.05 % of each run.
  bool klt_presmooth_weak_texture = true;
  bool use_imu_prior = true;        ///< gyro rotation as the coarsest-level guess
  /// The gyro prior also gives each patch its shape: the local Jacobian of the infinite
  /// homography (rotation, scale, shear), not only its in-plane angle -- on the first frame after
  /// a freeze and where the camera turned at least prior_shape_min_rotation_deg since the last
  /// frame. (In every frame: demo / lab_loop / the hall 10 s, outliers 0.70 / 0.56 / 12.1 % ->
  /// 0.68 / 0.64 / 12.4 %, and ~0.1 ms per frame.)
  bool prior_shape = true;
  double prior_shape_min_rotation_deg = 5.0;
  bool forward_backward = true;     ///< track back into the previous frame and compare
  float fb_threshold_px = 1.0f;     ///< max distance between the start and the back-tracked point
  /// Drift correction (radiometric frontends; Matthews, Ishikawa and Baker 2004, "The template
  /// update problem", strategy 3). Frame to frame, each step's template is the last frame's patch,
  /// so each step's error stays in the track and adds up, and a fixed-pattern residual pulls every
  /// step toward zero motion. After each frame-to-frame alignment the track's anchor template (the
  /// patch of its first frame) is aligned once more at the finest level from that result, with
  /// the linear parts of the warps composed since: its answer is kept when it converges within
  /// anchor_max_correction_px of the frame-to-frame one, else the current patch becomes the anchor.
  bool anchor_templates = true;
  float anchor_max_correction_px = 1.0f;
  int fb_levels = 0;                ///< levels for the backward pass (0: same as klt.levels)
  GeometricCheck geometric_check = GeometricCheck::Auto;
  double ransac_threshold_px = 1.5;  ///< epipolar error threshold (px at the focal length)
  bool retry_from_neighbours = true;   ///< failed tracks: second attempt from the neighbours' residual flow
  float retry_radius_px = 80.0f;       ///< neighbours: converged tracks predicted within this distance
  float retry_min_offset_px = 4.0f;    ///< retry only when their median residual is at least this (0.5: outliers rise)
  bool retry_only_after_freeze = true; ///< only on the first frame after a NUC freeze (elsewhere outliers rise)
  int retry_rounds = 3;                ///< rounds; each takes the neighbours the previous ones recovered
  /// The retry also shapes the pattern by the neighbours' local affine change of the image
  /// (least squares over their predicted -> tracked positions), forward by A and backward by
  /// A^-1: a patch that moved along the rays or past a slanted surface over a long gap.
  bool retry_shape = true;
  float retry_min_shape_change = 0.05f;  ///< retry for the shape alone when ||A - I|| is at least this
  float retry_max_stretch = 1.5f;        ///< A's singular values in [1 / this, this], or no shape
  /// Sensor-pinned tracks: a corner of the fixed-pattern noise is fixed on the sensor, so it
  /// "tracks" perfectly with zero flow while the camera moves. A track that stayed within
  /// pinned_max_motion_px of its birth pixel while the gyro rotation alone would have carried a
  /// point at infinity more than pinned_min_rotation_px is dropped, and no detection is made near
  /// that pixel for pinned_mask_frames (the pattern stays where it is). Needs the IMU prior.
  /// Off since the time-offset random walk (5524b63): tptio run, 20 s, 640x512, on -> off:
  /// fpn_heavy 0.035 -> 0.032 m, demo 0.024 -> 0.023, corridor_smoke_heavy 0.183 -> 0.118,
  /// corridor_smoke_light 0.160 -> 0.132, fast_rotation 0.092 -> 0.098 (before it, fpn_heavy
  /// needed it: 0.048 -> 0.033). Why it hurts the corridor runs is not established (testing only
  /// the last 30 frames of a track, against the residual gyro bias, was worse: 0.158 m).
  bool reject_pinned = false;
  float pinned_max_motion_px = 0.5f;
  float pinned_min_rotation_px = 3.0f;
  int pinned_mask_frames = 300;
  /// No detections for this many frames where a young track failed (0: off; config keys
  /// frontend.cooldown_frames / cooldown_max_age / cooldown_min_tracks), while the frame has at
  /// least cooldown_min_tracks tracks. The detector likes occlusion corners (T-junctions of depth
  /// edges), which slide as the camera translates: on nuc_storm 96 % of the tracks lost by the
  /// forward-backward and convergence checks sit on a depth edge, half of them one frame after
  /// their detection, and the detector picks the same corner again next frame (`tptio bench
  /// tracking --scenario nuc_storm --duration 10 --depth-edges`). Where tracks are few every
  /// candidate counts (corridors, ~34 per frame: the cool-down everywhere cost 10 % of them and
  /// doubled some ATEs), hence the floor. Session 16, bench tracking nuc_storm 10 s seed 1, off ->
  /// 30 frames with floor 60: mean track length 30.6 -> 51.3 (LK 28.2), outliers 1.45 -> 0.80 %,
  /// features per frame 85.4 -> 83.2; 72-run odometry suite (`tptio run`, 12 scenarios x seeds
  /// 1-6, 20 s): median 0.265 -> 0.275 %, geometric mean 0.319 -> 0.315 %, worst 3.90 % (hall)
  /// unchanged; floor 100: 0.275 / 0.314 / 3.90 (track length 45.7); no floor: 0.315 / 0.334 / 4.52.
  int cooldown_frames = 30;
  int cooldown_max_age = 2;            ///< "young": seen in at most this many frames
  int cooldown_min_tracks = 60;        ///< cool-down only while the frame has this many tracks (0: always)
  /// Detection gate (radiometric frontends): a new detection is kept only if the tracker can
  /// localize its patch to this std (px) under the frame's pixel noise (noise sigma x
  /// PatchTemplates::positionStdPerNoise of its level-0 template). Weak corners on smooth
  /// thermal gradients pass the detector's relative quality floor but the fixed pattern and the
  /// noise pull their alignment: in corridor_smoke_heavy (20 s, frame pairs) the corners with a
  /// predicted std under 0.03 px are off by > 1 px in 1 % of the pairs, those above in 40-50 %.
  /// 0: off. On by default since session 12 with the floor below (36-run suite, off -> 0.05 px /
  /// 60: median 0.270 -> 0.285 %, geometric mean 0.365 -> 0.346 %, worst 4.46 -> 2.81 %;
  /// low_contrast_hall 4.29 / 4.46 / 2.46 -> 2.43 / 2.81 / 1.46 %; without the floor the hall
  /// gets no feature at all).
  float max_detection_std_px = 0.05f;
  /// ... but while the frame has fewer features than this (tracks + gated detections), refused
  /// detections fill up to it, best first by the detector's score.
  int detection_gate_min_features = 60;
  /// ... and only while the frame holds fewer well-localized features (tracks born under
  /// max_detection_std_px, and this frame's accepted detections) than this: a scene of weak
  /// texture only (the hall) needs the refused ones, a scene with some strong corners is better
  /// without them (the best of the refused sit on depth edges and slide). 0: no such limit.
  int detection_gate_fill_max_strong = 0;
  /// A frame left with fewer features than this (tracks + the detections above) detects once more
  /// with the detector's relative floor scaled by starvation_floor_scale (Shi-Tomasi:
  /// quality_level) and takes the best new ones up to it, ungated. The relative floor is set by
  /// the frame's strongest corner, so one hot object (a mine's lights) leaves the bare walls none:
  /// mine_tunnel's way back had 2-5 features for 25 s and its speed fell to 0.64x the truth.
  /// Measured (session 28, `tptio run`, the option off vs on, defaults otherwise; ATE posyaw % of the path, median / geometric
  /// mean / worst / runs > 1 %): full-length suite (the scenarios' own 20-120 s, seeds 1-3, 36 runs)
  /// off -> 30 at 0.1: 0.375 / 0.384 / 3.49 / 4 -> 0.365 / 0.334 / 1.12 / 3 (mine_tunnel 3.49 / 2.94 /
  /// 1.69 -> 0.25 / 0.47 / 0.42 %, fast_rotation 0.70 / 0.43 / 0.56 -> 1.10 / 0.46 / 1.07 %); 20 s suite
  /// (72 runs): 0.240 / 0.266 / 1.50 / 1 -> 0.215 / 0.253 / 1.50 / 2. Floor scale 0 (any local
  /// maximum) for every frame instead (quality_level 0): corridors fail (245-269 %).
  /// Default 20 since session 29 (with the estimator's adaptive loss scale; off -> 20 / 30):
  /// full length 0.290 / 0.331 / 3.45 / 4 -> 0.280 / 0.290 / 1.12 / 2 / 0.275 / 0.286 / 1.12 / 1
  /// (mine_tunnel 3.45 / 2.70 / 1.76 -> 0.28 / 0.78 / 1.04 / 0.41 / 0.80 / 0.39 %, fast_rotation
  /// seeds 1, 3 0.61 / 0.45 -> 0.62 / 0.96 / 1.00 / 0.57 %); 20 s suite 0.245 / 0.267 / 1.42 / 1 ->
  /// 0.250 / 0.262 / 1.42 / 3 / 0.225 / 0.253 / 1.43 / 2 (the mine's 20 s runs move both ways:
  /// seeds 2, 4, 6 0.44 / 0.40 / 0.65 -> 0.11 / 1.03 / 1.08 % at 20). Not 30 (or 25): the 20 ms
  /// camera-offset fault test (a 320x256 demo, 10 s, where 82 of 301 frames have fewer than 30
  /// features) then fails its 2x-of-nominal bound (25: 0.033 m against a nominal 0.012 m): the weak
  /// corners hurt while the time offset is wrong. 0: off. Mines and other bare scenes with a
  /// well-synchronized camera: `frontend: {starvation_min_features: 30}`.
  int starvation_min_features = 20;
  double starvation_floor_scale = 0.1;
  /// Weak patches end at level 1 (klt.coarse_finish_std_px) only while the frame has fewer than
  /// this many tracks localized within that std (counted by their std at detection, the new
  /// detections included): a scene of weak texture only (the hall), not one where a few weak
  /// corners sit beside strong ones (there a weak track that lives longer at level 1 is more often
  /// a wrong one). 36-run suite, 0.05 px and no limit -> 10 (counted then by the tracks' current
  /// std) -> 3: median 0.325 -> 0.295 -> 0.285 % of the path, worst 1.63 % throughout (the hall);
  /// without a limit the corridors went 0.09-0.54 -> 0.17-0.46 %, with 10 fast_rotation 2.76 %
  /// (seed 2; 2.49 % counted at detection, which a pan's smear does not lower). fast_rotation has weak
  /// views between its pans (level 1 in 62 of 301 frames; a limit on the gyro's rotation per
  /// frame, 4-20 px, left 54-62): 1.13 / 1.21 / 0.76 -> 1.37 / 1.36 / 0.93 % with 3.
  int coarse_finish_max_strong = 3;
  FrozenFrameConfig frozen;
  DefectPixelConfig defect_pixels;  ///< radiometric frontends: replace dead/stuck pixels first
  /// Radiometric frontends: subtract a scene-based estimate of the fixed pattern before tracking
  /// (fpn_correction.h; the estimate is updated only while the gyro or the tracks say the image moves).
  FpnCorrectionConfig fpn_correction;
  // OpenCV LK baseline (VINS-Mono defaults).
  int lk_window = 21;
  int lk_levels = 3;
  EightBitStretch lk_stretch = EightBitStretch::MinMax;
  double lk_fundamental_threshold_px = 1.0;  ///< VINS F_THRESHOLD, on a virtual 460 px camera
  double lk_quality_level = 0.01;             ///< goodFeaturesToTrack qualityLevel
  // Diagnostics.
  bool record_lost_tracks = false;  ///< fill FrontendStats::lost_tracks (bench: were the rejections right?)
};

enum class LossReason : std::uint8_t {
  OutOfImage, NotConverged, LowZncc, BadTemplate, ForwardBackward, Geometric, Crowded, LkFailed,
  SensorPinned  ///< stayed on the sensor while the camera turned: a fixed-pattern-noise corner
};
const char* toString(LossReason r);

/// Why tracks ended (counts of tracks).
struct TrackLossCounts {
  long out_of_image = 0;
  long not_converged = 0;
  long low_zncc = 0;
  long bad_template = 0;
  long forward_backward = 0;
  long geometric = 0;      ///< RANSAC outlier
  long crowded = 0;        ///< merged into a longer track
  long lk_failed = 0;      ///< baseline: calcOpticalFlowPyrLK status 0
  long sensor_pinned = 0;  ///< fixed-pattern-noise corner (FrontendConfig::reject_pinned)
  long total() const {
    return out_of_image + not_converged + low_zncc + bad_template + forward_backward + geometric + crowded +
           lk_failed + sensor_pinned;
  }
  TrackLossCounts& operator+=(const TrackLossCounts& o);
  void add(LossReason r);  ///< one more track lost for r
};

/// One track that ended this frame (FrontendConfig::record_lost_tracks).
struct LostTrack {
  std::int64_t id = -1;
  LossReason reason = LossReason::OutOfImage;
  int length = 0;               ///< frames the track had been seen in before this one
  Vec2 uv_prev{0, 0};           ///< pixel in the previous frame
  bool has_candidate = false;   ///< the tracker produced a position that a check then refused
  Vec2 uv_candidate{0, 0};      ///< that position in this frame
};

/// Wall time of the stages of one frame, milliseconds.
struct FrontendTimings {
  double frozen_check = 0;
  double pyramid = 0;      ///< defect pixels + fixed-pattern correction and update + float pyramid (radiometric) / 8-bit stretch + pyramid (baseline)
  double prediction = 0;   ///< gyro integration and per-feature prediction
  double tracking = 0;     ///< alignment, templates, forward-backward
  double rejection = 0;    ///< bearings, RANSAC, crowding
  double detection = 0;    ///< detector + templates of the new features
  double trackingTotal() const { return frozen_check + pyramid + prediction + tracking + rejection; }
  double total() const { return trackingTotal() + detection; }
};

struct FrontendStats {
  FrontendTimings timings;
  TrackLossCounts lost;  ///< this frame
  std::vector<LostTrack> lost_tracks;  ///< this frame, when FrontendConfig::record_lost_tracks
  int tracked = 0;       ///< features continued from the previous frame
  int detected = 0;      ///< new features
  int retried_ok = 0;    ///< tracks saved by the second attempt from the neighbours' flow
  int untrackable = 0;   ///< detections refused by the gate (FrontendConfig::max_detection_std_px)
  int starvation_detections = 0;  ///< new features from the lowered floor (FrontendConfig::starvation_min_features)
  /// Templates made at level 1 this frame (KltConfig::coarse_finish_std_px): tracks that passed the
  /// alignment (before RANSAC and crowding) and new detections.
  int coarse_finished = 0;
  bool frozen = false;
  double frame_difference = 0;  ///< mean |I_k - I_k-1| (frozen check)
  double noise_sigma = 0;       ///< noise estimate (frozen check)
  int defect_pixels = 0;        ///< pixels replaced by the defect correction
  double fpn_confidence = 0;    ///< weight of the fixed-pattern estimate subtracted (0: none)
};

class Frontend {
 public:
  virtual ~Frontend() = default;
  virtual std::string name() const = 0;
  /// One camera frame. t: image time in the IMU clock; image: CV_16UC1 (CV_8UC1 accepted);
  /// imu_since_last: the IMU samples since the previous call (time ordered, any overlap with
  /// earlier calls is ignored). Returns the features of this frame; frozen frames return
  /// frozen = true and no features.
  FrameFeatures process(Timestamp t, const cv::Mat& image, const std::vector<ImuSample>& imu_since_last);
  FrameFeatures process(Timestamp t, const cv::Mat& image, const std::vector<ImuSample>& imu_since_last,
                        const Vec3& gyro_bias) {
    setGyroBias(gyro_bias);
    return process(t, image, imu_since_last);
  }
  /// Gyro bias (rad/s, IMU frame) subtracted in the rotation prior from now on.
  void setGyroBias(const Vec3& bias) { gyro_bias_ = bias; }
  const Vec3& gyroBias() const { return gyro_bias_; }
  const FrontendStats& lastStats() const { return last_; }
  const TrackLossCounts& totalLost() const { return total_lost_; }
  long framesProcessed() const { return frames_; }
  long framesFrozen() const { return frozen_frames_; }

 protected:
  virtual FrameFeatures processFrame(Timestamp t, const cv::Mat& image, bool have_imu) = 0;
  /// R_c1_c0 from the buffered gyro samples between t0 and t1 (identity without samples).
  Mat3 cameraRotation(Timestamp t0, Timestamp t1) const;
  /// Drops buffered IMU samples that are no longer needed for intervals starting at t.
  void pruneImu(Timestamp t);

  Frontend(const CameraModel& camera, const SE3& T_c_i, const FrontendConfig& config)
      : camera_(camera), T_c_i_(T_c_i), config_(config) {}
  CameraModel camera_;
  SE3 T_c_i_;
  FrontendConfig config_;
  FrontendStats last_;

 private:
  Vec3 gyro_bias_ = Vec3::Zero();
  std::vector<ImuSample> imu_;
  TrackLossCounts total_lost_;
  long frames_ = 0, frozen_frames_ = 0;
};

/// Names: "radiometric" (the default: `config.klt`'s warp and photometric model, by default
/// translation with the gyro's angle + affine), "radiometric-se2" (SE(2) + affine, the paper's
/// warp), "radiometric-meannorm" (SE(2) + the paper's mean normalization),
/// "radiometric-translation" (translation + affine),
/// "radiometric-noimu" (default without the gyro prior), "opencv-lk" (baseline).
/// The variant name overrides the matching fields of `config`. Throws std::invalid_argument.
std::unique_ptr<Frontend> makeFrontend(const std::string& name, const CameraModel& camera, const SE3& T_c_i,
                                       const FrontendConfig& config = {});
std::vector<std::string> frontendNames();

}  // namespace tptio
