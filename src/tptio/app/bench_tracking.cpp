// `tptio bench tracking --scenario NAME [...]`: the frontends side by side on a simulated
// sequence, scored against the simulator's ground truth.
//
// Every frame is rendered once and given to every frontend in turn (same process, interleaved),
// with the IMU samples since the previous frame. Per frontend:
//  * features/frame: mean features output on non-frozen frames;
//  * track length: mean over all track ids of the frames each id was seen in ("trk len"; a frontend
//    that detects many features which die at once scores low even if its other tracks are long),
//    and the same seen per output observation ("len/obs" = sum L^2 / sum L: the final length of the
//    track each observation the estimator receives belongs to); also counted only up to each
//    track's first step off the truth by more than --outlier-px (a track kept after it slid off
//    its point, e.g. at a depth edge, is not credited for the frames after it);
//  * error: for every feature continued from the previous output to this one, the distance (px)
//    to where the surface point seen at the previous pixel (by the simulator's ray casting) is
//    in this image: moved by the difference of the centres of its lag smears
//    (Simulator::seenCorrespondence; --delay-truth: projected from the poses tau before the
//    exposures, exact for uniform image motion only, as before session 19), so a zero-motion
//    track on a frozen frame counts as an error; median and 95th percentile;
//  * outliers: fraction of those with error > 1 px;
//  * drift: at ages 10 and 30, the distance between a track and where the surface point seen at
//    its first pixel projects (per-step errors hide a slow slide off the point, which the
//    estimator reads as motion), the image motion of those points and the drift along it in % of
//    it (< 0: the track lags behind its point, e.g. a corner formed by an edge in front of a
//    farther background);
//  * with --depth-edges, the step errors split by tracks born on a depth edge or elsewhere, and
//    by the true step (< 1, 1-3, 3-10, >= 10 px: a floor that does not grow with the motion is
//    not the motion's);
//  * NUC survival: tracks alive at the last frame before each NUC freeze that are still alive at
//    the first frame after it, of all and of those whose point is still in view then (not out
//    of the image, not occluded: the target is judged on these); per event also the freeze's
//    length, the tracks seen in >= 2 frames before it (not detected on the frame before) and how
//    many of those were kept, the error of the rotation-only prediction across it for the tracks kept and lost
//    (the translation parallax the alignment must bridge) and the losses by reason; gain-jump survival likewise
//    across the injected gain jump
//    (--gain-jump: counts -> C_ref + (1 + g)(counts - C_ref) from --gain-jump-at on);
//  * median ms per frame of each stage; "track ms" is everything except detection;
//  * with --compare-reference, "radiometric" once more on the scalar reference kernels, and the
//    median ratios of the stage times and of the thread CPU time of the whole frame.
// A final block checks the targets.
#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <iostream>
#include <map>
#include <memory>
#include <numeric>
#include <sstream>
#include <ctime>

#include <opencv2/imgproc.hpp>

#include "tptio/app/command.h"
#include "tptio/core/error.h"
#include "tptio/core/log.h"
#include "tptio/frontend/frontend.h"
#include "tptio/frontend/gyro_prior.h"
#include "tptio/frontend/radiometric_frontend.h"
#include "tptio/sim/simulator.h"

