#pragma once
// Tightly coupled thermal-inertial sliding-window estimator (paper Section III-D): keyframes
// with reprojection factors of the tracked features (inverse depth in the anchor frame), IMU
// preintegration factors and a marginalization prior, solved with Ceres (VINS-Mono style).
//
// Frames: world w is gravity-aligned (z up, gravity (0, 0, -g)), its origin and yaw are the
// IMU pose at initialization. The state of a frame is T_w_b of the IMU (body) frame b.
// Camera: T_c_i (Kalibr T_cam_imu) maps IMU coordinates into the camera frame.
//
// Usage: feed IMU samples in time order with addImu(), and each frame's features (image time
// in the IMU clock) with addFrame() once the IMU has reached the frame time (missing IMU is
// held constant). Single-threaded; one instance per sequence.
#include <ceres/ceres.h>

#include <array>
#include <cstdint>
#include <deque>
#include <map>
#include <memory>
#include <string>
#include <vector>

#include "tptio/backend/factors.h"
#include "tptio/backend/feature_table.h"
#include "tptio/backend/imu_noise.h"
#include "tptio/backend/initialization.h"
#include "tptio/backend/preintegration.h"
#include "tptio/camera/camera.h"
#include "tptio/core/types.h"

namespace tptio::backend {

struct EstimatorConfig {
  // --- window and keyframes
  int window_size = 10;                ///< keyframes in the window (N); N+1 frames are held
  // Parallax thresholds are in pixels at a 460 px focal length (VINS-Mono's convention), i.e.
  // angles: threshold / 460 rad, independent of the camera's resolution.
  double keyframe_parallax_px = 10.0;  ///< mean parallax making the second-newest a keyframe
  int keyframe_min_tracks = 20;        ///< fewer continued tracks than this: keyframe ...
  /// ... and fewer than this fraction of the previous frame's features. Alone, the absolute count
  /// makes every frame a keyframe in a scene with fewer features than it (a nearly isothermal
  /// hall: ~20-40), so the window shrinks to 10 frames (0.33 s), too short for the IMU to hold
  /// the velocity; the ratio keeps the rule's intent (tracking collapsed: keep the newest).
  double keyframe_min_track_ratio = 0.5;
  /// Keyframe also when fewer than this fraction of the second-newest frame's tracks were seen in
  /// the last keyframe: the view has changed even if the tracks common to both show little
  /// parallax. Those survivors are the tracks with the least image motion: fixed-pattern-noise
  /// corners that stay on the sensor, points near the focus of expansion. In a nearly isothermal
  /// hall, walking straight, real tracks live ~8 frames while the pinned ones live for seconds, so
  /// the parallax rule alone made one keyframe per 1.5-2 s and the window held pinned tracks only.
  /// 0: off (the default until a ratio is found that does not cost fast_rotation and the corridor
  /// runs: 0.5 took them from 0.87 to 2.6 % and 0.51 to 0.84 % of the path, 20 s, 640x512).
  double keyframe_min_covisible_ratio = 0.0;
  /// After initialization, a second-newest frame that is no keyframe is marginalized also while
  /// the window is still filling (else the static initialization fills the window with frames
  /// of the standing camera, which stay there for seconds and whose tracks hold no parallax).
  /// Off by default: low_contrast_hall 5.9 -> 3.0 % of the path with it, but mine_tunnel 1.0 -> 1.7 %
  /// (20 s, 640x512, with the other defaults of this commit).
  bool drop_non_keyframes_while_filling = false;
  // --- measurements
  ImuNoise imu_noise;                  ///< continuous-time (Kalibr) IMU noise
  double gravity = 9.81;               ///< m/s^2
  double pixel_sigma = 1.5;            ///< reprojection noise, px (std)
  /// Reprojection noise that grows with the features' image speed (s): per observation pair,
  /// sigma^2 = pixel_sigma^2 + motion_sigma_s^2 (|v_i|^2 + |v_j|^2), v in px/s. A microbolometer
  /// smears a moving scene over its time constant, so fast-moving features are located less
  /// precisely (and their time-offset correction is less exact). 0: constant noise.
  /// Measured (session 11: tracks of `tptio track` reprojected with the true poses and depths): during
  /// fast_rotation's 4 rad/s pans the tracks are best explained by a 5 ms delay (half the 10 ms
  /// time constant), and even then the median error is 2 px, p90 4-13 px: the smear moves a
  /// track's point along it as the speed changes. Default 3 ms, with the time-offset prior
  /// below (which holds td when the fast observations, its main information, are down-weighted):
  /// the 36-run suite median 0.27 -> 0.27 %, geometric mean 0.395 -> 0.365 %, worst 8.1 -> 4.5 %;
  /// fast_rotation's accelerometer-bias excursion at the first pan 0.24-0.25 -> 0.13-0.18 m/s^2.
  double motion_sigma_s = 0.003;
  std::string robust_loss = "cauchy";  ///< "cauchy", "huber" or "none"
  double robust_scale = 1.0;           ///< loss scale in standard deviations
  /// The tracks' noise differs by orders of magnitude between scenes (a sharp, textured view:
  /// 0.1 px; a low-contrast hall: ~1 px), pixel_sigma is one number for all. With this > 0 the
  /// loss scale follows the window's residuals: robust_scale x clamp(m / 1.1774, this, 1), m the
  /// running median of the whitened reprojection residual norms after each solve (1.1774: their
  /// median when pixel_sigma is right). A tighter loss then holds back the tracks that slide off
  /// their point (corners on depth edges) where the others are precise, and stays as loose as
  /// before where all are noisy. 0: off (the scale is robust_scale).
  /// The full-length suite (36 runs, 20-120 s), off -> 0.5: median 0.375 -> 0.290 % of the path,
  /// geometric mean 0.384 -> 0.331 %; lab_loop 0.33-0.55 -> 0.23-0.30 %, demo_moving_start
  /// 0.39-0.44 -> 0.35-0.38 %, corridor_smoke_heavy seeds 1-2 0.24 / 0.36 -> 0.52 / 0.46 %. The
  /// 20 s suite (72 runs) is unchanged (median 0.240 -> 0.245 %). Clean lab_loop render (no noise,
  /// no lag, 40 s): 0.47 -> 0.13 %. A redescending loss needs redundancy: with few residuals a
  /// drift the IMU carries pushes them all past the scale and the vision lets go (the hall, ~60
  /// features: 0.79 -> 12-29 % of the path), hence the minimum count below.
  double robust_scale_adaptive_min = 0.5;
  /// ... tighter only while the window holds this many reprojection residuals (the hall: 30-330).
  int robust_scale_adaptive_min_observations = 400;
  int max_features = 200;              ///< at most this many tracks in the optimization
  int min_track_observations = 2;      ///< a track enters the solve with this many frames
  double min_depth = 0.1;              ///< m, features nearer are rejected
  double max_depth = 200.0;            ///< m, features farther are rejected
  double min_triangulation_angle_deg = 0.5;  ///< parallax needed to triangulate a track
  /// A track without that parallax whose window cameras turned by more than this (deg) enters
  /// the solve anyway, at an assumed depth (as VINS-Mono's INIT_DEPTH for every track, ROVIO's
  /// depth distribution for new features). Under a pure rotation no track triangulates: the
  /// solve then has no visual term at all and the velocity drifts on the IMU alone (fast_rotation
  /// seed 5, first pans: 0.2 m/s, carried into the walk as a 25 % speed error). With the tracks
  /// in, the estimate stays at 0.02-0.08 m/s against a true 0.00-0.05 m/s. The rotation
  /// condition keeps out the tracks that lack parallax because the camera moves straight toward
  /// them (1 deg instead of 3: the corridors and lab_loop worse, 72-run median 0.265 -> 0.310 %)
  /// and the fixed-pattern corners that a straight walk does not expose as pinned (every track,
  /// 0.001 deg: the hall 0.68-3.90 -> 3.4-30 %); those pinned under rotation are rejected before.
  /// 72-run suite (`tptio run`, 12 scenarios x seeds 1-6, 20 s), off -> 3 deg: median 0.265 ->
  /// 0.265 % of the path, geometric mean 0.361 -> 0.319 %, runs above 1 % 10 -> 5; fast_rotation
  /// 0.94-4.62 -> 0.46-0.71 %; the hall, corridors, mine and lab loops unchanged (+-0.01),
  /// fpn_heavy 0.19-0.26 -> 0.18-0.31 %. 2 and 5 deg: fast_rotation 0.49-0.75 and 0.53-0.71 %.
  /// 0: off.
  double low_parallax_min_rotation_deg = 3.0;
  /// Their inverse depth starts at the median of the window's triangulated tracks (at least 5),
  /// else 1 / low_parallax_depth_m, with a prior of std low_parallax_depth_sigma x that start.
  /// The prior only regularizes (an inverse depth the data hardly constrains): tighter ones cost
  /// (fast_rotation seeds 1-6, geometric mean 0.5 / 1 / 3 / 10 / 100 / none: 9.9 / 1.97 / 1.26 /
  /// 0.67 / 0.61 / 0.65 %). 0: no prior.
  double low_parallax_depth_m = 5.0;
  double low_parallax_depth_sigma = 100.0;
  /// Sensor-pinned tracks (fixed-pattern-noise corners: they "track" with zero flow): a track
  /// whose observations all stay within pinned_max_motion_px of its anchor's position while the
  /// window's rotation alone would have moved a point at infinity more than
  /// pinned_min_rotation_px is an outlier. No static point does that (a translation that
  /// cancels the rotational flow at every observation of the window is a coincidence). The
  /// frontend's reject_pinned tests the same against the gyro since the track's birth; here the
  /// window's rotation is the estimate's, and the test runs on every solve. 0: off.
  double pinned_max_motion_px = 0.5;
  double pinned_min_rotation_px = 2.0;
  // --- solver
  int max_iterations = 8;
  /// Ceres: stop when the cost changes relatively less. 1e-3, not Ceres' 1e-6: the window is
  /// re-solved every frame from the previous solution, so most solves start near the optimum;
  /// on demo / demo_moving_start / drone / fast_rotation the CPU time halves (8.2-12.5 -> 3.0-4.4
  /// iterations per frame) and the ATE changes by -3..+5 % (`tptio bench backend`).
  double function_tolerance = 1e-3;
  double parameter_tolerance = 1e-8;  ///< Ceres: stop when the step is relatively smaller
  double max_solver_time_s = 0.0;  ///< wall-clock limit per solve; 0: none (deterministic replay)
  int num_threads = 1;
  /// Schur elimination order: true, the inverse depths only (Ceres then uses its 2-row
  /// specialized eliminator); false, Ceres' own choice (a maximal independent set, which also
  /// takes speed-bias blocks and falls back to the fully dynamic eliminator).
  bool eliminate_depths_only = true;
  // --- outliers: chi-square gate on the whitened 2-dof reprojection residual
  double outlier_chi2 = 5.991;         ///< 95% of chi2(2)
  bool resolve_after_outliers = true;  ///< re-solve once when outliers were removed
  int min_outliers_to_resolve = 3;
  // --- online calibration (off: the extrinsic and time offset are held constant)
  bool estimate_extrinsic = false;
  bool estimate_time_offset = false;
  /// With estimate_time_offset, once |offset estimate| exceeds this (s): each new frame's state
  /// is placed at its image time + the estimate (VINS-Fusion) and the factors correct only the
  /// remainder. Below it the states stay at the image times and the whole offset is corrected to
  /// first order (x - td v), which is biased for offsets of tens of ms (demo + 20 ms clock offset:
  /// ATE 3.2x nominal) but measured better for the few ms of a bolometer's lag (demo, moving
  /// start, drone: ATE 8-26 % lower than with the states moved). 0: always move the states.
  double offset_state_threshold_s = 0.010;
  /// Image velocity of each observation (the x - td v correction): the gyro's rotational flow at
  /// the state time plus the translational flow from the tracks (FeatureTable::addFrame with a
  /// FrameMotion). false: the backward difference of the tracked positions (VINS-Fusion), the
  /// velocity of half a frame earlier.
  bool gyro_feature_velocity = true;
  /// Random walk of the time offset, s/sqrt(s): each marginalization of the oldest keyframe
  /// lets the prior's td variance grow by this^2 times the time it covers, so the estimate
  /// follows the data instead of freezing at its first value (fast_rotation 20 s, `tptio bench
  /// backend`: td locked at -28 ms from the first motion, ATE 0.51 m; with 2 ms/sqrt(s) and the
  /// gyro velocity: td ends at -2.4 ms, ATE 0.093 m). 0: a constant offset.
  double time_offset_random_walk = 0.002;
  /// Prior std of the time offset at initialization (s), around its value then (the
  /// calibration's at the first initialization, the last estimate after a reset), as a filter's
  /// initial covariance; the random walk above lets it fade. Without it the first solve
  /// with motion sets td freely, from however few tracks it holds: fast_rotation rendered without
  /// noise, FPN or lag (`tptio simulate --clean --no-lag`, true td 0, seed 2) got td = -20 ms at
  /// the first pan from one track, the window kept it for seconds and the tilt error went into
  /// the accelerometer bias: ATE 2.43 % of the path; with a 3 / 5 / 10 ms prior 0.51 / 0.44 /
  /// 0.43 %; td fixed at the truth 0.37 %. With the simulated 10 ms lag (`--clean`): none 5.5 %,
  /// 3 / 5 / 10 ms 7.3 / 1.44 / 1.03 %. Default 10 ms since session 11 (with motion_sigma_s,
  /// see there; alone it leaves the first-pan excursion as it is). Session 10 had it off, because the 36-run suite (`tptio run`,
  /// 12 scenarios x seeds 1-3, 20 s) does not confirm it: none / 3 / 5 / 7.5 / 10 ms give median
  /// 0.29 / 0.31 / 0.29 / 0.335 / 0.325 %, geometric mean 0.401 / 0.420 / 0.385 / 0.395 / 0.397 %,
  /// worst 4.7 / 5.0 / 4.05 / 5.0 / 5.2 % (the hall, whose runs swing by 2x between them);
  /// fast_rotation seeds 1-3 go from 2.62 / 1.95 / 1.57 % to 1.01 / 2.13 / 1.53 % at 10 ms. And a
  /// prior tighter than the calibration's error costs: a 20 ms clock offset (`--inject
  /// offset_ms=20`, demo 10 s 320x256) gives ATE 0.016 m without, 0.110 / 0.020 / 0.018 m with
  /// 5 / 7.5 / 10 ms. 0: none.
  double time_offset_prior_sigma = 0.01;
  /// The time offset is held at its value in solves with fewer tracks than this: a single track
  /// cannot tell its own error from an offset, and the offset is global. fast_rotation rendered
  /// without noise, FPN or lag (true td 0): at the first pan one track set td to -20 ms and the
  /// ATE was 2.43 % of the path; with 2, 0.56 % (td fixed at the truth: 0.37 %). The noisy
  /// suite (36 runs, `tptio run`, 12 scenarios x seeds 1-3, 20 s), 0 -> 2: median 0.29 -> 0.29 %,
  /// geometric mean 0.401 -> 0.406 %; without the hall (33 runs) geometric mean 0.333 -> 0.333 %,
  /// worst 2.62 -> 1.95 % (fast_rotation seed 1, the same single-track jump: td -27 ms); the
  /// hall, where vision adds little and every change swings it, 3.61 / 1.72 / 4.74 -> 2.64 /
  /// 3.56 / 4.93 %. 3, 5, 10 hold it during the pans, where the lag must be estimated from
  /// small solves (fast_rotation seed 2: 9.1, 9.1, 6.6 %). 0: always estimated.
  int time_offset_min_features = 2;
  // --- re-integration of a preintegration when its bias moved further than this
  double reintegrate_accel_bias = 0.05;  ///< m/s^2
  double reintegrate_gyro_bias = 0.005;  ///< rad/s
  // --- initialization
  double static_window_s = 1.0;      ///< IMU span tested for stationarity
  double static_max_accel_std = 0.1; ///< m/s^2 per axis
  double static_max_gyro_std = 0.02; ///< rad/s per axis
  double static_max_flow_px = 2.0;   ///< mean feature motion over the window while static (px @460)
  /// Static initialization sets the accelerometer bias along gravity from the rest reading
  /// (staticAccelBias: its magnitude minus `gravity`); false: zero. Without it a start with
  /// little vision (mine_tunnel: 9-13 corners, the lamps) never finds it again: the vertical
  /// velocity drifts at the bias (seed 4: 0.04 m/s^2, 5.8 m down in 18 s). 72-run suite (`tptio
  /// run`, 12 scenarios x seeds 1-6, 20 s), false -> true: median 0.285 -> 0.265 % of the path,
  /// geometric mean 0.379 -> 0.361 %, worst 11.55 -> 4.62 % (mine_tunnel seed 4 11.55 -> 0.62 %),
  /// 13 -> 10 runs above 1 %.
  bool static_init_accel_bias = true;
  double init_min_parallax_px = 20.0;  ///< SfM base pair parallax, rotation compensated (px @460)
  int init_min_tracks = 25;            ///< SfM base pair correspondences
  /// Dynamic initialization: Levenberg-Marquardt iterations (per pass, up to 3 passes with outlier
  /// removal) of the visual-inertial bundle adjustment of the whole window that refines the linear
  /// alignment, with only a bias prior (dynamic_init_prior's bias sigmas) and a gauge on the first
  /// state. The linear alignment takes the visual-only SfM trajectory as exact; when its scale
  /// rests on small accelerations (walking at constant speed: a 1-2 cm head bob against SfM
  /// positions good to ~7 mm) it is off by up to 2x (lab_loop_moving_start: 0.52x the truth), and
  /// the sliding window never recovers: a coherent rescale of poses and inverse depths is a curved
  /// valley the per-frame solve crawls along, and the marginalization prior holds it. 0: off.
  /// Over an 11-frame window of a steady walk the refined scale scatters by about +-10 % (an
  /// attempt forced at every frame of lab_loop_moving_start: 0.87-1.23x, mean 0.98x; the linear
  /// alignment's 0.07-0.46x); init_window_size makes it ~1 %. Measured with the defaults below.
  int init_refine_iterations = 50;
  /// Frames - 1 of the window of a dynamic initialization (SfM, alignment, refinement); once it
  /// succeeds the oldest frames are marginalized down to window_size, so the prior keeps what they
  /// say about the scale. Below window_size: window_size. The 11-frame window of a steady walk
  /// samples the head bob (the scale's only acceleration) too sparsely. Measured (`tptio run`,
  /// 20 s, 640x512, one binary, speed at initialization / true and ATE % of the path, seeds 1 / 2),
  /// old defaults (10, SfM-position alignment, no refinement) -> refinement alone -> these
  /// defaults: lab_loop_moving_start 0.43 / 0.30 -> 1.03 / 1.00 -> 1.00 / 1.00x, ATE 5.13 / 5.76 ->
  /// 1.44 / 0.45 -> 0.21 / 0.56 %; demo_moving_start 0.89 / 0.93 -> 0.99 / 1.02 -> 1.00 / 1.01x,
  /// ATE 0.47 / 0.50 -> 0.47 / 0.50 -> 0.50 / 0.51 %; static starts unchanged (lab_loop,
  /// fast_rotation byte-for-byte). Cost: the initializing frame's backend takes ~1 s instead of
  /// ~0.25 s (loaded machine; the refinement's LM over 31 frames), once. With the SfM-position
  /// alignment as the refinement's start, 30 frames: 0.37 / 0.19 %, 2-2.5 s, and on the synthetic
  /// steady walk at 1 px noise the LM stopped at 0.33x (DynamicInit.SteadyWalkStartsNearTheTrueSpeed).
  /// Denser samples of the bob in an 11-frame window instead (frames 0.1 / 0.15 s apart before
  /// initialization): too little parallax for the SfM when walking forward (never initialized) /
  /// initialized only at 7.7 s (ATE 1.46 / 1.32 %); that option was removed.
  int init_window_size = 30;
  /// Dynamic initialization: the linear alignment on the features' bearings (alignWithBearings,
  /// the start of the refinement) instead of on the SfM positions (alignVisualInertial). Its
  /// algebraic error shrinks a noisy window's speed too (0.3 px: 0.88x), but it starts the
  /// refinement where LM reaches the truth (see init_window_size).
  bool init_bearing_alignment = true;
  /// Dynamic initialization waits (tries the next window) while the linear alignment's scale has a
  /// larger relative standard deviation than this (AlignmentResult::scale_rel_std). 0: any.
  double init_max_scale_rel_std = 0.0;
  // --- prior on the first state at initialization (see StatePriorFactor)
  StatePriorSigmas static_init_prior{1e-3, 0.005, 1e-3, 0.01, 0.1, 0.005};
  StatePriorSigmas dynamic_init_prior{1e-3, 0.05, 1e-3, 0.3, 0.1, 0.01};
  /// Static initialization: the gyro bias prior's sigma is the standard error of the mean gyro
  /// reading over the static window (sample std / sqrt(samples): ~1e-4 rad/s for a tactical IMU
  /// over 1 s), at least static_gyro_bias_sigma_min (for what the std misses: a slow steady turn)
  /// and at most static_init_prior.gyro_bias. The fixed 5e-3 rad/s let wrong visual rotations
  /// (tracks pinned on the fixed-pattern noise, which say "no rotation") pull the bias by 2-5e-3
  /// rad/s; the tilt then drifts and with it the velocity (low_contrast_hall). false: the fixed sigma.
  /// The floor is twice the simulator IMU's per-axis standard error (1e-4 rad/s over 1 s); at 3e-4
  /// the hall's weak visual rotations still pulled the bias up to 8x past its error at the start
  /// (docs/results_log.md, session 26).
  bool static_gyro_bias_from_window = true;
  double static_gyro_bias_sigma_min = 2e-4;  ///< rad/s
  /// After a dynamic initialization, each marginalization prior formed during the next
  /// post_init_relax_s seconds has the information of its positions and velocities multiplied by
  /// post_init_prior_weight (their std inflated, correlations kept; rotations and biases as they
  /// are). The alignment's scale from a moving start is biased low (noisy visual displacements
  /// shrink a least-squares scale: 0.46x the truth on lab_loop_moving_start) and the full prior
  /// holds the window's speed near it for many seconds (0.73 -> 0.86x over 17 s). Off: measured
  /// (`tptio bench backend`, 20 s) weight 0.3 for 10 s gives lab_loop_moving_start 4.4 -> 1.3 %
  /// but demo_moving_start 0.46 -> 1.09 % (there the alignment's scale was 0.03 and the window
  /// recovered it under the full prior).
  double post_init_prior_weight = 1.0;
  double post_init_relax_s = 0.0;
  // --- failure detection (a failure resets and re-initializes)
  double max_accel_bias = 1.5;       ///< m/s^2
  double max_gyro_bias = 0.5;        ///< rad/s
  double max_position_jump_m = 2.0;  ///< between consecutive frames after a solve
  double max_rotation_jump_deg = 45.0;
  double max_speed = 30.0;           ///< m/s
  double max_imu_only_s = 5.0;       ///< visual outage longer than this: the estimate is marked lost
  /// The accelerometer bias estimate moved by more than this (m/s^2) within
  /// accel_bias_change_window_s: a slow divergence that the absolute limits above miss. The
  /// true bias drifts by its random walk (the simulator's IMU, 4e-5 m/s^3/sqrt(Hz): 4e-5 m/s^2 in a second); an estimate
  /// that vision drags off (bad depths on a start in forward motion, a solve along a wrong scale)
  /// moves faster than a healthy one. Measured (`tptio run`, the 72-run suite, 20 s): the fastest
  /// healthy change in 1 s is 0.134 m/s^2 (demo_moving_start, converging after its dynamic
  /// initialization), and none of the 72 runs resets at 0.25; ThermalPoint's sliding tracks in
  /// corridor_smoke_light seed 1 dragged it 0.27 in 1 s (ATE 24.9 % of the path; with 0.25 a
  /// reset at 2.5 s, then 1.14 %). Off by default: the synthetic fast rotations of the
  /// time-offset tests (test_time_offset.cpp) move a healthy estimate by 0.25 in 1 s too, and by
  /// 0.37 in the first frames after a dynamic re-initialization, so no threshold separates them.
  /// 0: off.
  double max_accel_bias_change = 0.0;
  double accel_bias_change_window_s = 1.0;
  /// Accelerometer bias jumps (a shock, a temperature step): the random walk lets the bias move
  /// ~1e-3 m/s^2 between keyframes, so after a jump the IMU factors still fit (they move the
  /// poses) and the vision is what fails: the outlier test rejects more and more observations
  /// and the velocity runs away (a synthetic 1.2 m/s^2 jump: 0.041 -> 6.2 m RMS). With this test,
  /// when at least accel_bias_jump_min_outliers observations fail the outlier test after a
  /// solve, the same solve is run again with each of the window's intervals free to change the
  /// bias by accel_bias_jump_sigma (m/s^2; an extra variance in its IMU factor, kept in the prior
  /// when the interval is marginalized). It is kept if at most accel_bias_jump_max_remaining of
  /// the failing observations still fail; else the first solve stands. On the 72 suite runs it
  /// was tried on ~2.5 % of the frames (the hall's 21 %) and never kept (freeing the bias cleared
  /// under 30 % of the failures in 1063 of 1065 tries, 30-50 % in the other two): the same ATE in
  /// every run. On the synthetic jump: 10 -> 0 failing, 0.046 m RMS. Tracks that slide off their
  /// points in a walk (a vision fault; test AccelBiasMovingFasterThanABiasCanIsAFailure) drag a
  /// freed bias and clear half of theirs (16 -> 8), hence a quarter. Not caught yet: a jump in
  /// the simulator's pipeline (`tptio bench faults`, accel_bias_jump=), whose short tracks take
  /// it up as scale or are put behind the camera before any residual fails (counting those
  /// tracks made healthy fast rotations "jump": ATE up to 246-362 %; docs/results_log.md).
  /// Off by default since session 26: a frontend whose tracks break at a NUC (the 8-bit OpenCV
  /// LK baseline) fails enough observations that a freed bias "explains" them; the kept jump sends
  /// the bias past max_accel_bias and the estimator resets (LK on nuc_storm: 6 of 6 runs reset,
  /// 0.34-0.74 % -> 1.0-452 %). Our frontends never had one kept. true: on (for IMUs that may take
  /// shocks). The freed bias overshoots: on the synthetic 1.2 m/s^2 jump it peaks at 1.49 with
  /// the loss at a fixed scale and at 1.59 with the adaptive one (robust_scale_adaptive_min),
  /// which is past max_accel_bias and resets; with a large jump expected, raise max_accel_bias.
  bool accel_bias_jump_test = false;
  int accel_bias_jump_min_outliers = 10;
  double accel_bias_jump_max_remaining = 0.25;
  double accel_bias_jump_sigma = 0.5;
};

enum class EstimatorStatus { Initializing, Tracking };

/// What addFrame() returns.
struct FrameResult {
  bool valid = false;       ///< state is meaningful (initialized)
  NavState state;           ///< IMU frame in the world at the frame time
  bool keyframe = false;    ///< the previous frame was kept as keyframe
  bool imu_only = false;    ///< no visual update at this frame (frozen / no features)
  bool reset = false;       ///< a failure was detected at this frame and the estimator reset
  bool initialized_now = false;
  int features_used = 0;
  int outliers_removed = 0;
  double solve_ms = 0.0;
  double marginalization_ms = 0.0;
  int solver_iterations = 0;  ///< summed over the solves of this frame
  int solves = 0;
  bool accel_bias_jump = false;  ///< a bias jump was found and kept (EstimatorConfig::accel_bias_jump_test)
};

class Estimator {
 public:
  Estimator(const EstimatorConfig& config, const CameraModel& camera, const SE3& T_c_i);

