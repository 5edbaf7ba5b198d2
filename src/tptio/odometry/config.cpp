#include "tptio/odometry/config.h"

#include <yaml-cpp/yaml.h>

#include <functional>
#include <map>
#include <sstream>

#include "tptio/core/error.h"

namespace tptio::odometry {
namespace {

struct Field {
  std::function<void(const YAML::Node&, const std::string&)> parse;
  std::function<std::string()> value;
  std::string doc;
};
using Section = std::vector<std::pair<std::string, Field>>;

std::string lineOf(const YAML::Node& n) {
  const auto m = n.Mark();
  return m.line >= 0 ? std::to_string(m.line + 1) : "";
}

template <typename T>
Field num(T* p, const std::string& doc) {
  Field f;
  f.parse = [p](const YAML::Node& n, const std::string& where) {
    try {
      if (!n.IsScalar()) throw YAML::Exception(n.Mark(), "not a scalar");
      *p = n.as<T>();
    } catch (const YAML::Exception&) {
      throw InputError(where + ": expected " + (std::is_same_v<T, bool> ? "true/false" : std::is_integral_v<T> ? "an integer" : "a number") +
                       ", got '" + (n.IsScalar() ? n.Scalar() : std::string("a non-scalar")) + "'");
    }
  };
  f.value = [p] {
    std::ostringstream os;
    if constexpr (std::is_same_v<T, bool>)
      os << (*p ? "true" : "false");
    else
      os << *p;
    return os.str();
  };
  f.doc = doc;
  return f;
}
Field str(std::string* p, const std::string& doc) {
  Field f;
  f.parse = [p](const YAML::Node& n, const std::string& where) {
    if (!n.IsScalar()) throw InputError(where + ": expected a string");
    *p = n.Scalar();
  };
  f.value = [p] { return "\"" + *p + "\""; };
  f.doc = doc;
  return f;
}

/// An enum field: parse(name) throws std::invalid_argument for an unknown name.
template <typename E>
Field enumField(E* p, E (*parse)(const std::string&), std::string (*name)(E), const std::string& doc) {
  Field f;
  f.parse = [p, parse](const YAML::Node& n, const std::string& where) {
    if (!n.IsScalar()) throw InputError(where + ": expected a string");
    try {
      *p = parse(n.Scalar());
    } catch (const std::invalid_argument& e) {
      throw InputError(where + ": " + e.what());
    }
  };
  f.value = [p, name] { return "\"" + name(*p) + "\""; };
  f.doc = doc;
  return f;
}

std::map<std::string, Section> schema(OdometryConfig& c) {
  auto& fe = c.frontend;
  auto& e = c.estimator;
  auto& p = c.pipeline;
  std::map<std::string, Section> s;
  s["frontend"] = {
      {"name", str(&c.frontend_name, "radiometric (klt_warp, klt_photometric) | radiometric-se2 | radiometric-meannorm | radiometric-translation | radiometric-noimu | opencv-lk")},
      {"detector", str(&fe.detector, "shi-tomasi | thermalpoint | fast | ... (detector_factory.h)")},
      {"detector_model", str(&fe.detector_model, "ThermalPoint model path (empty: the default)")},
      {"thermalpoint_half_resolution", num(&fe.thermalpoint_half_resolution, "thermalpoint: infer on the image downsampled by 2 (keypoints mapped back)")},
      {"thermalpoint_threads", num(&fe.thermalpoint_threads, "thermalpoint: OpenCV threads for the inference (process-wide cv::setNumThreads; <= 0: OpenCV's default)")},
      {"detector_threshold", num(&fe.detector_threshold, "detector: minimum score of a new detection (thermalpoint: probability; 0: the detector's default)")},
      {"shi_tomasi_noise_aware", num(&fe.shi_tomasi.noise_aware, "shi-tomasi: noise-compensated structure tensor and noise floor (false: plain min eigenvalue)")},
      {"shi_tomasi_presmooth_sigma", num(&fe.shi_tomasi.presmooth_sigma, "shi-tomasi: Gaussian sigma before the gradients, px (noise_aware)")},
      {"shi_tomasi_min_snr", num(&fe.shi_tomasi.min_snr, "shi-tomasi: min eigenvalue over the image's noise energy needed (0: any)")},
      {"shi_tomasi_quality_level", num(&fe.shi_tomasi.quality_level, "shi-tomasi: candidates need at least this fraction of the frame's best response (goodFeaturesToTrack's qualityLevel)")},
      {"shi_tomasi_median_ratio", num(&fe.shi_tomasi.median_ratio, "shi-tomasi: candidates need at least this multiple of the image's median response (0: off)")},
      {"shi_tomasi_block_size", num(&fe.shi_tomasi.block_size, "shi-tomasi: structure tensor window, px")},
      {"max_features", num(&fe.max_features, "features kept per frame")},
      {"starvation_min_features", num(&fe.starvation_min_features, "fewer features than this: detect again with a lowered relative floor (0: off)")},
      {"starvation_floor_scale", num(&fe.starvation_floor_scale, "... the detector's relative floor (shi-tomasi quality_level) times this")},
      {"detection_interval", num(&fe.detection_interval, "radiometric: detect every this many frames (1: every frame) while the frame keeps detection_min_fraction x max_features tracks")},
      {"detection_min_fraction", num(&fe.detection_min_fraction, "... below this share of max_features: detect in this frame")},
      {"detection_grid_cols", num(&fe.detection_grid_cols, "new detections spread over this many cell columns first (0: by score only)")},
      {"detection_grid_rows", num(&fe.detection_grid_rows, "... and cell rows")},
      {"nms_radius", num(&fe.nms_radius, "px between features")},
      {"border", num(&fe.border, "px, no detections closer to the image edge")},
      {"threads", num(&fe.threads, "radiometric: threads of the frontend, its own included: alignments, image passes in row bands, fixed-pattern update beside detection (same tracks on any count)")},
      {"use_imu_prior", num(&fe.use_imu_prior, "gyro rotation as the tracker's initial guess")},
      {"prior_shape", num(&fe.prior_shape, "radiometric: the gyro prior also gives each patch its shape (the local Jacobian of the rotation's homography) after a freeze and in fast turns")},
      {"prior_shape_min_rotation_deg", num(&fe.prior_shape_min_rotation_deg, "... fast turn: at least this rotation since the last frame, deg")},
      {"retry_from_neighbours", num(&fe.retry_from_neighbours, "radiometric: after a freeze, failed tracks get another attempt from their converged neighbours' flow")},
      {"retry_rounds", num(&fe.retry_rounds, "... in up to this many rounds (each with the tracks the last recovered)")},
      {"retry_shape", num(&fe.retry_shape, "... with the patch shaped by the neighbours' local affine change")},
      {"klt_presmooth", num(&fe.klt_presmooth, "radiometric: 3x3 binomial on the full-resolution level before detection and tracking")},
      {"klt_presmooth_weak_texture", num(&fe.klt_presmooth_weak_texture, "... only after a frame with fewer strong tracks than coarse_finish_max_strong")},
      {"forward_backward", num(&fe.forward_backward, "track back and compare")},
      {"fb_threshold_px", num(&fe.fb_threshold_px, "forward-backward distance threshold, px")},
      {"anchor_templates", num(&fe.anchor_templates, "radiometric: drift correction, each track's first patch aligned again after each frame-to-frame step")},
      {"anchor_max_correction_px", num(&fe.anchor_max_correction_px, "... its answer kept within this distance of the frame-to-frame one, px (else the anchor is retaken)")},
      {"reject_pinned", num(&fe.reject_pinned, "drop tracks that stay on the sensor while the camera turns (FPN corners)")},
      {"pinned_max_motion_px", num(&fe.pinned_max_motion_px, "sensor-pinned: at most this motion since detection, px")},
      {"pinned_min_rotation_px", num(&fe.pinned_min_rotation_px, "sensor-pinned: while the rotation alone moved a point this far, px")},
      {"pinned_mask_frames", num(&fe.pinned_mask_frames, "no detections near a pinned pixel for this many frames")},
      {"ransac_threshold_px", num(&fe.ransac_threshold_px, "epipolar RANSAC threshold, px")},
      {"klt_pattern", enumField<PatchPatternType>(&fe.klt.pattern, parsePatchPattern, toString, "KLT patch pattern: disc52 | square9 | square11 | square13 | square15")},
      {"klt_warp", enumField<WarpModel>(&fe.klt.warp, parseWarpModel, toString, "KLT warp of frontend 'radiometric': translation (the angle is the gyro's) | se2 (the paper's)")},
      {"klt_photometric", enumField<PhotometricModel>(&fe.klt.photometric, parsePhotometricModel, toString, "KLT photometric model of frontend 'radiometric': affine (gain + offset) | mean-normalized (the paper's, gain)")},
      {"klt_pattern_spacing", num(&fe.klt.pattern_spacing, "KLT sample spacing, px of each pyramid level")},
      {"klt_max_iterations", num(&fe.klt.max_iterations, "KLT: Gauss-Newton iterations per level at most")},
      {"klt_step_tolerance", num(&fe.klt.step_tolerance, "KLT: converged at the finest level when an update moves the patch less, px")},
      {"klt_coarse_step_tolerance", num(&fe.klt.coarse_step_tolerance, "KLT: the same on the coarser levels, px of the level")},
      {"klt_sparse_from_level", num(&fe.klt.sparse_from_level, "KLT: levels from this one up sample every other row and column of the pattern (0: all levels the whole pattern)")},
      {"klt_angle_prior_weight", num(&fe.klt.angle_prior_weight, "SE2 KLT: weight of the gyro's in-plane rotation as a prior, relative to the patch's own (0: free angle)")},
      {"klt_coarse_finish_std_px", num(&fe.klt.coarse_finish_std_px, "KLT: patches whose level-0 alignment std under the frame noise exceeds this (px) are aligned down to level 1 only (0: off)")},
      {"cooldown_frames", num(&fe.cooldown_frames, "radiometric: no detections for this many frames where a young track failed (0: off)")},
      {"cooldown_max_age", num(&fe.cooldown_max_age, "... young: seen in at most this many frames")},
      {"cooldown_min_tracks", num(&fe.cooldown_min_tracks, "... applied only while the frame has at least this many tracks (0: always)")},
      {"fpn_correction", num(&fe.fpn_correction.enabled, "radiometric: subtract a scene-based estimate of the fixed-pattern noise before tracking")},
      {"fpn_highpass_radius", num(&fe.fpn_correction.highpass_radius, "fpn correction: box half-width of the local mean removed, px")},
      {"fpn_time_constant_frames", num(&fe.fpn_correction.time_constant_frames, "fpn correction: exponential averaging over about this many moving frames")},
      {"fpn_gate_sigmas", num(&fe.fpn_correction.gate_sigmas, "fpn correction: pixels whose change exceeds this many noise sigmas are not updated (0: off)")},
      {"fpn_confidence_frames", num(&fe.fpn_correction.confidence_frames, "fpn correction: estimate applied with weight n / (n + this) after n updates")},
      {"fpn_min_motion_px", num(&fe.fpn_correction.min_motion_px, "fpn correction: update only when the image moved this far since the last frame (gyro rotation or median tracked step), px")},
      {"detection_gate_fill_max_strong", num(&fe.detection_gate_fill_max_strong, "detection_gate_min_features fills up with refused detections only while the frame has fewer well-localized features than this (0: no limit)")},
      {"detection_gate_min_features", num(&fe.detection_gate_min_features, "max_detection_std_px: below this many features in the frame, refused detections fill up to it (best score first)")},
      {"coarse_finish_max_strong", num(&fe.coarse_finish_max_strong, "klt_coarse_finish_std_px applies only while the frame has fewer than this many tracks localized within that std")},
      {"max_detection_std_px", num(&fe.max_detection_std_px, "new detections need a predicted localization std under the frame's noise below this, px (0: off)")},
  };
  s["estimator"] = {
      {"window_size", num(&e.window_size, "keyframes in the sliding window")},
      {"keyframe_parallax_px", num(&e.keyframe_parallax_px, "keyframe parallax, px at a 460 px focal length")},
      {"keyframe_min_tracks", num(&e.keyframe_min_tracks, "fewer continued tracks: keyframe")},
      {"keyframe_min_track_ratio", num(&e.keyframe_min_track_ratio, "... and fewer than this fraction of the previous frame's features")},
      {"keyframe_min_covisible_ratio", num(&e.keyframe_min_covisible_ratio, "keyframe when fewer than this fraction of the candidate's tracks were seen in the last keyframe (0: off)")},
      {"drop_non_keyframes_while_filling", num(&e.drop_non_keyframes_while_filling, "marginalize non-keyframes also while the window fills after initialization")},
      {"gravity", num(&e.gravity, "m/s^2")},
      {"pixel_sigma", num(&e.pixel_sigma, "reprojection noise std, px")},
      {"motion_sigma_s", num(&e.motion_sigma_s, "reprojection noise growing with image speed (lag smear), s; 0: off")},
      {"robust_loss", str(&e.robust_loss, "cauchy | huber | none")},
      {"robust_scale", num(&e.robust_scale, "loss scale in standard deviations")},
      {"robust_scale_adaptive_min", num(&e.robust_scale_adaptive_min, "the loss scale follows the median residual, down to this fraction of robust_scale (0: fixed)")},
      {"robust_scale_adaptive_min_observations", num(&e.robust_scale_adaptive_min_observations, "... tighter only while the window holds this many reprojection residuals")},
      {"max_features", num(&e.max_features, "tracks in the optimization at most")},
      {"min_track_observations", num(&e.min_track_observations, "a track enters the solve once seen in this many frames")},
      {"min_depth", num(&e.min_depth, "m")},
      {"max_depth", num(&e.max_depth, "m")},
      {"min_triangulation_angle_deg", num(&e.min_triangulation_angle_deg, "parallax to triangulate a track")},
      {"low_parallax_min_rotation_deg", num(&e.low_parallax_min_rotation_deg, "a track without that parallax, seen while the camera turned more than this (deg), enters the solve at an assumed depth (0: off)")},
      {"low_parallax_depth_m", num(&e.low_parallax_depth_m, "... that depth when the window has fewer than 5 triangulated tracks (else their median), m")},
      {"low_parallax_depth_sigma", num(&e.low_parallax_depth_sigma, "... std of a prior on its inverse depth, relative to the assumed one (0: none)")},
      {"pinned_max_motion_px", num(&e.pinned_max_motion_px, "sensor-pinned track: moved at most this in the window, px (0: off)")},
      {"pinned_min_rotation_px", num(&e.pinned_min_rotation_px, "... while the window's rotation moved a point at infinity more, px")},
      {"max_iterations", num(&e.max_iterations, "solver iterations per frame")},
      {"function_tolerance", num(&e.function_tolerance, "solver: relative cost change that ends a solve")},
      {"parameter_tolerance", num(&e.parameter_tolerance, "solver: relative step that ends a solve")},
      {"resolve_after_outliers", num(&e.resolve_after_outliers, "solve again when outliers were removed")},
      {"min_outliers_to_resolve", num(&e.min_outliers_to_resolve, "outliers removed that trigger the second solve")},
      {"max_solver_time_s", num(&e.max_solver_time_s, "solver wall-time limit (0: none, deterministic)")},
      {"num_threads", num(&e.num_threads, "Ceres threads")},
      {"eliminate_depths_only", num(&e.eliminate_depths_only, "Schur-eliminate the inverse depths only (else Ceres' ordering)")},
      {"outlier_chi2", num(&e.outlier_chi2, "chi-square gate (2 dof) on reprojection residuals")},
      {"estimate_extrinsic", num(&e.estimate_extrinsic, "online camera-IMU extrinsic calibration")},
      {"estimate_time_offset", num(&e.estimate_time_offset, "online camera-IMU time offset")},
      {"offset_state_threshold_s", num(&e.offset_state_threshold_s, "|time offset| above which states move to image time + offset")},
      {"time_offset_random_walk", num(&e.time_offset_random_walk, "time offset random walk, s/sqrt(s) (0: constant)")},
      {"time_offset_prior_sigma", num(&e.time_offset_prior_sigma, "time offset prior std at initialization, s (0: none)")},
      {"time_offset_min_features", num(&e.time_offset_min_features, "time offset held constant in solves with fewer tracks (0: always estimated)")},
      {"gyro_feature_velocity", num(&e.gyro_feature_velocity, "feature image velocity (time-offset correction) from the gyro rate at the frame time, not the backward difference")},
      {"static_window_s", num(&e.static_window_s, "IMU span tested for a static start")},
      {"static_max_accel_std", num(&e.static_max_accel_std, "m/s^2, static start threshold")},
      {"static_max_gyro_std", num(&e.static_max_gyro_std, "rad/s, static start threshold")},
      {"static_gyro_bias_from_window", num(&e.static_gyro_bias_from_window, "static start: gyro bias prior sigma = standard error of the mean gyro over the window")},
      {"static_gyro_bias_sigma_min", num(&e.static_gyro_bias_sigma_min, "... at least this, rad/s")},
      {"static_init_accel_bias", num(&e.static_init_accel_bias, "static start: accelerometer bias along gravity from the rest reading's magnitude minus gravity (false: zero)")},
      {"static_init_accel_bias_sigma", num(&e.static_init_prior.accel_bias, "static start: accelerometer bias prior sigma, m/s^2")},
      {"static_init_tilt_sigma", num(&e.static_init_prior.tilt, "static start: roll/pitch prior sigma, rad")},
      {"dynamic_init_accel_bias_sigma", num(&e.dynamic_init_prior.accel_bias, "moving start: accelerometer bias prior sigma, m/s^2")},
      {"init_min_parallax_px", num(&e.init_min_parallax_px, "dynamic initialization parallax, px at 460 px")},
      {"init_min_tracks", num(&e.init_min_tracks, "dynamic initialization correspondences")},
      {"init_max_scale_rel_std", num(&e.init_max_scale_rel_std, "dynamic initialization waits while the alignment's scale has a larger relative std (0: any)")},
      {"init_window_size", num(&e.init_window_size, "dynamic initialization over this many frames + 1, then marginalized down to window_size")},
      {"init_bearing_alignment", num(&e.init_bearing_alignment, "dynamic initialization: linear alignment on the features' bearings (OpenVINS) instead of the SfM positions (VINS-Mono)")},
      {"init_refine_iterations", num(&e.init_refine_iterations, "dynamic initialization: LM iterations of the window's visual-inertial BA after the linear alignment (0: off)")},
      {"post_init_prior_weight", num(&e.post_init_prior_weight, "after a dynamic initialization: information weight of the positions and velocities in each new marginalization prior")},
      {"post_init_relax_s", num(&e.post_init_relax_s, "... during this many seconds (0: off)")},
      {"max_accel_bias", num(&e.max_accel_bias, "failure: accelerometer bias above, m/s^2")},
      {"max_gyro_bias", num(&e.max_gyro_bias, "failure: gyroscope bias above, rad/s")},
      {"max_position_jump_m", num(&e.max_position_jump_m, "failure: jump between frames, m")},
      {"max_rotation_jump_deg", num(&e.max_rotation_jump_deg, "failure: rotation jump between frames, deg")},
      {"max_speed", num(&e.max_speed, "failure: speed above, m/s")},
      {"max_accel_bias_change", num(&e.max_accel_bias_change, "failure: accelerometer bias estimate moved more than this within accel_bias_change_window_s, m/s^2 (0: off)")},
      {"accel_bias_change_window_s", num(&e.accel_bias_change_window_s, "failure: the window of max_accel_bias_change, s")},
      {"accel_bias_jump_test", num(&e.accel_bias_jump_test, "accelerometer bias jumps: when many observations fail the outlier test, solve again with the window's intervals free to change the bias, and keep that if it explains the failures")},
      {"accel_bias_jump_min_outliers", num(&e.accel_bias_jump_min_outliers, "accelerometer bias jumps: tried when at least this many observations fail")},
      {"accel_bias_jump_max_remaining", num(&e.accel_bias_jump_max_remaining, "accelerometer bias jumps: kept when at most this share of the failing observations still fail")},
      {"accel_bias_jump_sigma", num(&e.accel_bias_jump_sigma, "accelerometer bias jumps: the extra bias change allowed in that interval (std), m/s^2")},
      {"max_imu_only_s", num(&e.max_imu_only_s, "visual outage longer than this resets, s")},
  };
  s["pipeline"] = {
      {"realtime", num(&p.realtime, "false: deterministic replay; true: two threads, bounded queue")},
      {"queue_size", num(&p.queue_size, "real-time queue length (full: drop the oldest frame, keep its IMU)")},
      {"replay_overlap", num(&p.replay_overlap, "replay: track frame k+1 on a second thread while frame k is estimated (deterministic)")},
      {"realtime_speed", num(&p.realtime_speed, "real-time playback speed (0: as fast as possible)")},
      {"max_frames", num(&p.max_frames, "stop after this many frames (0: all)")},
  };
  return s;
}

OdometryConfig parseNode(const YAML::Node& root, const std::string& name) {
  OdometryConfig c;
  if (!root || root.IsNull()) return c;
  if (!root.IsMap()) throw InputError(where(name, 0, "expected a map with sections frontend, estimator, pipeline"));
  auto sch = schema(c);
  for (const auto& kv : root) {
    const std::string sec = kv.first.as<std::string>();
    auto it = sch.find(sec);
    if (it == sch.end())
      throw InputError(name + ":" + lineOf(kv.first) + ": " + sec + ": unknown section (expected frontend, estimator, pipeline)");
    if (kv.second.IsNull()) continue;
    if (!kv.second.IsMap()) throw InputError(name + ":" + lineOf(kv.second) + ": " + sec + ": expected a map");
    for (const auto& f : kv.second) {
      const std::string key = f.first.as<std::string>();
      const std::string field = sec + "." + key;
      auto fit = std::find_if(it->second.begin(), it->second.end(), [&](const auto& p) { return p.first == key; });
      if (fit == it->second.end()) throw InputError(name + ":" + lineOf(f.first) + ": " + field + ": unknown field");
      fit->second.parse(f.second, name + ":" + lineOf(f.second) + ": " + field);
    }
  }
  if (c.estimator.window_size < 2) throw InputError(name + ": estimator.window_size: must be at least 2");
  if (c.pipeline.queue_size < 1) throw InputError(name + ": pipeline.queue_size: must be at least 1");
  if (c.estimator.pixel_sigma <= 0) throw InputError(name + ": estimator.pixel_sigma: must be positive");
  if (!(c.estimator.robust_scale_adaptive_min >= 0 && c.estimator.robust_scale_adaptive_min <= 1))
    throw InputError(name + ": estimator.robust_scale_adaptive_min: must be in [0, 1]");
  if (!(c.frontend.starvation_floor_scale >= 0 && c.frontend.starvation_floor_scale <= 1))
    throw InputError(name + ": frontend.starvation_floor_scale: must be in [0, 1]");
  return c;
}

}  // namespace

OdometryConfig parseOdometryConfig(const std::string& text, const std::string& name) {
  YAML::Node root;
  try {
    root = YAML::Load(text);
  } catch (const YAML::Exception& e) {
    throw InputError(name + ":" + std::to_string(e.mark.line + 1) + ": YAML syntax error: " + e.msg);
  }
  return parseNode(root, name);
}

OdometryConfig loadOdometryConfig(const std::string& path) {
  YAML::Node root;
  try {
    root = YAML::LoadFile(path);
  } catch (const YAML::BadFile&) {
    throw InputError(path + ": cannot read the configuration file");
  } catch (const YAML::Exception& e) {
    throw InputError(path + ":" + std::to_string(e.mark.line + 1) + ": YAML syntax error: " + e.msg);
  }
  return parseNode(root, path);
}

std::string toYaml(const OdometryConfig& config) {
  OdometryConfig c = config;
  auto sch = schema(c);
  std::ostringstream os;
  os << "# tptio configuration (resolved). Every field is optional; defaults shown.\n";
  for (const char* sec : {"frontend", "estimator", "pipeline"}) {
    os << sec << ":\n";
    for (const auto& [key, f] : sch[sec]) os << "  " << key << ": " << f.value() << "  # " << f.doc << "\n";
  }
  return os.str();
}

backend::ImuNoise toImuNoise(const ImuCalibration& imu) {
  backend::ImuNoise n;
  n.accel_noise_density = imu.accelerometer_noise_density;
  n.gyro_noise_density = imu.gyroscope_noise_density;
  n.accel_random_walk = imu.accelerometer_random_walk;
  n.gyro_random_walk = imu.gyroscope_random_walk;
  return n;
}

}  // namespace tptio::odometry