namespace tptio::app {
namespace {

struct BenchTrackingArgs {
  std::string scenario = "demo";
  double duration = 10.0;
  std::uint64_t seed = 1;
  std::string frontends = "radiometric,radiometric-se2,radiometric-meannorm,opencv-lk";
  bool noise_free = false, no_fpn = false, no_noise = false, no_lag = false;
  double gain_jump = 0.3;
  double gain_jump_at = -1.0;  // < 0: middle of the sequence
  int max_features = 160;
  std::string detector = "shi-tomasi";
  std::string detector_model;
  double outlier_px = 1.0;
  FrontendConfig frontend;  // tuning overrides (defaults = FrontendConfig{})
  std::string pattern = toString(KltConfig{}.pattern);  // the tracker's default
  bool no_fb = false, no_defects = false, no_retry = false, no_prior_shape = false, no_retry_shape = false;
  bool no_presmooth = false, presmooth = false;
  bool delay_truth = false;
  bool per_frame = false;
  bool compare_reference = false;  // also run "radiometric" on the scalar reference kernels (in-process speed ratio)
  bool depth_edges = false;  // classify lost tracks by whether they sat on a depth discontinuity  // print a line per frame and frontend (tracked, new, lost by reason)
};

double threadCpuMs() {
  timespec ts{};
  clock_gettime(CLOCK_THREAD_CPUTIME_ID, &ts);
  return 1e3 * ts.tv_sec + 1e-6 * ts.tv_nsec;
}

double mean(const std::vector<double>& v) {
  return v.empty() ? std::nan("") : std::accumulate(v.begin(), v.end(), 0.0) / static_cast<double>(v.size());
}

double quantile(std::vector<double> v, double q) {
  if (v.empty()) return std::nan("");
  const std::size_t k = std::min(v.size() - 1, static_cast<std::size_t>(q * (v.size() - 1) + 0.5));
  std::nth_element(v.begin(), v.begin() + k, v.end());
  return v[k];
}

struct Eval {
  std::unique_ptr<Frontend> fe;
  std::string label;  // the frontend's name, "/ref" for the reference-kernel copy
  std::map<std::int64_t, Vec2> prev;  // last non-frozen output
  SE3 prev_T_w_c;  // the view the previous image shows (lag-compensated, SimFrame::T_w_c_seen)
  Timestamp prev_t_exposure = 0;  // ... and its exposure time (SimFrame::source_t_ns)
  bool have_prev = false;
  std::map<std::int64_t, int> final_length;
  /// Per track id, against the truth: where it began, and how long it stayed right.
  struct TrackTruth {
    Vec2 first_uv;  ///< its first pixel ...
    SE3 first_T_w_c;  ///< ... and the view it was seen from (drift: where that point projects now)
    Timestamp first_t_exposure = 0;
    bool born_on_edge = false;  ///< --depth-edges: the first pixel sat on a depth edge
    /// Frames seen before its first step off the truth by more than --outlier-px (steps the ray
    /// casting cannot score neither count nor end it); -1 once ended (the count is in correct_lengths).
    int correct_length = 1;
  };
  std::map<std::int64_t, TrackTruth> truth_of;
  std::vector<double> correct_lengths;  ///< of the tracks whose correct run ended, then of all at the end
  // Drift at ages 10 and 30: the distance between a track and where the surface point seen at its
  // first pixel projects (the estimator assumes each track stays on one surface point; per-step
  // errors do not show a slow slide); at 30 also that point's image motion and the drift along it
  // per length of it (< 0: the track lags behind), split by born_on_edge.
  std::vector<double> drift10, drift30, motion30, along30, along30_edge, along30_flat;
  std::vector<double> errors_edge, errors_flat;  ///< --depth-edges: step errors by born_on_edge
  std::vector<double> errors_by_step[4];          ///< --depth-edges: by true step < 1, 1-3, 3-10, >= 10 px
  std::vector<double> errors;
  std::vector<double> errors_after_nuc;  // the subset on the first frame after a NUC freeze
  std::vector<double> errors_other;      // ... and on all other frames
  long outliers_stuck = 0;  // outliers that did not move (< 0.3 px) although the truth did: stuck on FPN
  // Tracked step projected on the true step, over steps of at least 0.5 px that are not outliers:
  // below 1 the tracker shrinks the flow (the fixed pattern or the lag holding patches back),
  // which the estimator reads as a shorter path.
  std::vector<double> flow_ratio;
  long features = 0, frames = 0;
  long coarse_finished = 0, coarse_frames = 0;  // features ending at level 1; frames with any
  std::vector<double> t_pyr, t_pred, t_track, t_rej, t_det, t_tracking_total;
  std::vector<double> cpu_frame;  // thread CPU ms of the whole process() call (robust to a loaded machine)
  // Survival across events: ids alive before the event, checked at the first frame after.
  long nuc_before = 0, nuc_survived = 0, nuc_events = 0;
  long nuc_in_view = 0, nuc_in_view_survived = 0;  // the subset whose point is still in the image after the freeze
  long nuc_on_edge = 0, nuc_on_edge_survived = 0;  // --depth-edges: ... of those in view, the ones on a depth edge
  long nuc_tracked = 0, nuc_tracked_survived = 0;  // ... of those, the ones seen in >= 2 frames before it (not fresh detections)
  long gain_before = 0, gain_survived = 0;
  std::map<std::int64_t, Vec2> before_nuc;  // snapshot at the last frame before a freeze
  std::map<std::int64_t, int> before_nuc_length;  // their track lengths then
  bool waiting_nuc = false;
  int nuc_frozen_frames = 0;                // frames the current freeze lasted
  std::vector<std::string> nuc_lines;       // one line per NUC event: what happened to the tracks in view
  // Lost tracks per reason: how many, how many had a candidate position that the simulator can
  // score, how many of those candidates were right (error <= outlier_px: a needless refusal),
  // their errors, and how old the tracks were (frames seen before the loss).
  struct LossDiag {
    long lost = 0, scored = 0, right = 0, young = 0, middle = 0, old = 0, depth_edge = 0;
    std::vector<double> errors;
  };
  std::map<LossReason, LossDiag> loss_diag;
  long continued_scored = 0, continued_depth_edge = 0;  // the same depth-edge test on tracks kept
  // The fixed-pattern correction against the simulator's fixed pattern, every 15th frame: time
  // (s), the RMS of the pattern's high-pass (the correction's own box), and of what the applied
  // estimate leaves of it (its error: pattern not yet learned, and scene burnt in).
  struct FpnSample {
    double t = 0, pattern_rms = 0, residual_rms = 0;
  };
  std::vector<FpnSample> fpn_samples;
};

// Whether the 15x15 px patch around uv straddles a depth discontinuity (ranges at its center,
// corners and edge midpoints differ by more than 5 %, or one of them sees no surface): such corners are not a fixed
// surface point, the tracker cannot follow them consistently.
bool onDepthEdge(const sim::Simulator& simulator, const SE3& T_w_c, const Vec2& uv) {
  double lo = 1e300, hi = 0;
  for (const Vec2& d : {Vec2(0, 0), Vec2(-7, -7), Vec2(7, -7), Vec2(-7, 7), Vec2(7, 7), Vec2(0, 7), Vec2(7, 0),
                        Vec2(-7, 0), Vec2(0, -7)}) {
    const auto p = simulator.pointAt(T_w_c, uv + d);
    if (!p) return true;
    const double r = (*p - T_w_c.t).norm();
    lo = std::min(lo, r);
    hi = std::max(hi, r);
  }
  return hi > 1.05 * lo;
}

// RMS over the image (a border of r px left out) of the fixed pattern's high-pass (the pattern
// minus its (2r+1)^2 box mean, as FpnCorrector takes it) and of that minus `applied` (the
// estimate times its weight; empty: nothing subtracted).
std::pair<double, double> fpnResidual(const cv::Mat& pattern, const cv::Mat& applied, int r) {
  cv::Mat mean, hp;
  cv::boxFilter(pattern, mean, CV_32F, cv::Size(2 * r + 1, 2 * r + 1), cv::Point(-1, -1), true, cv::BORDER_REFLECT);
  hp = pattern - mean;
  const cv::Rect inner(r, r, pattern.cols - 2 * r, pattern.rows - 2 * r);
  cv::Mat res = applied.empty() ? hp.clone() : cv::Mat(hp - applied);
  auto rms = [&](const cv::Mat& m) { const double n = cv::norm(m(inner)); return n / std::sqrt(double(inner.area())); };
  return {rms(hp), rms(res)};
}

int runBenchTracking(const BenchTrackingArgs& a) {
  sim::SimConfig cfg = sim::scenarioConfig(a.scenario);
  cfg.duration_s = a.duration;
  cfg.seed = a.seed;
  if (a.noise_free || a.no_noise) cfg.sensor.noise = false;
  if (a.noise_free || a.no_fpn) cfg.sensor.fpn = false;
  if (a.no_lag) cfg.sensor.time_constant_s = 0.0;
  sim::Simulator simulator(cfg);
  const auto& imu = simulator.imu().samples;
  const CameraCalibration cam = simulator.cam0Calibration();
  const Timestamp shift = fromSeconds(cam.timeshift_cam_imu);
  const int n_frames = simulator.frameCount();
  const double jump_at = a.gain_jump_at >= 0 ? a.gain_jump_at : 0.5 * a.duration;
  const Timestamp t_jump = simulator.frameTime(0) + fromSeconds(jump_at);
  const double c_ref = cfg.sensor.counts_at_reference;
  const double max_count = std::pow(2.0, cfg.sensor.bits) - 1.0;

  FrontendConfig fcfg = a.frontend;
  fcfg.klt.pattern = parsePatchPattern(a.pattern);
  fcfg.forward_backward = !a.no_fb;
  fcfg.retry_from_neighbours = !a.no_retry;
  fcfg.prior_shape = !a.no_prior_shape;
  fcfg.retry_shape = !a.no_retry_shape;
  if (a.presmooth) fcfg.klt_presmooth = true;
  if (a.no_presmooth) fcfg.klt_presmooth = fcfg.klt_presmooth_weak_texture = false;
  fcfg.defect_pixels.enabled = !a.no_defects;
  fcfg.max_features = a.max_features;
  fcfg.detector = a.detector;
  fcfg.detector_model = a.detector_model;
  fcfg.record_lost_tracks = true;
  std::vector<Eval> evals;
  for (const auto& label : splitCommaList(a.frontends)) {
    // "NAME+fpn" / "NAME-fpn": the frontend with the fixed-pattern correction on / off, whatever
    // the default (an ablation in one process).
    std::string name = label;
    FrontendConfig c = fcfg;
    for (const char* suffix : {"+fpn", "-fpn"}) {
      const std::string sfx = suffix;
      if (name.size() > sfx.size() && name.compare(name.size() - sfx.size(), sfx.size(), sfx) == 0) {
        name.resize(name.size() - sfx.size());
        c.fpn_correction.enabled = sfx[0] == '+';
      }
    }
    Eval e;
    try {
      e.fe = makeFrontend(name, cam.camera, cam.T_c_i, c);
    } catch (const std::invalid_argument& ex) {
      throw InputError(std::string("--frontends: ") + ex.what());
    }
    e.label = label;
    evals.push_back(std::move(e));
    if (a.compare_reference && label == "radiometric") {
      FrontendConfig ref = c;
      ref.klt.simd = false;
      Eval r;
      r.fe = makeFrontend(name, cam.camera, cam.T_c_i, ref);
      r.label = name + "/ref";
      evals.push_back(std::move(r));
    }
  }
  if (evals.empty()) throw InputError("--frontends: no frontend given");
  std::printf("bench tracking: scenario %s, %.1f s, %d frames %dx%d, seed %llu, %s, gain jump %+.0f%% at %.1f s\n",
              a.scenario.c_str(), a.duration, n_frames, cam.camera.width(), cam.camera.height(),
              static_cast<unsigned long long>(a.seed), a.noise_free ? "noise-free (no noise, no FPN)" : a.no_fpn ? "no FPN" : a.no_noise ? "no temporal noise" : "default noise",
              100 * a.gain_jump, jump_at);

  std::size_t imu_next = 0;
  std::vector<ImuSample> batch;
  bool prev_frozen = false, jump_done = a.gain_jump == 0.0;
  long frozen_frames = 0;
  double render_s = 0;
  std::vector<float> pattern_scratch;  // the simulator's fixed pattern (fixed-pattern diagnostics)
  for (int k = 0; k < n_frames; ++k) {
    const auto r0 = std::chrono::steady_clock::now();
    sim::SimFrame f = simulator.frame(k);
    render_s += std::chrono::duration<double>(std::chrono::steady_clock::now() - r0).count();
    const Timestamp t = f.t_ns + shift;  // IMU clock
    batch.clear();
    while (imu_next < imu.size() && imu[imu_next].t <= t) batch.push_back(imu[imu_next++]);
    cv::Mat img = f.image;
    const bool jump_now = !jump_done && f.t_ns >= t_jump && !f.frozen;
    if (a.gain_jump != 0.0 && f.t_ns >= t_jump) {
      cv::Mat g;
      img.convertTo(g, CV_32F);
      g = (g - c_ref) * (1.0 + a.gain_jump) + c_ref;
      cv::min(cv::max(g, 0.0), max_count, g);
      g.convertTo(img, CV_16U);
    }
    if (f.frozen) ++frozen_frames;
    const bool nuc_starts = f.frozen && !prev_frozen;
    const bool nuc_ended = !f.frozen && prev_frozen;
    prev_frozen = f.frozen;
    // Where the surface point seen at uv in an earlier image (seen from T_seen, exposed at
    // t_exp) is in this one: by default the centre of its lag smear (Simulator::
    // seenCorrespondence), with --delay-truth the projection from this frame's T_w_c_seen.
    const auto truthFrom = [&](const SE3& T_seen, Timestamp t_exp, const Vec2& uv) {
      return a.delay_truth ? simulator.correspondence(T_seen, uv, f.T_w_c_seen)
                           : simulator.seenCorrespondence(T_seen, t_exp, uv, f.T_w_c_seen, f.source_t_ns);
    };
    for (auto& e : evals) {
      if (nuc_starts) {
        e.before_nuc = e.prev;
        e.before_nuc_length.clear();
        for (const auto& kv : e.prev) e.before_nuc_length[kv.first] = e.final_length[kv.first];
        e.waiting_nuc = true;
        e.nuc_frozen_frames = 0;
      }
      e.nuc_frozen_frames += f.frozen;
      const double cpu0 = threadCpuMs();
      const FrameFeatures ff = e.fe->process(t, img, batch);
      const double cpu_ms = threadCpuMs() - cpu0;
      const auto& st = e.fe->lastStats();
      if (a.per_frame) {
        const auto& l = st.lost;
        std::printf("frame %4d %-14s %s tracked %3d new %3d level1 %3d lost: oob %ld nconv %ld zncc %ld tmpl %ld fb %ld geo %ld "
                    "crowd %ld lk %ld pinned %ld\n",
                    k, e.label.c_str(), ff.frozen ? "FROZEN" : "      ", st.tracked, st.detected, st.coarse_finished, l.out_of_image,
                    l.not_converged, l.low_zncc, l.bad_template, l.forward_backward, l.geometric, l.crowded,
                    l.lk_failed, l.sensor_pinned);
      }
      if (!ff.frozen) {
        e.coarse_finished += st.coarse_finished;
        e.coarse_frames += st.coarse_finished > 0;
        e.t_pyr.push_back(st.timings.frozen_check + st.timings.pyramid);
        e.t_pred.push_back(st.timings.prediction);
        e.t_track.push_back(st.timings.tracking);
        e.t_rej.push_back(st.timings.rejection);
        e.t_det.push_back(st.timings.detection);
        e.t_tracking_total.push_back(st.timings.trackingTotal());
        e.cpu_frame.push_back(cpu_ms);
        e.features += static_cast<long>(ff.features.size());
        ++e.frames;
      }
      for (const auto& l : st.lost_tracks) {
        auto& d = e.loss_diag[l.reason];
        ++d.lost;
        (l.length <= 1 ? d.young : l.length <= 4 ? d.middle : d.old) += 1;
        if (!l.has_candidate || !e.have_prev) continue;
        const auto truth = truthFrom(e.prev_T_w_c, e.prev_t_exposure, l.uv_prev);
        if (!truth) continue;
        const double err = (*truth - l.uv_candidate).norm();
        if (a.depth_edges) d.depth_edge += onDepthEdge(simulator, e.prev_T_w_c, l.uv_prev);
        ++d.scored;
        d.right += err <= a.outlier_px;
        d.errors.push_back(err);
      }
      std::map<std::int64_t, Vec2> cur;
      for (const auto& o : ff.features) {
        cur[o.id] = o.uv;
        e.final_length[o.id] = o.track_length;
        auto [tt, is_new] = e.truth_of.try_emplace(o.id);
        Eval::TrackTruth& track = tt->second;
        if (is_new) {
          track.first_uv = o.uv;
          track.first_T_w_c = f.T_w_c_seen;
          track.first_t_exposure = f.source_t_ns;
          if (a.depth_edges) track.born_on_edge = onDepthEdge(simulator, f.T_w_c_seen, o.uv);
        } else if (o.track_length == 10 || o.track_length == 30) {
          if (const auto p = truthFrom(track.first_T_w_c, track.first_t_exposure, track.first_uv)) {
            const Vec2 d = o.uv - *p, m = *p - track.first_uv;
            (o.track_length == 10 ? e.drift10 : e.drift30).push_back(d.norm());
            if (o.track_length == 30) {
              e.motion30.push_back(m.norm());
              if (m.norm() >= 2.0) {
                e.along30.push_back(d.dot(m) / m.squaredNorm());
                (track.born_on_edge ? e.along30_edge : e.along30_flat).push_back(e.along30.back());
              }
            }
          }
        }
        auto it = e.have_prev ? e.prev.find(o.id) : e.prev.end();
        if (it == e.prev.end()) continue;
        const auto truth = truthFrom(e.prev_T_w_c, e.prev_t_exposure, it->second);
        if (!truth) continue;
        e.errors.push_back((*truth - o.uv).norm());
        if (a.depth_edges) (track.born_on_edge ? e.errors_edge : e.errors_flat).push_back(e.errors.back());
        if (track.correct_length > 0) {
          if (e.errors.back() <= a.outlier_px) {
            ++track.correct_length;
          } else {
            e.correct_lengths.push_back(track.correct_length);
            track.correct_length = -1;
          }
        }
        if (e.errors.back() > a.outlier_px && (o.uv - it->second).norm() < 0.3) ++e.outliers_stuck;
        const Vec2 true_step = *truth - it->second;
        if (a.depth_edges) {
          const double n = true_step.norm();
          e.errors_by_step[n < 1 ? 0 : n < 3 ? 1 : n < 10 ? 2 : 3].push_back(e.errors.back());
        }
        if (true_step.norm() >= 0.5 && e.errors.back() <= a.outlier_px)
          e.flow_ratio.push_back((o.uv - it->second).dot(true_step) / true_step.squaredNorm());
        (nuc_ended ? e.errors_after_nuc : e.errors_other).push_back(e.errors.back());
        if (a.depth_edges && (++e.continued_scored % 8) == 0)  // subsampled: ray casts are slow
          e.continued_depth_edge += onDepthEdge(simulator, e.prev_T_w_c, it->second);
      }
      if (e.waiting_nuc && nuc_ended) {
        long alive = 0, in_view = 0, kept = 0, tracked = 0, tracked_kept = 0, on_edge = 0, on_edge_kept = 0;
        // The gyro prior's error across the freeze (the true rotation, the rotation-only
        // prediction against the truth: translation parallax the alignment must cover), for the
        // tracks kept and lost; and the reasons of the losses.
        const Mat3 R_c1_c0 = f.T_w_c_seen.R().transpose() * e.prev_T_w_c.R();
        std::vector<double> off_kept, off_lost;
        std::map<std::int64_t, LossReason> why;
        for (const auto& l : st.lost_tracks) why[l.id] = l.reason;
        std::map<LossReason, int> lost_in_view;
        for (const auto& kv : e.before_nuc) {
          alive += cur.count(kv.first);
          // Still in view (not out of the image, not occluded) from this frame's pose: could survive.
          if (const auto truth = truthFrom(e.prev_T_w_c, e.prev_t_exposure, kv.second)) {
            ++e.nuc_in_view;
            ++in_view;
            const bool survived = cur.count(kv.first) > 0;
            e.nuc_in_view_survived += survived;
            kept += survived;
            if (e.before_nuc_length[kv.first] >= 2) {
              ++tracked;
              tracked_kept += survived;
            }
            if (a.depth_edges && onDepthEdge(simulator, e.prev_T_w_c, kv.second)) {
              ++on_edge;
              on_edge_kept += survived;
            }
            const auto p = predictWithRotation(cam.camera, R_c1_c0, kv.second);
            if (p) (survived ? off_kept : off_lost).push_back((*truth - *p).norm());
            if (!survived && why.count(kv.first)) ++lost_in_view[why[kv.first]];
          }
        }
        std::ostringstream line;
        char buf[320];
        e.nuc_tracked += tracked;
        e.nuc_tracked_survived += tracked_kept;
        std::snprintf(buf, sizeof buf,
                      "freeze of %2d frames: %3ld in view, %3ld kept (seen in >= 2 frames: %ld, %ld kept); prior error median kept %.1f px, lost %.1f px; lost:",
                      e.nuc_frozen_frames, in_view, kept, tracked, tracked_kept, off_kept.empty() ? std::nan("") : quantile(off_kept, 0.5),
                      off_lost.empty() ? std::nan("") : quantile(off_lost, 0.5));
        line << buf;
        for (const auto& [r, c] : lost_in_view) line << " " << toString(r) << " " << c;
        if (a.depth_edges) {
          std::snprintf(buf, sizeof buf, "; on a depth edge %ld, %ld kept; elsewhere %ld, %ld kept", on_edge, on_edge_kept,
                        in_view - on_edge, kept - on_edge_kept);
          line << buf;
          e.nuc_on_edge += on_edge;
          e.nuc_on_edge_survived += on_edge_kept;
        }
        e.nuc_lines.push_back(line.str());
        e.nuc_before += static_cast<long>(e.before_nuc.size());
        e.nuc_survived += alive;
        ++e.nuc_events;
        e.waiting_nuc = false;
      }
      if (jump_now) {
        long alive = 0;
        for (const auto& kv : e.prev) alive += cur.count(kv.first);
        e.gain_before += static_cast<long>(e.prev.size());
        e.gain_survived += alive;
      }
      if (!ff.frozen && k % 15 == 0 && cfg.sensor.fpn) {
        if (const auto* rf = dynamic_cast<const RadiometricFrontend*>(e.fe.get())) {
          const FpnCorrector& fc = rf->fpnCorrection();
          simulator.sensor().fixedPattern(toSeconds(f.source_t_ns - cfg.epoch_ns), &simulator.lastIrradiance(), &pattern_scratch);
          const cv::Mat pattern(img.rows, img.cols, CV_32F, pattern_scratch.data());
          cv::Mat applied;
          if (fc.confidence() > 0 && fc.estimate().size() == pattern.size()) applied = fc.estimate() * fc.confidence();
          const auto [p_rms, r_rms] = fpnResidual(pattern, applied, std::max(1, a.frontend.fpn_correction.highpass_radius));
          e.fpn_samples.push_back({toSeconds(f.t_ns - simulator.frameTime(0)), p_rms, r_rms});
        }
      }
      if (!ff.frozen) {
        e.prev = std::move(cur);
        e.prev_T_w_c = f.T_w_c_seen;
        e.prev_t_exposure = f.source_t_ns;
        e.have_prev = true;
      }
    }
    if (jump_now) jump_done = true;
  }

  std::printf("rendered %d frames in %.1f s (%d frozen by NUC)\n\n", n_frames, render_s, static_cast<int>(frozen_frames));
  std::printf("%-24s %9s %8s %8s %9s %9s %8s %8s %8s | %7s %7s %7s %7s %7s %8s\n", "frontend", "feat/frm", "trk len",
              "len/obs",
              "err med", "err p95", "outlier", "NUC srv", "gain srv", "pyr ms", "pred ms", "trk ms", "rej ms",
              "det ms", "track ms");
  double lk_len = std::nan("");
  std::vector<double> lens;
  for (auto& e : evals) {
    double len = 0, len_sq = 0;
    for (const auto& kv : e.final_length) len_sq += double(kv.second) * kv.second;
    const double len_per_obs = len_sq / std::max(1.0, [&] {
      double total = 0;
      for (const auto& kv : e.final_length) total += kv.second;
      return total;
    }());
    for (const auto& kv : e.final_length) len += kv.second;
    len = e.final_length.empty() ? 0.0 : len / e.final_length.size();
    lens.push_back(len);
    if (e.label == "opencv-lk") lk_len = len;
    long outliers = 0;
    for (double x : e.errors) outliers += x > a.outlier_px;
    auto pct = [](long num, long den) { return den > 0 ? 100.0 * num / den : std::nan(""); };
    std::printf("%-24s %9.1f %8.2f %8.2f %9.3f %9.3f %7.2f%% %7.1f%% %7.1f%% | %7.3f %7.3f %7.3f %7.3f %7.3f %8.3f\n",
                e.label.c_str(), e.frames ? double(e.features) / e.frames : 0.0, len, len_per_obs,
                quantile(e.errors, 0.5), quantile(e.errors, 0.95),
                pct(outliers, static_cast<long>(e.errors.size())), pct(e.nuc_survived, e.nuc_before),
                pct(e.gain_survived, e.gain_before), quantile(e.t_pyr, 0.5), quantile(e.t_pred, 0.5),
                quantile(e.t_track, 0.5), quantile(e.t_rej, 0.5), quantile(e.t_det, 0.5),
                quantile(e.t_tracking_total, 0.5));
  }
  for (auto& e : evals) {
    if (e.errors_after_nuc.empty()) continue;
    long out = 0;
    for (double x : e.errors_after_nuc) out += x > a.outlier_px;
    long out_other = 0;
    for (double x : e.errors_other) out_other += x > a.outlier_px;
    std::printf("%-24s first frames after a NUC: %ld tracks continued, error median %.3f p95 %.3f px, outliers %.2f%%;"
                " other frames: p95 %.3f px, outliers %.2f%%\n",
                e.label.c_str(), static_cast<long>(e.errors_after_nuc.size()), quantile(e.errors_after_nuc, 0.5),
                quantile(e.errors_after_nuc, 0.95), 100.0 * out / e.errors_after_nuc.size(),
                quantile(e.errors_other, 0.95), e.errors_other.empty() ? 0.0 : 100.0 * out_other / e.errors_other.size());
    for (const auto& l : e.nuc_lines) std::printf("%-24s   %s\n", "", l.c_str());
  }
  for (auto& e : evals) {
    long out = 0;
    for (double x : e.errors) out += x > a.outlier_px;
    std::printf("%-24s outliers that did not move (< 0.3 px; stuck on fixed-pattern noise): %ld of %ld\n",
                e.label.c_str(), e.outliers_stuck, out);
  }
  for (auto& e : evals) {
    if (e.fpn_samples.empty()) continue;
    // Means per 5 s: how fast the estimate learns the pattern and what it leaves.
    std::printf("%-24s fixed pattern (high-pass of the correction's box), RMS counts, true / left after "
                "the correction, per 5 s:",
                e.label.c_str());
    for (double t0 = 0; t0 < a.duration; t0 += 5) {
      double p = 0, r = 0;
      int n = 0;
      for (const auto& x : e.fpn_samples)
        if (x.t >= t0 && x.t < t0 + 5) p += x.pattern_rms, r += x.residual_rms, ++n;
      if (n) std::printf(" %.0f-%.0f s %.2f / %.2f;", t0, std::min(a.duration, t0 + 5), p / n, r / n);
    }
    std::printf("\n");
  }
  for (auto& e : evals) {
    // The mean is what a path length integrates; the median shows whether most steps are shrunk.
    std::printf("%-24s tracked / true flow (steps >= 0.5 px, inliers): median %.4f, mean %.4f over %zu steps\n",
                e.label.c_str(), quantile(e.flow_ratio, 0.5), mean(e.flow_ratio), e.flow_ratio.size());
  }
  for (auto& e : evals)
    std::printf("%-24s drift from the first observation's point: age 10 median %.3f p95 %.3f px (%zu tracks), "
                "age 30 median %.3f p95 %.3f px (%zu; their image motion since the first: median %.1f px; drift "
                "along it, tracks moved >= 2 px: median %+.2f %%, mean %+.2f %%)\n",
                e.label.c_str(), quantile(e.drift10, 0.5), quantile(e.drift10, 0.95), e.drift10.size(),
                quantile(e.drift30, 0.5), quantile(e.drift30, 0.95), e.drift30.size(), quantile(e.motion30, 0.5),
                100.0 * quantile(e.along30, 0.5), 100.0 * mean(e.along30));
  if (a.depth_edges)
    for (auto& e : evals)
      std::printf("%-24s drift along the motion at age 30, median: tracks born on a depth edge %+.2f %% (%zu), "
                  "elsewhere %+.2f %% (%zu)\n",
                  e.label.c_str(), 100.0 * quantile(e.along30_edge, 0.5), e.along30_edge.size(),
                  100.0 * quantile(e.along30_flat, 0.5), e.along30_flat.size());
  if (a.depth_edges)
    for (auto& e : evals) {
      std::printf("%-24s step error, median / p95: tracks born on a depth edge %.3f / %.3f px (%zu steps), "
                  "elsewhere %.3f / %.3f px (%zu)\n",
                  e.label.c_str(), quantile(e.errors_edge, 0.5), quantile(e.errors_edge, 0.95), e.errors_edge.size(),
                  quantile(e.errors_flat, 0.5), quantile(e.errors_flat, 0.95), e.errors_flat.size());
      std::printf("%-24s step error median by the true step, < 1 / 1-3 / 3-10 / >= 10 px: %.3f (%zu) / %.3f (%zu) / "
                  "%.3f (%zu) / %.3f (%zu)\n",
                  e.label.c_str(), quantile(e.errors_by_step[0], 0.5), e.errors_by_step[0].size(),
                  quantile(e.errors_by_step[1], 0.5), e.errors_by_step[1].size(), quantile(e.errors_by_step[2], 0.5),
                  e.errors_by_step[2].size(), quantile(e.errors_by_step[3], 0.5), e.errors_by_step[3].size());
    }
  for (auto& e : evals)
    if (e.coarse_finished > 0)
      std::printf("%-24s patches finished at level 1 (weak texture only, klt.coarse_finish_std_px): %.1f per frame, in %ld of %ld frames\n",
                  e.label.c_str(), e.frames ? double(e.coarse_finished) / e.frames : 0.0, e.coarse_frames, e.frames);
  std::printf("\nlost tracks by reason (whole run):\n");
  for (auto& e : evals) {
    const auto& l = e.fe->totalLost();
    std::printf("  %-22s out_of_image %ld, not_converged %ld, low_zncc %ld, bad_template %ld, forward_backward %ld, "
                "geometric %ld, crowded %ld, lk_failed %ld, sensor_pinned %ld; NUC events %ld\n",
                e.label.c_str(), l.out_of_image, l.not_converged, l.low_zncc, l.bad_template, l.forward_backward,
                l.geometric, l.crowded, l.lk_failed, l.sensor_pinned, e.nuc_events);
  }
  std::printf("\nwere the refusals right? per reason: lost; tracks seen 1 / 2-4 / 5+ frames before; candidates scored\n"
              "against ground truth, share within %.1f px of the truth (a needless loss), median candidate error:\n",
              a.outlier_px);
  for (auto& e : evals)
    for (auto& [why, d] : e.loss_diag)
      std::printf("  %-22s %-16s %6ld  age %5ld / %5ld / %5ld  scored %6ld  right %5.1f%%  err med %7.2f px%s\n",
                  e.label.c_str(), toString(why), d.lost, d.young, d.middle, d.old, d.scored,
                  d.scored ? 100.0 * d.right / d.scored : std::nan(""), quantile(d.errors, 0.5),
                  a.depth_edges ? ("  on depth edge " + std::to_string(d.scored ? 100 * d.depth_edge / d.scored : 0) +
                                   "%").c_str()
                                : "");
  if (a.depth_edges)
    for (auto& e : evals) {
      const long n = e.continued_scored / 8;
      std::printf("  %-22s continued tracks on a depth edge: %ld%% (of %ld sampled)\n", e.label.c_str(),
                  n ? 100 * e.continued_depth_edge / n : 0, n);
    }
  for (std::size_t i = 0; i + 1 < evals.size(); ++i)
    if (evals[i + 1].label == evals[i].label + "/ref") {
      const auto& v = evals[i];
      const auto& r = evals[i + 1];
      std::printf("\n%s vs its reference kernels (same process, interleaved per frame), median ms ratios: "
                  "tracking stage %.2f (%.3f vs %.3f ms), pyramid %.2f, track ms %.2f (%.3f vs %.3f ms); "
                  "thread CPU of the whole frame (incl. detection) %.2f (%.3f vs %.3f ms)\n",
                  v.label.c_str(), quantile(v.t_track, 0.5) / quantile(r.t_track, 0.5), quantile(v.t_track, 0.5),
                  quantile(r.t_track, 0.5), quantile(v.t_pyr, 0.5) / quantile(r.t_pyr, 0.5),
                  quantile(v.t_tracking_total, 0.5) / quantile(r.t_tracking_total, 0.5),
                  quantile(v.t_tracking_total, 0.5), quantile(r.t_tracking_total, 0.5),
                  quantile(v.cpu_frame, 0.5) / quantile(r.cpu_frame, 0.5), quantile(v.cpu_frame, 0.5),
                  quantile(r.cpu_frame, 0.5));
    }
  // Track length counted only up to a track's first wrong step: a tracker that keeps a track
  // sliding off its point (no consistency check) is not credited for the frames after it left.
  std::vector<double> correct_lens;
  double lk_correct = std::nan("");
  for (auto& e : evals) {
    for (const auto& kv : e.truth_of)
      if (kv.second.correct_length > 0) e.correct_lengths.push_back(kv.second.correct_length);
    correct_lens.push_back(e.correct_lengths.empty() ? 0.0 : mean(e.correct_lengths));
    if (e.label == "opencv-lk") lk_correct = correct_lens.back();
  }
  if (!std::isnan(lk_len) && lk_len > 0) {
    std::printf("\ntrack length vs opencv-lk:");
    for (std::size_t i = 0; i < evals.size(); ++i)
      std::printf(" %s %.2fx;", evals[i].label.c_str(), lens[i] / lk_len);
    std::printf("\n");
  }
  std::printf("track length up to the first step off by > %.1f px:", a.outlier_px);
  for (std::size_t i = 0; i < evals.size(); ++i) {
    std::printf(" %s %.2f", evals[i].label.c_str(), correct_lens[i]);
    if (!std::isnan(lk_correct) && lk_correct > 0) std::printf(" (%.2fx opencv-lk)", correct_lens[i] / lk_correct);
    std::printf(";");
  }
  std::printf("\n");
  // Targets of issue 4 for the default frontend.
  for (std::size_t i = 0; i < evals.size(); ++i) {
    auto& e = evals[i];
    if (e.label != "radiometric") continue;
    const double med = quantile(e.errors, 0.5), trk = quantile(e.t_tracking_total, 0.5);
    const double feat = e.frames ? double(e.features) / e.frames : 0.0;
    std::printf("\ntargets (radiometric): tracking %.3f ms <= 2 ms: %s (%.1f features; tracking stage alone %.3f ms, "
                "%.3f ms scaled to 160 features); median error %.3f px <= %.1f px: %s",
                trk, trk <= 2.0 ? "yes" : "NO", feat, quantile(e.t_track, 0.5),
                feat > 0 ? quantile(e.t_track, 0.5) * 160.0 / feat : std::nan(""), med, a.noise_free ? 0.1 : 0.3,
                med <= (a.noise_free ? 0.1 : 0.3) ? "yes" : "NO");
    if (e.nuc_before > 0)
      // Judged on the tracks whose point is still in view after the freeze: a point that left the
      // image (or went behind something) while the frames were frozen cannot be continued.
      std::printf("; NUC survival of the %ld still in view %.1f%% >= 90%%: %s (%.1f%% of all %ld; %.1f%% of the %ld seen in >= 2 frames)",
                  e.nuc_in_view, e.nuc_in_view ? 100.0 * e.nuc_in_view_survived / e.nuc_in_view : std::nan(""),
                  e.nuc_in_view > 0 && e.nuc_in_view_survived >= 0.9 * e.nuc_in_view ? "yes" : "NO",
                  100.0 * e.nuc_survived / e.nuc_before, e.nuc_before,
                  e.nuc_tracked ? 100.0 * e.nuc_tracked_survived / e.nuc_tracked : std::nan(""), e.nuc_tracked);
    if (e.nuc_before > 0 && a.depth_edges) {
      const long off = e.nuc_in_view - e.nuc_on_edge, off_kept = e.nuc_in_view_survived - e.nuc_on_edge_survived;
      std::printf(" (off depth edges: %.1f%% of %ld; on them %.1f%% of %ld)", off ? 100.0 * off_kept / off : std::nan(""),
                  off, e.nuc_on_edge ? 100.0 * e.nuc_on_edge_survived / e.nuc_on_edge : std::nan(""), e.nuc_on_edge);
    }
    if (e.gain_before > 0)
      std::printf("; gain-jump survival %.1f%% >= 90%%: %s", 100.0 * e.gain_survived / e.gain_before,
                  e.gain_survived >= 0.9 * e.gain_before ? "yes" : "NO");
    if (!std::isnan(lk_len) && lk_len > 0)
      std::printf("; track length %.2fx opencv-lk (target >= 1.5x on nuc_storm, low_contrast_hall)", lens[i] / lk_len);
    std::printf("\n");
  }
  return kExitOk;
}

}  // namespace

void addBenchTracking(CLI::App& bench, Registry& reg) {
  auto a = std::make_shared<BenchTrackingArgs>();
  auto* sub = bench.add_subcommand("tracking", "tracking accuracy/robustness/time per frontend on a simulated scenario");
  sub->add_option("--scenario", a->scenario, "simulator scenario (tptio simulate --list)")->capture_default_str();
  sub->add_option("--duration", a->duration, "seconds to simulate")->capture_default_str()->check(CLI::Range(1.0, 600.0));
  sub->add_option("--seed", a->seed, "simulator seed")->capture_default_str();
  sub->add_option("--frontends", a->frontends, "comma-separated frontends; NAME+fpn / NAME-fpn: with / without the fixed-pattern correction")->capture_default_str();
  sub->add_flag("--noise-free", a->noise_free, "no temporal noise and no fixed-pattern noise");
  sub->add_flag("--no-fpn", a->no_fpn, "no fixed-pattern noise (temporal noise kept)");
  sub->add_flag("--no-noise", a->no_noise, "no temporal noise (fixed-pattern noise kept)");
  sub->add_flag("--no-lag", a->no_lag, "no microbolometer lag (a sharp image at the stamp)");
  sub->add_option("--gain-jump", a->gain_jump, "injected global gain change (0.3 = +30%; 0: none)")->capture_default_str();
  sub->add_option("--gain-jump-at", a->gain_jump_at, "time of the gain jump, s (default: middle)");
  sub->add_option("--max-features", a->max_features, "features per frontend")->capture_default_str();
  sub->add_option("--detector", a->detector, "detector of the radiometric frontends")->capture_default_str();
  sub->add_option("--detector-model", a->detector_model, "model file for learned detectors");
  sub->add_option("--outlier-px", a->outlier_px, "error above which a track counts as an outlier")->capture_default_str();
  // Tuning knobs of the radiometric frontends (defaults: FrontendConfig).
  sub->add_option("--fb-threshold", a->frontend.fb_threshold_px, "forward-backward threshold, px")->capture_default_str();
  sub->add_option("--anchor", a->frontend.anchor_templates, "drift correction against each track's anchor template (1/0)")->capture_default_str();
  sub->add_option("--anchor-max-correction", a->frontend.anchor_max_correction_px, "... kept within this distance, px")->capture_default_str();
  sub->add_flag("--no-fb", a->no_fb, "no forward-backward check");
  sub->add_option("--cooldown", a->frontend.cooldown_frames, "frames without detections where a young track failed")
      ->capture_default_str();
  sub->add_option("--cooldown-age", a->frontend.cooldown_max_age, "young = seen in at most this many frames")
      ->capture_default_str();
  sub->add_option("--cooldown-min-tracks", a->frontend.cooldown_min_tracks, "cool-down only while the frame has at least this many tracks")
      ->capture_default_str();
  sub->add_flag("--no-retry", a->no_retry, "no second attempt from the neighbours' flow");
  sub->add_flag("--no-prior-shape", a->no_prior_shape,
                "the gyro prior gives each patch its in-plane angle only, not the local Jacobian of the rotation's homography");
  sub->add_flag("--no-retry-shape", a->no_retry_shape, "the second attempt does not shape the patch by its neighbours' local affine change");
  sub->add_option("--retry-min-offset", a->frontend.retry_min_offset_px, "second attempt when the neighbours' residual is at least this, px")
      ->capture_default_str();
  sub->add_flag("--depth-edges", a->depth_edges, "diagnostics: share of lost/kept tracks on depth discontinuities");
  sub->add_flag("--compare-reference", a->compare_reference,
                "also run radiometric on the scalar reference kernels (same tracks up to rounding; speed ratio in-process)");
  sub->add_flag("--per-frame", a->per_frame, "one line per frame and frontend: tracked, new, lost by reason");
  sub->add_flag("--no-defect-filter", a->no_defects, "no defective-pixel correction");
  auto& fpn = a->frontend.fpn_correction;
  sub->add_option("--fpn-gate", fpn.gate_sigmas, "fixed-pattern correction: update gate, noise sigmas (0: off)")->capture_default_str();
  sub->add_option("--fpn-confidence", fpn.confidence_frames, "fixed-pattern correction: confidence frames")->capture_default_str();
  sub->add_option("--fpn-tau", fpn.time_constant_frames, "fixed-pattern correction: time constant, frames")->capture_default_str();
  sub->add_option("--fpn-radius", fpn.highpass_radius, "fixed-pattern correction: high-pass box half-width, px")->capture_default_str();
  sub->add_option("--min-zncc", a->frontend.klt.min_zncc, "ZNCC threshold")->capture_default_str();
  sub->add_option("--max-final-step", a->frontend.klt.max_final_step, "convergence test at the finest level (0; 1 for weak patches, --coarse-finish-std), px of that level")
      ->capture_default_str();
  sub->add_option("--klt-levels", a->frontend.klt.levels, "pyramid levels")->capture_default_str();
  sub->add_option("--coarse-finish-std", a->frontend.klt.coarse_finish_std_px,
                  "patches whose level-0 std under the noise exceeds this (px) end at level 1 (0: off)")
      ->capture_default_str();
  sub->add_option("--klt-iterations", a->frontend.klt.max_iterations, "GN iterations per level")->capture_default_str();
  sub->add_option("--step-tolerance", a->frontend.klt.step_tolerance, "converged when an update moves less, px of the finest level")
      ->capture_default_str();
  sub->add_option("--coarse-step-tolerance", a->frontend.klt.coarse_step_tolerance,
                  "the same at the coarser levels, px of that level")
      ->capture_default_str();
  sub->add_option("--fb-levels", a->frontend.fb_levels, "levels of the backward pass (0: all)")->capture_default_str();
  sub->add_option("--threads", a->frontend.threads, "threads of the radiometric frontends (FrontendConfig::threads)")->capture_default_str();
  sub->add_option("--max-detection-std", a->frontend.max_detection_std_px, "new detections need a predicted localization std below this, px (0: off)")->capture_default_str();
  sub->add_flag("--delay-truth", a->delay_truth,
                 "ground truth from the pose tau before each exposure (SimFrame::T_w_c_seen; before session 19) instead of the "
                 "centre of the lag smear (exact for uniform image motion only)");
  sub->add_flag("--presmooth", a->presmooth, "radiometric: 3x3 binomial on pyramid level 0 in every frame");
  sub->add_flag("--no-presmooth", a->no_presmooth, "radiometric: no 3x3 binomial on pyramid level 0 (by default: after weak-texture frames)");
  sub->add_option("--gate-min-features", a->frontend.detection_gate_min_features, "with --max-detection-std: refused detections fill the frame up to this many features")->capture_default_str();
  sub->add_option("--coarse-finish-max-strong", a->frontend.coarse_finish_max_strong, "with --coarse-finish-std: only while fewer tracks than this are localized within it")->capture_default_str();
  sub->add_option("--detector-threshold", a->frontend.detector_threshold, "minimum detector score of a new detection (0: the detector's default)")->capture_default_str();
  sub->add_option("--pattern", a->pattern, "disc52, square9, square11")->capture_default_str();
  sub->add_option("--pattern-spacing", a->frontend.klt.pattern_spacing, "sample spacing, px")->capture_default_str();
  sub->add_option("--sparse-from-level", a->frontend.klt.sparse_from_level,
                  "levels from this one up sample every other row and column of the pattern (0: off)")
      ->capture_default_str();
  sub->add_option("--ransac-px", a->frontend.ransac_threshold_px, "epipolar threshold, px")->capture_default_str();
  sub->add_option("--min-track-distance", a->frontend.min_track_distance, "merge distance, px")->capture_default_str();
  reg.push_back({sub, [a] { return runBenchTracking(*a); }});
}

}  // namespace tptio::app