  void addImu(const ImuSample& s);
  /// With estimate_time_offset and a large offset (see offset_state_threshold_s), the frame's
  /// state is placed at frame.t + timeOffset() (the estimate at arrival; FrameResult::state.t
  /// says where), as VINS-Fusion does, so the reprojection factors only correct the remainder.
  FrameResult addFrame(const FrameFeatures& frame);

  EstimatorStatus status() const { return initialized_ ? EstimatorStatus::Tracking : EstimatorStatus::Initializing; }
  int resetCount() const { return reset_count_; }
  int initCount() const { return init_count_; }
  /// Latest gyro bias estimate (rad/s), zero before initialization; the frontend's gyro prior.
  Vec3 gyroBias() const;
  /// Latest state (valid when status() == Tracking).
  NavState latestState() const;
  const EstimatorConfig& config() const { return cfg_; }
  /// Current extrinsic T_i_c and time offset estimate (s): the scene seen in an image stamped t
  /// is at IMU time t + timeOffset() (a lagging camera has a negative offset).
  SE3 extrinsic() const;
  double timeOffset() const { return td_[0]; }

 private:
  struct Frame {
    Timestamp t = 0;
    Vec3 P = Vec3::Zero(), V = Vec3::Zero(), Ba = Vec3::Zero(), Bg = Vec3::Zero();
    Quat Q = Quat::Identity();
    std::unique_ptr<Preintegration> pre;  ///< from the previous frame to this one
    bool visual = false;
    double td = 0.0;  ///< t - image stamp (s): the time-offset estimate when the frame was placed
  };
  enum class Margin { Old, SecondNew };

