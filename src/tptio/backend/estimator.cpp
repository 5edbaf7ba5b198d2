#include "tptio/backend/estimator.h"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <unordered_map>

#include "tptio/core/stopwatch.h"
#include "tptio/core/log.h"

namespace tptio::backend {

const char* toString(EstimatorStatus s) {
  return s == EstimatorStatus::Tracking ? "tracking" : "initializing";
}

namespace {
constexpr double kMaxImuFactorDt = 10.0;  // s; longer IMU factors are not trusted
/// A stamp in seconds with millisecond digits, for the log (the stream's default gives 1.6e+09).
std::string stampText(Timestamp t) {
  char buf[32];
  std::snprintf(buf, sizeof buf, "%.3f", toSeconds(t));
  return buf;
}
}  // namespace

Estimator::Estimator(const EstimatorConfig& config, const CameraModel& camera, const SE3& T_c_i)
    : cfg_(config), camera_(camera), T_i_c_(T_c_i.inverse()) {
  if (cfg_.window_size < 2) cfg_.window_size = 2;
  focal_ = 0.5 * (camera.fx() + camera.fy());
  if (!(focal_ > 0.0)) focal_ = 460.0;
  g_w_ = Vec3(0, 0, -cfg_.gravity);
  if (cfg_.init_window_size < cfg_.window_size) cfg_.init_window_size = cfg_.window_size;
  para_pose_.resize(cfg_.init_window_size + 1);
  para_sb_.resize(cfg_.init_window_size + 1);
  poseToArray(T_i_c_.t, T_i_c_.q, para_ex_.data());
}

SE3 Estimator::extrinsic() const { return SE3(arrayQuat(para_ex_.data()), arrayPosition(para_ex_.data())); }

Vec3 Estimator::gyroBias() const {
  if (!initialized_ || frames_.empty()) return bg_hint_;
  return frames_.back().Bg;
}

NavState Estimator::stateOf(const Frame& f) const {
  NavState s;
  s.t = f.t;
  s.T_w_b = SE3(f.Q, f.P);
  s.v_w = f.V;
  s.bias_accel = f.Ba;
  s.bias_gyro = f.Bg;
  return s;
}

NavState Estimator::latestState() const {
  if (frames_.empty()) return NavState{};
  return stateOf(frames_.back());
}

ceres::LossFunction* Estimator::makeLoss() const {
  const double scale = cfg_.robust_scale * residual_scale_;
  if (cfg_.robust_loss == "huber") return new ceres::HuberLoss(scale);
  if (cfg_.robust_loss == "cauchy") return new ceres::CauchyLoss(scale);
  return nullptr;
}

// ------------------------------------------------------------------------------------ IMU
void Estimator::addImu(const ImuSample& s) {
  const Timestamp last = !imu_queue_.empty() ? imu_queue_.back().t : (have_imu_ ? last_imu_.t : INT64_MIN);
  if (s.t <= last) return;  // out of order or duplicate: ignored
  imu_queue_.push_back(s);
  imu_history_.push_back(s);
  while (!imu_history_.empty() && imu_history_.front().t < s.t - fromSeconds(3.0)) imu_history_.pop_front();
  if (!have_imu_) {
    last_imu_ = s;
    have_imu_ = true;
  }
}

void Estimator::consumeImu(Timestamp t) {
  while (!imu_queue_.empty() && imu_queue_.front().t <= t) {
    const ImuSample s = imu_queue_.front();
    imu_queue_.pop_front();
    if (pending_ && s.t > pending_->endTime()) pending_->push(s);
    last_imu_ = s;
  }
  if (last_imu_.t < t) {
    ImuSample at;
    if (!imu_queue_.empty()) {
      at = interpolateImu(last_imu_, imu_queue_.front(), t);
    } else {  // IMU not yet at the frame time: hold the last reading
      at = last_imu_;
      at.t = t;
    }
    if (pending_) pending_->push(at);
    last_imu_ = at;
  }
}

// ------------------------------------------------------------------------------------ frames
void Estimator::insertFrame(const FrameFeatures& frame, double td) {
  Frame f;
  f.t = frame.t;
  f.visual = true;
  f.td = td;
  if (!frames_.empty()) {
    const Frame& p = frames_.back();
    f.Ba = p.Ba;
    f.Bg = p.Bg;
    f.pre = std::move(pending_);
    f.pre->predict(p.P, p.Q, p.V, p.Ba, p.Bg, g_w_, &f.P, &f.Q, &f.V);
  } else {
    f.Bg = bg_hint_;
  }
  const Timestamp t_prev = frames_.empty() ? frame.t : frames_.back().t;
  // Image velocities at the state time from the gyro (last_imu_ is the sample at frame.t): the
  // backward difference of the tracked positions is the velocity of half a frame earlier, which
  // under fast changing rotation biases the time-offset correction and its estimate.
  FrameMotion motion;
  if (cfg_.gyro_feature_velocity) {
    const Quat q_i_c = extrinsic().q;
    motion.omega_c = q_i_c.conjugate() * (last_imu_.gyro - f.Bg);
    if (f.pre) motion.R_c_cprev = (q_i_c.conjugate() * f.pre->gamma().conjugate() * q_i_c).toRotationMatrix();
  }
  frames_.push_back(std::move(f));
  pending_ = std::make_unique<Preintegration>(last_imu_, frames_.back().Ba, frames_.back().Bg, cfg_.imu_noise);
  features_.addFrame(static_cast<int>(frames_.size()) - 1, frame.t, t_prev, frame,
                     cfg_.gyro_feature_velocity ? &motion : nullptr);
}

FrameResult Estimator::addFrame(const FrameFeatures& input) {
  // The state time: the image stamp moved by the current offset estimate (0 until initialized,
  // when there is no estimate yet), never before the previous state.
  if (input.t <= last_input_t_) {  // out of order or duplicate: ignored
    FrameResult r;
    r.state.t = input.t;
    return r;
  }
  last_input_t_ = input.t;
  double td = 0.0;
  if (cfg_.estimate_time_offset && initialized_ && std::isfinite(td_[0]) &&
      std::abs(td_[0]) > cfg_.offset_state_threshold_s) td = std::clamp(td_[0], -0.2, 0.2);
  if (td == 0.0) return processFrame(input, 0.0);
  FrameFeatures frame = input;
  frame.t = input.t + fromSeconds(td);
  // A positive offset would need IMU beyond what has been fed (up to the image stamp): go only as
  // far as the IMU reaches; the factors correct the rest (they use the shift actually applied).
  const Timestamp imu_end = !imu_queue_.empty() ? imu_queue_.back().t : (have_imu_ ? last_imu_.t : input.t);
  if (frame.t > input.t) frame.t = std::max(input.t, std::min(frame.t, imu_end));
  if (!frames_.empty() && frame.t <= frames_.back().t) frame.t = frames_.back().t + 1;
  return processFrame(frame, toSeconds(frame.t - input.t));
}

FrameResult Estimator::processFrame(const FrameFeatures& frame, double td) {
  FrameResult r;
  r.state.t = frame.t;
  if (!have_imu_) return r;  // nothing to integrate yet
  if (!frames_.empty() && frame.t <= frames_.back().t) return r;
  if (pending_ && frame.t <= pending_->endTime() && pending_->samples().size() > 1) return r;
  const bool visual = !frame.frozen && !frame.features.empty();

  if (frames_.empty()) {
    pending_.reset();
    consumeImu(frame.t);
    if (!visual) return r;
    insertFrame(frame, td);
    std::string why;
    if (tryStaticInit(&why)) {
      initialized_ = true;
      ++init_count_;
      r.initialized_now = true;
      r.valid = true;
      r.state = stateOf(frames_.back());
      last_output_ = r.state;
      have_last_output_ = true;
      last_visual_t_ = frame.t;
    }
    return r;
  }
  consumeImu(frame.t);

  if (!visual) {
    if (!initialized_) return r;
    const Frame& b = frames_.back();
    Vec3 P, V;
    Quat Q;
    pending_->predict(b.P, b.Q, b.V, b.Ba, b.Bg, g_w_, &P, &Q, &V);
    r.valid = true;
    r.imu_only = true;
    r.state.T_w_b = SE3(Q, P);
    r.state.v_w = V;
    r.state.bias_accel = b.Ba;
    r.state.bias_gyro = b.Bg;
    if (toSeconds(frame.t - last_visual_t_) > cfg_.max_imu_only_s) {
      reset("visual outage longer than " + std::to_string(cfg_.max_imu_only_s) + " s");
      r.reset = true;
      r.valid = false;
      return r;
    }
    last_output_ = r.state;
    have_last_output_ = true;
    return r;
  }

  insertFrame(frame, td);
  const int n = static_cast<int>(frames_.size());
  // Keyframe decision on the second-newest frame (VINS): enough parallax against the third
  // newest, or too few continued tracks in the newest.
  Margin margin = Margin::Old;
  if (n >= 3) {
    int continued = 0;
    for (const auto& f : frame.features) {
      auto it = features_.tracks().find(f.id);
      if (it != features_.tracks().end() && it->second.obs.size() > 1) ++continued;
    }
    int cnt = 0;
    const double par = features_.parallax(n - 3, n - 2, &cnt) * kParallaxFocal;
    // The second-newest frame's tracks (outliers left out, as in parallax()), counted only when
    // a rule needs them: a pass over all tracks per frame.
    const bool few_absolute = continued < cfg_.keyframe_min_tracks;
    int candidate = 0;
    if (few_absolute || cfg_.keyframe_min_covisible_ratio > 0.0)
      for (const auto& [id, tr] : features_.tracks())
        if (!tr.outlier && tr.at(n - 2)) ++candidate;
    // ... few continued, and also few against the second-newest frame's features
    const bool few_continued = few_absolute && continued < cfg_.keyframe_min_track_ratio * candidate;
    // cnt of them were also seen in the last keyframe (slot n - 3)
    const bool view_changed = cfg_.keyframe_min_covisible_ratio > 0.0 && candidate > 0 &&
                              cnt < cfg_.keyframe_min_covisible_ratio * candidate;
    const bool keyframe = few_continued || view_changed || cnt == 0 || par >= cfg_.keyframe_parallax_px;
    margin = keyframe ? Margin::Old : Margin::SecondNew;
  }
  r.keyframe = margin == Margin::Old;

  if (!initialized_) {
    std::string why;
    if (tryInitialize(&why)) {
      initialized_ = true;
      ++init_count_;
      r.initialized_now = true;
    } else {
      TPTIO_LOG(Debug) << "estimator: no initialization at t=" << stampText(frame.t) << ": " << why;
      if (n == cfg_.init_window_size + 1) slideWithoutPrior(margin);
      return r;
    }
  }
  const bool full = static_cast<int>(frames_.size()) >= cfg_.window_size + 1;

  reintegrateIfBiasMoved();
  rejectPinnedTracks();
  triangulateTracks();
  const bool jump_test = cfg_.accel_bias_jump_test && frames_.size() >= 3 && frames_.back().pre &&
                         frames_.back().pre->accelBiasJumpSigma() < cfg_.accel_bias_jump_sigma;
  WindowSnapshot before;
  if (jump_test) before = snapshotWindow();
  optimize(&r);
  if (jump_test) testAccelBiasJump(frame.t, before, &r);
  const int outliers = removeOutliers();
  r.outliers_removed = outliers;
  if (outliers >= cfg_.min_outliers_to_resolve && cfg_.resolve_after_outliers) {
    FrameResult r2;
    optimize(&r2);
    r.solve_ms += r2.solve_ms;
    r.solver_iterations += r2.solver_iterations;
    r.solves += r2.solves;
    r.features_used = r2.features_used;
  }
  std::string why;
  if (detectFailure(&why)) {
    reset(why);
    r.reset = true;
    r.valid = false;
    return r;
  }
  r.valid = true;
  r.state = stateOf(frames_.back());
  r.state.t = frame.t;
  last_output_ = r.state;
  have_last_output_ = true;
  last_visual_t_ = frame.t;
  if (cfg_.max_accel_bias_change > 0.0) {
    ba_history_.emplace_back(frame.t, frames_.back().Ba);
    const Timestamp horizon = frame.t - fromSeconds(cfg_.accel_bias_change_window_s);
    while (ba_history_.size() > 2 && ba_history_[1].first <= horizon) ba_history_.pop_front();
  }
  // (frames_ may have shrunk: a static initialization at this frame keeps only the newest)
  if (full || (frames_.size() >= 3 && margin == Margin::SecondNew && cfg_.drop_non_keyframes_while_filling)) {
    const auto t0 = std::chrono::steady_clock::now();
    marginalizeAndSlide(margin, &r);
    // A dynamic initialization over a longer window (init_window_size): its oldest frames go
    // into the prior, which keeps what they say about the scale.
    while (static_cast<int>(frames_.size()) > cfg_.window_size + 1) marginalizeAndSlide(Margin::Old, &r);
    r.marginalization_ms = msSince(t0);
  }
  pending_->repropagate(frames_.back().Ba, frames_.back().Bg);
  return r;
}

// ------------------------------------------------------------------------------------ init
bool Estimator::tryInitialize(std::string* why) {
  if (tryStaticInit(why)) return true;
  if (static_cast<int>(frames_.size()) != cfg_.init_window_size + 1) return false;
  // Both reasons: a standing start that fails the static test (features that move) is otherwise
  // reported only as the dynamic attempt's "not enough parallax".
  std::string dynamic_why;
  if (tryDynamicInit(&dynamic_why)) return true;
  *why = "static: " + *why + "; dynamic: " + dynamic_why;
  return false;
}

bool Estimator::tryStaticInit(std::string* why) {
  const StationarityResult st =
      detectStationary(imu_history_, frames_.back().t, cfg_.static_window_s, cfg_.static_max_accel_std,
                       cfg_.static_max_gyro_std, cfg_.gravity);
  if (!st.stationary) {
    *why = "not stationary";
    return false;
  }
  const int n = static_cast<int>(frames_.size());
  if (n >= 2) {
    int cnt = 0;
    const double flow = features_.parallax(0, n - 1, &cnt) * kParallaxFocal;
    if (cnt > 0 && flow > cfg_.static_max_flow_px) {
      *why = "IMU still but features move";
      return false;
    }
  }
  // Keep only the newest frame: it is the origin of the world.
  if (n > 1) {
    std::vector<Frame> keep;
    keep.push_back(std::move(frames_.back()));
    frames_ = std::move(keep);
    features_.keepFrom(n - 1);
  }
  Frame& f = frames_.back();
  f.pre.reset();
  f.P.setZero();
  f.V.setZero();
  f.Q = gravityAlignedRotation(st.mean_accel);
  f.Bg = st.mean_gyro;
  // At rest the accelerometer reads g "up" plus its bias: the bias along gravity is the mean
  // reading's excess over the known magnitude (as OpenVINS' static initializer); across it the
  // bias is inseparable from the tilt and stays zero.
  f.Ba = cfg_.static_init_accel_bias ? staticAccelBias(st.mean_accel, cfg_.gravity) : Vec3::Zero();
  for (auto& [id, tr] : features_.tracks()) tr.inv_depth = -1.0;
  pending_->repropagate(f.Ba, f.Bg);
  reanchorAfterReset();
  StatePriorSigmas prior = cfg_.static_init_prior;
  if (cfg_.static_gyro_bias_from_window && st.samples > 1)
    prior.gyro_bias = std::clamp(st.gyro_std / std::sqrt(static_cast<double>(st.samples)),
                                 std::min(cfg_.static_gyro_bias_sigma_min, prior.gyro_bias), prior.gyro_bias);
  setInitialPrior(prior);
  TPTIO_LOG(Info) << "estimator: static initialization at t=" << stampText(f.t) << " s (accel std "
                  << st.accel_std << " m/s^2, gyro bias " << f.Bg.transpose() << " rad/s, sigma "
                  << prior.gyro_bias << ")";
  return true;
}

bool Estimator::tryDynamicInit(std::string* why) {
  const int n = static_cast<int>(frames_.size());
  std::vector<Mat3> R_b0_bk(n, Mat3::Identity());
  std::vector<const Preintegration*> pres(n, nullptr);
  for (int k = 1; k < n; ++k) {
    pres[k] = frames_[k].pre.get();
    R_b0_bk[k] = R_b0_bk[k - 1] * frames_[k].pre->correctedGamma(bg_hint_).toRotationMatrix();
  }
  SfmOptions opt;
  opt.min_parallax = cfg_.init_min_parallax_px / kParallaxFocal;
  opt.min_tracks = cfg_.init_min_tracks;
  opt.ransac_threshold = 3.0 * cfg_.pixel_sigma / focal_;
  opt.reproj_threshold = 3.0 * cfg_.pixel_sigma / focal_;
  SfmResult sfm;
  if (!solveSfm(features_, n, R_b0_bk, T_i_c_, opt, &sfm, why)) return false;
  AlignmentResult al;
  if (!(cfg_.init_bearing_alignment
            ? alignWithBearings(pres, sfm, features_, T_i_c_, cfg_.gravity, bg_hint_, &al, why)
            : alignVisualInertial(pres, sfm, T_i_c_, cfg_.gravity, bg_hint_, &al, why)))
    return false;
  if (cfg_.init_max_scale_rel_std > 0.0 && !(al.scale_rel_std <= cfg_.init_max_scale_rel_std)) {
    *why = "scale not determined by the window's accelerations (relative std " + std::to_string(al.scale_rel_std) + ")";
    return false;
  }
  // What the attempt changes, restored when the refinement refuses (no stale state).
  // Only the refinement can refuse after the frames are overwritten: save only then (a moving
  // start tries this every frame until it initializes).
  const bool refine = cfg_.init_refine_iterations > 0;
  std::vector<SavedState> saved;
  FeatureTable saved_features;
  const double saved_td = td_[0];
  if (refine) {
    saved = saveStates();
    saved_features = features_;
  }
  for (int k = 0; k < n; ++k) {
    Frame& f = frames_[k];
    f.Q = al.q_w_b[k];
    f.P = al.p_w_b[k];
    f.V = al.v_w[k];
    f.Bg = al.bg;
    f.Ba.setZero();
    if (f.pre) f.pre->repropagate(f.Ba, al.bg);
  }
  pending_->repropagate(Vec3::Zero(), al.bg);
  for (auto& [id, tr] : features_.tracks()) {
    tr.inv_depth = -1.0;
    tr.outlier = false;
  }
  double scale = al.scale;
  if (refine) {
    auto pathLength = [&] {
      double len = 0.0;
      for (int k = 1; k < n; ++k) len += (frames_[k].P - frames_[k - 1].P).norm();
      return len;
    };
    const double len_aligned = pathLength();
    if (!refineDynamicInit(why)) {
      restoreStates(saved);
      for (Frame& f : frames_)
        if (f.pre) f.pre->repropagate(f.Ba, f.Bg);
      pending_->repropagate(frames_.back().Ba, frames_.back().Bg);
      features_ = saved_features;
      td_[0] = saved_td;
      prior_.reset();
      return false;
    }
    if (len_aligned > 0.0) scale *= pathLength() / len_aligned;
    TPTIO_LOG(Debug) << "estimator: dynamic initialization refined the alignment's scale by "
                     << (len_aligned > 0.0 ? pathLength() / len_aligned : 1.0);
  }
  reanchorAfterReset();
  setInitialPrior(cfg_.dynamic_init_prior);
  dynamic_init_t_ = frames_.back().t;
  TPTIO_LOG(Info) << "estimator: dynamic initialization at t=" << stampText(frames_.back().t)
                  << " s (scale " << scale << ", relative std " << al.scale_rel_std << ", gyro bias "
                  << frames_.back().Bg.transpose() << ", "
                  << sfm.points_l.size() << " points)";
  return true;
}

bool Estimator::refineDynamicInit(std::string* why) {
  // Gauge (position, yaw of frame 0) and the bias prior; tilt and velocity are left to the data.
  StatePriorSigmas sig = cfg_.dynamic_init_prior;
  sig.tilt = 1.0;
  sig.velocity = 100.0;
  setInitialPrior(sig);
  refine_iterations_ = cfg_.init_refine_iterations;
  for (int pass = 0; pass < 3; ++pass) {
    triangulateTracks();
    FrameResult r;
    optimize(&r);
    if (solver_failed_) break;
    if (removeOutliers() < cfg_.min_outliers_to_resolve) break;
  }
  refine_iterations_ = 0;
  if (solver_failed_) {
    *why = "refinement: solver failed";
    return false;
  }
  for (const Frame& f : frames_) {
    if (!f.P.allFinite() || !f.V.allFinite() || !f.Q.coeffs().allFinite() || !f.Ba.allFinite() || !f.Bg.allFinite()) {
      *why = "refinement: non-finite state";
      return false;
    }
    if (f.Ba.norm() > cfg_.max_accel_bias || f.Bg.norm() > cfg_.max_gyro_bias || f.V.norm() > cfg_.max_speed) {
      *why = "refinement: implausible bias or speed";
      return false;
    }
  }
  return true;
}

void Estimator::reanchorAfterReset() {
  if (!reanchor_ || !have_last_output_ || frames_.empty()) return;
  reanchor_ = false;
  // Continue from the last output (position and yaw) so the trajectory stays continuous.
  const Frame& f0 = frames_.front();
  const double dt = toSeconds(f0.t - last_output_.t);
  const Vec3 p_target = last_output_.T_w_b.t + last_output_.v_w * std::max(0.0, dt);
  const double dyaw = yawOf(last_output_.T_w_b.R()) - yawOf(f0.Q.toRotationMatrix());
  const Quat Rz(Eigen::AngleAxisd(dyaw, Vec3::UnitZ()));
  const Vec3 p0 = f0.P;
  for (auto& f : frames_) {
    f.P = Rz * (f.P - p0) + p_target;
    f.V = Rz * f.V;
    f.Q = (Rz * f.Q).normalized();
  }
}

void Estimator::setInitialPrior(const StatePriorSigmas& sigmas) {
  toParams();
  auto info = std::make_shared<MarginalizationInfo>();
  ResidualBlockInfo rb;
  rb.cost = std::make_shared<StatePriorFactor>(para_pose_[0].data(), para_sb_[0].data(), sigmas);
  rb.blocks = {para_pose_[0].data(), para_sb_[0].data()};
  info->add(rb);
  if (cfg_.estimate_time_offset && cfg_.time_offset_prior_sigma > 0.0) {
    ResidualBlockInfo td;
    td.cost = std::make_shared<ScalarPriorFactor>(td_[0], cfg_.time_offset_prior_sigma);
    td.blocks = {td_.data()};
    info->add(td);
  }
  if (info->marginalize())
    prior_ = info;
  else
    prior_.reset();
}

void Estimator::reset(const std::string& why) {
  ++reset_count_;
  TPTIO_LOG(Warn) << "estimator: failure at t=" << (frames_.empty() ? std::string("?") : stampText(frames_.back().t))
                  << " s (" << why << "): reset #" << reset_count_ << ", re-initializing";
  const Vec3 bg = frames_.empty() ? Vec3::Zero() : frames_.back().Bg;
  bg_hint_ = (bg.allFinite() && bg.norm() < cfg_.max_gyro_bias) ? bg : Vec3::Zero();
  frames_.clear();
  features_.clear();
  prior_.reset();
  pending_.reset();
  para_depth_.clear();
  depth_values_.clear();
  initialized_ = false;
  dynamic_init_t_ = -1;
  reanchor_ = have_last_output_;
  ba_history_.clear();
  residual_scale_ = 1.0;
}

// ------------------------------------------------------------------------------------ solve
CameraPoses Estimator::cameraPoses() const {
  CameraPoses c;
  const Mat3 R_ic = T_i_c_.R();
  for (const auto& f : frames_) {
    c.R_w_c.push_back(f.Q.toRotationMatrix() * R_ic);
    c.p_w_c.push_back(f.P + f.Q * T_i_c_.t);
  }
  return c;
}

void Estimator::triangulateTracks() {
  const CameraPoses cam = cameraPoses();
  const double min_angle = cfg_.min_triangulation_angle_deg * M_PI / 180.0;
  const double min_turn = cfg_.low_parallax_min_rotation_deg * M_PI / 180.0;
  std::vector<FeatureTrack*> low_parallax;  // without the parallax, seen while the camera turned
  for (auto& [id, tr] : features_.tracks()) {
    if (tr.inv_depth <= 0.0) tr.assumed_inv_depth = 0.0;
    if (tr.outlier || tr.inv_depth > 0.0 || tr.obs.size() < 2) continue;
    std::vector<Mat3> R;
    std::vector<Vec3> p;
    std::vector<Vec2> xy;
    for (const auto& o : tr.obs) {
      R.push_back(cam.R_w_c[o.slot]);
      p.push_back(cam.p_w_c[o.slot]);
      xy.push_back(o.xy);
    }
    if (maxRayAngle(R, xy) < min_angle) {
      if (min_turn > 0.0) {
        double turn = 0.0;
        for (size_t k = 1; k < R.size(); ++k) turn = std::max(turn, Eigen::AngleAxisd(R[0].transpose() * R[k]).angle());
        if (turn >= min_turn) low_parallax.push_back(&tr);
      }
      continue;
    }
    Vec3 X;
    if (!triangulate(R, p, xy, &X, 0.0)) continue;  // the parallax is tested above
    const int a = tr.anchor();
    const double z = (cam.R_w_c[a].transpose() * (X - cam.p_w_c[a])).z();
    if (z >= cfg_.min_depth && z <= cfg_.max_depth) tr.inv_depth = 1.0 / z;
  }
  if (low_parallax.empty()) return;
  std::vector<double> known;
  for (const auto& [id, tr] : features_.tracks())
    if (!tr.outlier && tr.inv_depth > 0.0 && !(tr.assumed_inv_depth > 0.0)) known.push_back(tr.inv_depth);
  // The assumed inverse depth: the median of the triangulated ones, else the configured depth's.
  double assumed = 1.0 / cfg_.low_parallax_depth_m;
  if (known.size() >= 5) {
    std::nth_element(known.begin(), known.begin() + static_cast<long>(known.size() / 2), known.end());
    assumed = known[known.size() / 2];
  }
  for (FeatureTrack* tr : low_parallax) tr->inv_depth = tr->assumed_inv_depth = assumed;
}

ScalarPriorFactor* Estimator::newAssumedDepthPrior(const FeatureTrack& tr) const {
  if (!(tr.assumed_inv_depth > 0.0) || !(cfg_.low_parallax_depth_sigma > 0.0)) return nullptr;
  return new ScalarPriorFactor(tr.assumed_inv_depth, cfg_.low_parallax_depth_sigma * tr.assumed_inv_depth);
}

int Estimator::rejectPinnedTracks() {
  if (!(cfg_.pinned_max_motion_px > 0.0) || !(cfg_.pinned_min_rotation_px > 0.0)) return 0;
  const CameraPoses cam = cameraPoses();
  const double still = cfg_.pinned_max_motion_px / focal_;
  const double turn = cfg_.pinned_min_rotation_px / focal_;
  int rejected = 0;
  for (auto& [id, tr] : features_.tracks()) {
    if (tr.outlier || tr.obs.size() < 2) continue;
    const auto& a = tr.obs.front();
    const Vec3 bearing_w = cam.R_w_c[a.slot] * Vec3(a.xy.x(), a.xy.y(), 1.0);
    bool moved = false;
    double rotation_flow = 0.0;  // largest displacement of a point at infinity, normalized units
    for (size_t j = 1; j < tr.obs.size() && !moved; ++j) {
      const auto& o = tr.obs[j];
      moved = (o.xy - a.xy).norm() > still;
      const Vec3 m = cam.R_w_c[o.slot].transpose() * bearing_w;
      if (m.z() > 1e-6) rotation_flow = std::max(rotation_flow, (m.head<2>() / m.z() - a.xy).norm());
    }
    if (moved || rotation_flow <= turn) continue;
    tr.outlier = true;
    tr.inv_depth = -1.0;
    ++rejected;
  }
  return rejected;
}

void Estimator::reintegrateIfBiasMoved() {
  for (size_t k = 1; k < frames_.size(); ++k) {
    Preintegration* pre = frames_[k].pre.get();
    const Frame& i = frames_[k - 1];
    if ((i.Ba - pre->linearizedBa()).norm() > cfg_.reintegrate_accel_bias ||
        (i.Bg - pre->linearizedBg()).norm() > cfg_.reintegrate_gyro_bias)
      pre->repropagate(i.Ba, i.Bg);
  }
}

void Estimator::toParams() {
  for (size_t k = 0; k < frames_.size(); ++k) {
    const Frame& f = frames_[k];
    poseToArray(f.P, f.Q, para_pose_[k].data());
    auto& sb = para_sb_[k];
    for (int i = 0; i < 3; ++i) {
      sb[i] = f.V[i];
      sb[3 + i] = f.Ba[i];
      sb[6 + i] = f.Bg[i];
    }
  }
}

void Estimator::fromParams() {
  for (size_t k = 0; k < frames_.size(); ++k) {
    Frame& f = frames_[k];
    f.P = arrayPosition(para_pose_[k].data());
    f.Q = arrayQuat(para_pose_[k].data());
    const auto& sb = para_sb_[k];
    f.V = Vec3(sb[0], sb[1], sb[2]);
    f.Ba = Vec3(sb[3], sb[4], sb[5]);
    f.Bg = Vec3(sb[6], sb[7], sb[8]);
  }
}

void Estimator::optimize(FrameResult* r) {
  const auto t0 = std::chrono::steady_clock::now();
  const int n = static_cast<int>(frames_.size());
  const Vec3 P0_before = frames_[0].P;
  const double yaw0_before = yawOf(frames_[0].Q.toRotationMatrix());
  toParams();

  ceres::Problem::Options po;
  po.loss_function_ownership = ceres::TAKE_OWNERSHIP;
  po.manifold_ownership = ceres::TAKE_OWNERSHIP;
  ceres::Problem problem(po);
  auto* pose_manifold = new PoseManifold;
  for (int k = 0; k < n; ++k) {
    problem.AddParameterBlock(para_pose_[k].data(), kPoseSize, pose_manifold);
    problem.AddParameterBlock(para_sb_[k].data(), kSpeedBiasSize);
  }
  problem.AddParameterBlock(para_ex_.data(), kPoseSize, pose_manifold);
  problem.AddParameterBlock(td_.data(), 1);
  if (!cfg_.estimate_extrinsic) problem.SetParameterBlockConstant(para_ex_.data());
  if (!cfg_.estimate_time_offset) problem.SetParameterBlockConstant(td_.data());
  if (prior_) problem.AddResidualBlock(new MarginalizationFactor(prior_), nullptr, prior_->keptBlocks());
  for (int k = 1; k < n; ++k) {
    if (frames_[k].pre->dt() > kMaxImuFactorDt) continue;
    problem.AddResidualBlock(new ImuFactor(frames_[k].pre.get(), g_w_), nullptr, para_pose_[k - 1].data(),
                             para_sb_[k - 1].data(), para_pose_[k].data(), para_sb_[k].data());
  }
  // Tracks: longest first, at most max_features.
  std::vector<FeatureTrack*> use;
  for (auto& [id, tr] : features_.tracks())
    if (!tr.outlier && tr.inv_depth > 0.0 && static_cast<int>(tr.obs.size()) >= cfg_.min_track_observations)
      use.push_back(&tr);
  std::stable_sort(use.begin(), use.end(),
                   [](const FeatureTrack* a, const FeatureTrack* b) { return a->obs.size() > b->obs.size(); });
  if (static_cast<int>(use.size()) > cfg_.max_features) use.resize(cfg_.max_features);
  para_depth_.clear();
  depth_values_.assign(use.size(), 0.0);  // sized once: the addresses stay valid until the next solve
  ceres::LossFunction* loss = makeLoss();
  for (FeatureTrack* tr : use) {
    const std::size_t slot = para_depth_.size();
    para_depth_[tr->id] = slot;
    double* depth = &depth_values_[slot];
    *depth = tr->inv_depth;
    const auto& a = tr->obs.front();
    if (auto* prior = newAssumedDepthPrior(*tr)) problem.AddResidualBlock(prior, nullptr, depth);
    for (size_t j = 1; j < tr->obs.size(); ++j) {
      const auto& o = tr->obs[j];
      problem.AddResidualBlock(new ReprojectionFactor(a.xy, o.xy, a.vel, o.vel, 1.0 / observationSigma(a.vel, o.vel),
                                                      frames_[a.slot].td,
                                                      frames_[o.slot].td),
                               loss,
                               para_pose_[a.slot].data(), para_pose_[o.slot].data(), para_ex_.data(), depth,
                               td_.data());
    }
  }
  if (loss && use.empty()) delete loss;
  r->features_used = static_cast<int>(use.size());
  if (cfg_.estimate_time_offset && static_cast<int>(use.size()) < cfg_.time_offset_min_features)
    problem.SetParameterBlockConstant(td_.data());

  ceres::Solver::Options so;
  so.linear_solver_type = ceres::DENSE_SCHUR;
  // The initialization's refinement (refine_iterations_ > 0) solves a window far from its
  // optimum along the scale (a curved valley with inverse depths, where DOGLEG crawls):
  // Levenberg-Marquardt to convergence.
  const bool refining = refine_iterations_ > 0;
  so.trust_region_strategy_type = refining ? ceres::LEVENBERG_MARQUARDT : ceres::DOGLEG;
  so.max_num_iterations = refining ? refine_iterations_ : cfg_.max_iterations;
  so.function_tolerance = refining ? 1e-6 : cfg_.function_tolerance;
  so.parameter_tolerance = cfg_.parameter_tolerance;
  if (cfg_.max_solver_time_s > 0.0) so.max_solver_time_in_seconds = cfg_.max_solver_time_s;
  so.num_threads = cfg_.num_threads;
  if (cfg_.eliminate_depths_only && !para_depth_.empty()) {
    // Eliminate exactly the inverse depths. Ceres' own choice (a maximal independent set) also
    // takes some speed-bias blocks, which mixes 2- and 15-row blocks and forces its fully
    // dynamic Schur eliminator; with depths only it uses the 2-row specialization.
    // Within a group Ceres orders by address: the depths are contiguous, and every other block
    // gets its own group so that the reduced system's column order is fixed (bit-identical
    // replays).
    auto* ordering = new ceres::ParameterBlockOrdering;
    for (double& d : depth_values_) ordering->AddElementToGroup(&d, 0);
    int group = 1;
    for (int k = 0; k < n; ++k) {
      ordering->AddElementToGroup(para_pose_[k].data(), group++);
      ordering->AddElementToGroup(para_sb_[k].data(), group++);
    }
    ordering->AddElementToGroup(para_ex_.data(), group++);
    ordering->AddElementToGroup(td_.data(), group++);
    so.linear_solver_ordering.reset(ordering);
  }
  ceres::Solver::Summary summary;
  ceres::Solve(so, &problem, &summary);
  r->solver_iterations += static_cast<int>(summary.iterations.size());
  ++r->solves;
  solver_failed_ = summary.termination_type == ceres::FAILURE || !summary.IsSolutionUsable();
  if (!solver_failed_) {
    fromParams();
    if (!prior_) {
      // No prior: position and yaw are unobservable; keep frame 0 where it was.
      const double dyaw = yaw0_before - yawOf(frames_[0].Q.toRotationMatrix());
      const Quat Rz(Eigen::AngleAxisd(dyaw, Vec3::UnitZ()));
      const Vec3 p0 = frames_[0].P;
      for (auto& f : frames_) {
        f.P = Rz * (f.P - p0) + P0_before;
        f.V = Rz * f.V;
        f.Q = (Rz * f.Q).normalized();
      }
    }
    for (FeatureTrack* tr : use) {
      const double d = depth_values_[para_depth_[tr->id]];
      if (!(d > 0.0)) {
        tr->outlier = true;  // behind the camera: not a consistent track
        tr->inv_depth = -1.0;
      } else if (d > 1.0 / cfg_.min_depth || d < 1.0 / cfg_.max_depth) {
        tr->inv_depth = -1.0;  // implausible depth: re-triangulate later
      } else {
        tr->inv_depth = d;
      }
    }
  }
  r->solve_ms += msSince(t0);
}

int Estimator::removeOutliers(bool dry_run) {
  const CameraPoses cam = cameraPoses();
  // The same time-offset correction as the reprojection factor (x - td v): without it, a camera
  // lag or clock offset of some ms turns every fast-moving feature into an "outlier".
  const double td = td_[0];
  int removed = 0;
  const bool collect = !dry_run && cfg_.robust_scale_adaptive_min > 0.0;  // for updateResidualScale
  std::vector<double> norms;
  for (auto& [id, tr] : features_.tracks()) {
    if (tr.outlier || tr.inv_depth <= 0.0 || tr.obs.size() < 2) continue;
    const auto& a = tr.obs.front();
    const Vec2 xa = a.xy - (td - frames_[a.slot].td) * a.vel;
    const Vec3 p_w = cam.R_w_c[a.slot] * (Vec3(xa.x(), xa.y(), 1.0) / tr.inv_depth) + cam.p_w_c[a.slot];
    std::vector<size_t> bad;
    for (size_t j = 1; j < tr.obs.size(); ++j) {
      const auto& o = tr.obs[j];
      const Vec3 p = cam.R_w_c[o.slot].transpose() * (p_w - cam.p_w_c[o.slot]);
      const double sigma = observationSigma(a.vel, o.vel);
      const double chi2 = p.z() > 1e-6 ? ((p.head<2>() / p.z() - (o.xy - (td - frames_[o.slot].td) * o.vel)) / sigma).squaredNorm() : 1e12;
      if (chi2 > cfg_.outlier_chi2) bad.push_back(j);
      if (collect && chi2 < 1e11) norms.push_back(std::sqrt(chi2));
    }
    if (bad.empty()) continue;
    removed += static_cast<int>(bad.size());
    if (dry_run) continue;
    if (2 * bad.size() >= tr.obs.size() - 1) {
      tr.outlier = true;
      continue;
    }
    for (auto it = bad.rbegin(); it != bad.rend(); ++it) tr.obs.erase(tr.obs.begin() + static_cast<long>(*it));
  }
  if (collect) updateResidualScale(&norms);
  return removed;
}

void Estimator::updateResidualScale(std::vector<double>* norms) {
  double target = 1.0;  // too few residuals for a tighter loss (robust_scale_adaptive_min_observations)
  if (static_cast<int>(norms->size()) >= std::max(30, cfg_.robust_scale_adaptive_min_observations)) {
    const auto mid = norms->begin() + static_cast<long>(norms->size() / 2);
    std::nth_element(norms->begin(), mid, norms->end());
    // 1.1774 = sqrt(2 ln 2): the median norm of a 2-d standard normal residual.
    target = std::clamp(*mid / 1.1774, cfg_.robust_scale_adaptive_min, 1.0);
  }
  residual_scale_ = 0.8 * residual_scale_ + 0.2 * target;  // smoothed over ~5 solves
}

double Estimator::observationSigma(const Vec2& vel_i, const Vec2& vel_j) const {
  const double px = cfg_.pixel_sigma / focal_;
  if (cfg_.motion_sigma_s <= 0.0) return px;
  const double m2 = cfg_.motion_sigma_s * cfg_.motion_sigma_s;
  return std::sqrt(px * px + m2 * (vel_i.squaredNorm() + vel_j.squaredNorm()));
}

bool Estimator::detectFailure(std::string* why) const {
  if (solver_failed_) {
    *why = "solver failure";
    return true;
  }
  const Frame& f = frames_.back();
  if (!f.P.allFinite() || !f.V.allFinite() || !f.Q.coeffs().allFinite()) {
    *why = "non-finite state";
    return true;
  }
  if (f.Ba.norm() > cfg_.max_accel_bias) {
    *why = "accelerometer bias " + std::to_string(f.Ba.norm()) + " m/s^2";
    return true;
  }
  if (f.Bg.norm() > cfg_.max_gyro_bias) {
    *why = "gyroscope bias " + std::to_string(f.Bg.norm()) + " rad/s";
    return true;
  }
  if (f.V.norm() > cfg_.max_speed) {
    *why = "speed " + std::to_string(f.V.norm()) + " m/s";
    return true;
  }
  if (cfg_.max_accel_bias_change > 0.0) {
    // Against every output of the last window (the oldest is at least the window old).
    for (const auto& [t, ba] : ba_history_) {
      const double moved = (f.Ba - ba).norm();
      if (moved > cfg_.max_accel_bias_change) {
        *why = "accelerometer bias moved " + std::to_string(moved) + " m/s^2 in " + std::to_string(toSeconds(f.t - t)) + " s";
        return true;
      }
    }
  }
  if (have_last_output_ && initialized_) {
    const double dt = toSeconds(f.t - last_output_.t);
    const double jump = (f.P - last_output_.T_w_b.t).norm();
    if (dt < 1.0 && jump > cfg_.max_position_jump_m + last_output_.v_w.norm() * dt) {
      *why = "position jump " + std::to_string(jump) + " m";
      return true;
    }
    const double ang = so3::log(last_output_.T_w_b.q.conjugate() * f.Q).norm() * 180.0 / M_PI;
    if (dt < 1.0 && ang > cfg_.max_rotation_jump_deg) {
      *why = "rotation jump " + std::to_string(ang) + " deg";
      return true;
    }
  }
  return false;
}

std::vector<Estimator::SavedState> Estimator::saveStates() const {
  std::vector<SavedState> s;
  for (const Frame& f : frames_) s.push_back({f.P, f.V, f.Ba, f.Bg, f.Q});
  return s;
}

void Estimator::restoreStates(const std::vector<SavedState>& s) {
  for (std::size_t k = 0; k < frames_.size() && k < s.size(); ++k) {
    Frame& f = frames_[k];
    f.P = s[k].P;
    f.V = s[k].V;
    f.Ba = s[k].Ba;
    f.Bg = s[k].Bg;
    f.Q = s[k].Q;
  }
}

Estimator::WindowSnapshot Estimator::snapshotWindow() const {
  WindowSnapshot s;
  s.states = saveStates();
  for (const auto& [id, tr] : features_.tracks()) {
    s.inv_depth.push_back(tr.inv_depth);
    s.outlier.push_back(tr.outlier ? 1 : 0);
  }
  s.td = td_[0];
  s.ex = para_ex_;
  return s;
}

void Estimator::restoreWindow(const WindowSnapshot& s) {
  restoreStates(s.states);
  std::size_t i = 0;
  for (auto& [id, tr] : features_.tracks()) {
    if (i >= s.inv_depth.size()) break;
    tr.inv_depth = s.inv_depth[i];
    tr.outlier = s.outlier[i] != 0;
    ++i;
  }
  td_[0] = s.td;
  para_ex_ = s.ex;
}

void Estimator::testAccelBiasJump(Timestamp t, const WindowSnapshot& before, FrameResult* r) {
  // A jump that happened earlier in the window is in one of its intervals: each is let free.
  std::vector<Preintegration*> pres;
  for (std::size_t k = 1; k < frames_.size(); ++k)
    if (frames_[k].pre && frames_[k].pre->accelBiasJumpSigma() < cfg_.accel_bias_jump_sigma) pres.push_back(frames_[k].pre.get());
  if (pres.empty() || solver_failed_) return;
  // What the solve lost of the vision: the observations failing the outlier test. (Counting the
  // observations of tracks it dropped for their depth too made healthy fast rotations "jump":
  // one dropped track is ~10 observations, and freeing the biases keeps it.)
  const int failing = removeOutliers(true);
  if (failing < cfg_.accel_bias_jump_min_outliers) return;
  // The hypothesis: the bias jumped in one of the window's intervals. The same solve again with
  // that freedom; kept when it loses few of those observations, otherwise undone.
  const WindowSnapshot first = snapshotWindow();
  auto first_depth_slots = para_depth_;  // the first solve's depths: the marginalization's linearization point
  auto first_depth_values = depth_values_;
  restoreWindow(before);
  for (Preintegration* p : pres) p->setAccelBiasJumpSigma(cfg_.accel_bias_jump_sigma);
  FrameResult r2;
  optimize(&r2);
  r->solve_ms += r2.solve_ms;
  r->solver_iterations += r2.solver_iterations;
  r->solves += r2.solves;
  const int failing_after = solver_failed_ ? failing : removeOutliers(true);
  if (failing_after <= cfg_.accel_bias_jump_max_remaining * failing) {
    r->features_used = r2.features_used;
    r->accel_bias_jump = true;
    TPTIO_LOG(Info) << "estimator: accelerometer bias jump at t=" << stampText(t) << " s: " << failing
                    << " observations failed the outlier test, " << failing_after << " with the bias free to change by "
                    << cfg_.accel_bias_jump_sigma << " m/s^2 in each of the window's " << pres.size() << " intervals";
    return;
  }
  TPTIO_LOG(Debug) << "estimator: no accelerometer bias jump at t=" << stampText(t) << " s: " << failing
                   << " observations failed the outlier test, " << failing_after << " with the bias free";
  for (Preintegration* p : pres) p->setAccelBiasJumpSigma(0.0);
  solver_failed_ = false;
  restoreWindow(first);
  para_depth_ = std::move(first_depth_slots);
  depth_values_ = std::move(first_depth_values);
}

// ------------------------------------------------------------------------------------ window
void Estimator::removeFrame(int slot, bool merge_imu) {
  const int n = static_cast<int>(frames_.size());
  if (merge_imu && slot + 1 < n) {
    // The dropped frame's IMU data joins the next frame's preintegration.
    Preintegration* merged = frames_[slot].pre.get();
    if (merged) {
      const auto& next = frames_[slot + 1].pre->samples();
      for (size_t k = 1; k < next.size(); ++k) merged->push(next[k]);
      merged->setAccelBiasJumpSigma(std::max(merged->accelBiasJumpSigma(), frames_[slot + 1].pre->accelBiasJumpSigma()));
      frames_[slot + 1].pre = std::move(frames_[slot].pre);
    }
  }
  frames_.erase(frames_.begin() + slot);
  if (!frames_.empty()) frames_.front().pre.reset();
}

void Estimator::slideWithoutPrior(Margin m) {
  const int n = static_cast<int>(frames_.size());
  if (m == Margin::Old) {
    removeFrame(0, false);
    features_.removeSlot(0, nullptr);
  } else {
    removeFrame(n - 2, true);
    features_.removeSlot(n - 2, nullptr);
  }
}

void Estimator::marginalizeAndSlide(Margin m, FrameResult* r) {
  const int n = static_cast<int>(frames_.size());
  toParams();
  const CameraPoses cam = cameraPoses();
  auto info = std::make_shared<MarginalizationInfo>();
  std::unordered_map<double*, double*> shift;
  bool any = false;
  if (m == Margin::Old) {
    double* pose0 = para_pose_[0].data();
    double* sb0 = para_sb_[0].data();
    if (prior_) {
      ResidualBlockInfo rb;
      rb.cost = std::make_shared<MarginalizationFactor>(prior_);
      rb.blocks = prior_->keptBlocks();
      for (size_t i = 0; i < rb.blocks.size(); ++i)
        if (rb.blocks[i] == pose0 || rb.blocks[i] == sb0) rb.drop.push_back(static_cast<int>(i));
      info->add(rb);
      any = true;
    }
    if (n > 1 && frames_[1].pre->dt() <= kMaxImuFactorDt) {
      ResidualBlockInfo rb;
      rb.cost = std::make_shared<ImuFactor>(frames_[1].pre.get(), g_w_);
      rb.blocks = {pose0, sb0, para_pose_[1].data(), para_sb_[1].data()};
      rb.drop = {0, 1};
      info->add(rb);
      any = true;
    }
    for (auto& [id, tr] : features_.tracks()) {
      if (tr.anchor() != 0 || tr.outlier || tr.obs.size() < 2) continue;
      auto it = para_depth_.find(id);
      if (it == para_depth_.end() || tr.inv_depth <= 0.0) continue;
      double* depth = &depth_values_[it->second];
      *depth = tr.inv_depth;
      if (auto* prior = newAssumedDepthPrior(tr)) {
        ResidualBlockInfo rb;
        rb.cost.reset(prior);
        rb.blocks = {depth};
        rb.drop = {0};
        info->add(rb);
      }
      const auto& a = tr.obs.front();
      for (size_t j = 1; j < tr.obs.size(); ++j) {
        const auto& o = tr.obs[j];
        ResidualBlockInfo rb;
        rb.cost = std::make_shared<ReprojectionFactor>(a.xy, o.xy, a.vel, o.vel, 1.0 / observationSigma(a.vel, o.vel),
                                                       frames_[a.slot].td,
                                                       frames_[o.slot].td);
        rb.loss.reset(makeLoss());
        rb.blocks = {pose0, para_pose_[o.slot].data(), para_ex_.data(), depth, td_.data()};
        rb.drop = {0, 3};
        info->add(rb);
        any = true;
      }
    }
    for (int k = 1; k < n; ++k) {
      shift[para_pose_[k].data()] = para_pose_[k - 1].data();
      shift[para_sb_[k].data()] = para_sb_[k - 1].data();
    }
  } else {
    double* pose_sn = para_pose_[n - 2].data();
    double* sb_sn = para_sb_[n - 2].data();
    if (prior_) {
      const auto& kept = prior_->keptBlocks();
      if (std::find(kept.begin(), kept.end(), pose_sn) != kept.end() ||
          std::find(kept.begin(), kept.end(), sb_sn) != kept.end()) {
        ResidualBlockInfo rb;
        rb.cost = std::make_shared<MarginalizationFactor>(prior_);
        rb.blocks = kept;
        for (size_t i = 0; i < kept.size(); ++i)
          if (kept[i] == pose_sn || kept[i] == sb_sn) rb.drop.push_back(static_cast<int>(i));
        info->add(rb);
        any = true;
      }
    }
    shift[para_pose_[n - 1].data()] = para_pose_[n - 2].data();
    shift[para_sb_[n - 1].data()] = para_sb_[n - 2].data();
  }
  if (any) {
    if (info->marginalize()) {
      // The time offset may drift (a bolometer's effective lag depends on the motion): without
      // this the prior's td information grows without bound and locks the estimate of the
      // first seconds in place.
      if (m == Margin::Old && n > 1 && cfg_.estimate_time_offset && cfg_.time_offset_random_walk > 0.0) {
        const double dt = std::max(0.0, toSeconds(frames_[1].t - frames_[0].t));
        info->addRandomWalk(td_.data(), cfg_.time_offset_random_walk * cfg_.time_offset_random_walk * dt);
      }
      const double pw = cfg_.post_init_prior_weight;
      if (pw > 0.0 && pw < 1.0 && dynamic_init_t_ >= 0 &&
          toSeconds(frames_.back().t - dynamic_init_t_) < cfg_.post_init_relax_s) {
        // positions and velocities (the first 3 tangent coordinates of a pose and of a
        // speed-bias block); rotations, biases, extrinsic and time offset keep theirs
        const auto& kb = info->keptBlocks();
        const auto& kt = info->keptTangentSizes();
        Eigen::VectorXd d = Eigen::VectorXd::Ones(info->jacobian().cols());
        for (size_t b = 0, at = 0; b < kb.size(); at += static_cast<size_t>(kt[b]), ++b)
          for (int k = 0; k < n; ++k)
            if (kb[b] == para_pose_[k].data() || kb[b] == para_sb_[k].data())
              d.segment<3>(static_cast<Eigen::Index>(at)).setConstant(std::sqrt(pw));
        info->scaleCoordinates(d);
      }
      info->remap(shift);
      prior_ = info;
    } else {
      prior_.reset();
    }
  } else if (prior_) {
    prior_->remap(shift);  // second-new frame not in the prior: addresses only
  }
  // The prior's linearization point stays as stored; the kept blocks' current values are
  // copied to their new slots by toParams() at the next solve.
  if (m == Margin::Old) {
    removeFrame(0, false);
    features_.removeSlot(0, &cam);
  } else {
    removeFrame(n - 2, true);
    features_.removeSlot(n - 2, &cam);
  }
  (void)r;
}

}  // namespace tptio::backend