  void consumeImu(Timestamp t);
  void insertFrame(const FrameFeatures& frame, double td);
  FrameResult processFrame(const FrameFeatures& frame, double td);
  bool tryInitialize(std::string* why);
  bool tryStaticInit(std::string* why);
  bool tryDynamicInit(std::string* why);
  /// Visual-inertial BA of the aligned window (see init_refine_iterations); false (state
  /// untouched by the caller's restore) when it fails or ends implausible.
  bool refineDynamicInit(std::string* why);
  /// Triangulates the tracks with the parallax; gives those without it, seen while the camera
  /// turned (low_parallax_min_rotation_deg), an assumed inverse depth.
  void triangulateTracks();
  /// A new prior on the track's assumed inverse depth (low_parallax_depth_sigma; the caller owns
  /// it), or null when its depth was triangulated or the prior is off.
  ScalarPriorFactor* newAssumedDepthPrior(const FeatureTrack& tr) const;
  /// Marks sensor-pinned tracks as outliers (see pinned_max_motion_px); returns how many.
  int rejectPinnedTracks();
  void optimize(FrameResult* r);
  /// Removes the observations that fail the chi-square test (a track with half of them or more:
  /// the whole track); returns how many failed. dry_run: counts only.
  int removeOutliers(bool dry_run = false);
  /// Updates residual_scale_ from the whitened residual norms of the last outlier test.
  void updateResidualScale(std::vector<double>* norms);
  /// Std of the normalized reprojection residual of an observation pair (see motion_sigma_s).
  double observationSigma(const Vec2& vel_i, const Vec2& vel_j) const;
  bool detectFailure(std::string* why) const;
  /// The frames' states, saved before an attempt that may be undone, and put back.
  struct SavedState {
    Vec3 P, V, Ba, Bg;
    Quat Q;
  };
  std::vector<SavedState> saveStates() const;
  void restoreStates(const std::vector<SavedState>& s);
  /// What a solve starts from and changes (states, inverse depths and outlier flags, time
  /// offset, extrinsic), to undo it; the tracks in the table's order (a solve adds or drops
  /// none). Taken before every solve while accel_bias_jump_test is on, so it holds no map.
  struct WindowSnapshot {
    std::vector<SavedState> states;
    std::vector<double> inv_depth;
    std::vector<std::uint8_t> outlier;
    double td = 0.0;
    std::array<double, 7> ex{};
  };
  WindowSnapshot snapshotWindow() const;
  void restoreWindow(const WindowSnapshot& s);
  /// EstimatorConfig::accel_bias_jump_test, after the solve from `before`: tests, and keeps or
  /// undoes, a bias jump in the window.
  void testAccelBiasJump(Timestamp t, const WindowSnapshot& before, FrameResult* r);
  void marginalizeAndSlide(Margin m, FrameResult* r);
  void slideWithoutPrior(Margin m);
  void removeFrame(int slot, bool merge_imu);
  void reset(const std::string& why);
  void toParams();
  void fromParams();
  CameraPoses cameraPoses() const;
  void reintegrateIfBiasMoved();
  ceres::LossFunction* makeLoss() const;
  NavState stateOf(const Frame& f) const;
  void reanchorAfterReset();
  void setInitialPrior(const StatePriorSigmas& sigmas);

  EstimatorConfig cfg_;
  CameraModel camera_;
  SE3 T_i_c_;
  double focal_ = 460.0;
  static constexpr double kParallaxFocal = 460.0;
  Vec3 g_w_;

  std::deque<ImuSample> imu_queue_;    ///< not yet integrated
  std::deque<ImuSample> imu_history_;  ///< recent samples for stationarity tests
  std::unique_ptr<Preintegration> pending_;  ///< newest window frame -> latest IMU time
  ImuSample last_imu_;
  bool have_imu_ = false;

  std::vector<Frame> frames_;
  FeatureTable features_;
  bool initialized_ = false;
  Timestamp dynamic_init_t_ = -1;  ///< time of the last dynamic initialization (-1: none since the last reset)
  int reset_count_ = 0;
  int init_count_ = 0;
  Vec3 bg_hint_ = Vec3::Zero();  ///< gyro bias carried over a reset
  bool have_last_output_ = false;
  NavState last_output_;
  bool reanchor_ = false;        ///< after a reset, continue from last_output_ (position, yaw)
  /// Accelerometer bias of the outputs since the last initialization (max_accel_bias_change),
  /// the oldest at least accel_bias_change_window_s before the newest.
  std::deque<std::pair<Timestamp, Vec3>> ba_history_;

  // Ceres parameter blocks (stable addresses; slot k of the window).
  std::vector<std::array<double, 7>> para_pose_;
  std::vector<std::array<double, 9>> para_sb_;
  std::array<double, 7> para_ex_{};
  std::array<double, 1> td_{{0.0}};
  double residual_scale_ = 1.0;  ///< the loss scale's factor (robust_scale_adaptive_min)
  /// Inverse depths of the solve, contiguous in track order: Ceres orders the blocks of an
  /// elimination group by address, so a contiguous buffer keeps replays bit-identical.
  std::vector<double> depth_values_;
  std::map<std::int64_t, std::size_t> para_depth_;  ///< track id -> index in depth_values_
  std::shared_ptr<MarginalizationInfo> prior_;
  Timestamp last_visual_t_ = 0;
  Timestamp last_input_t_ = INT64_MIN;  ///< image stamp of the last frame accepted by addFrame
  bool solver_failed_ = false;
  int refine_iterations_ = 0;  ///< > 0 while the dynamic initialization refines (optimize: LM)
};

const char* toString(EstimatorStatus s);

}  // namespace tptio::backend
