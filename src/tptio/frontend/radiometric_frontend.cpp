#include "tptio/frontend/radiometric_frontend.h"

#include <Eigen/Dense>
#include <algorithm>
#include <chrono>
#include <cmath>

#include "tptio/core/log.h"
#include "tptio/core/stopwatch.h"
#include "tptio/frontend/detector_factory.h"
#include "tptio/frontend/gyro_prior.h"

namespace tptio {

namespace {
using Clock = std::chrono::steady_clock;
FeatureManagerConfig managerConfig(const FrontendConfig& c) {
  FeatureManagerConfig m;
  m.max_features = c.max_features;
  m.nms_radius = c.nms_radius;
  m.border = c.border;
  m.min_track_distance = c.min_track_distance;
  return m;
}
}  // namespace

RadiometricFrontend::RadiometricFrontend(std::string name, const CameraModel& camera, const SE3& T_c_i,
                                         const FrontendConfig& config)
    : Frontend(camera, T_c_i, config),
      name_(std::move(name)),
      tracker_(config.klt),
      manager_(managerConfig(config)),
      frozen_(config.frozen),
      fpn_(config.fpn_correction),
      pool_(config.threads) {
  DetectorFactoryOptions dopts;
  dopts.model_path = config.detector_model;
  dopts.shi_tomasi = config.shi_tomasi;
  dopts.thermalpoint_half_resolution = config.thermalpoint_half_resolution;
  dopts.thermalpoint_threads = config.thermalpoint_threads;
  detector_ = makeDetector(config.detector, dopts);
  TPTIO_LOG(Debug) << "frontend " << name_ << ": warp " << toString(config.klt.warp) << ", photometric "
                   << toString(config.klt.photometric) << ", pattern " << toString(config.klt.pattern) << " ("
                   << tracker_.numPoints() << " samples), " << config.klt.levels << " levels, detector "
                   << detector_->name() << ", imu prior " << (config.use_imu_prior ? "on" : "off")
                   << ", fixed-pattern correction " << (config.fpn_correction.enabled ? "on" : "off")
                   << ", " << pool_.threads() << " tracking thread(s)";
}

void RadiometricFrontend::detectNew(const cv::Mat& image, double noise_sigma) {
  const int capacity = manager_.freeCapacity();
  if (capacity <= 0) return;
  // An expensive detector (ThermalPoint: ~20 ms a frame) only every detection_interval frames
  // while the frame still has detection_min_fraction of max_features; at once after a freeze.
  const bool full_enough = static_cast<double>(manager_.tracks().size()) >=
                           config_.detection_min_fraction * static_cast<double>(config_.max_features);
  if (++frames_since_detection_ < config_.detection_interval && full_enough && !after_freeze_) return;
  frames_since_detection_ = 0;
  DetectorOptions opts;
  opts.max_keypoints = capacity;
  opts.nms_radius = config_.nms_radius;
  opts.border = config_.border;
  opts.threshold = config_.detector_threshold;
  const cv::Mat* mask = &manager_.freeMask(image.cols, image.rows);
  const bool cool = !cooldown_.empty() &&
                    static_cast<int>(manager_.tracks().size()) >= config_.cooldown_min_tracks;
  if (cool || !pinned_.empty()) {
    mask->copyTo(mask_cooldown_);
    const int r = std::max(1, config_.nms_radius);
    auto block = [&](const std::vector<CooldownSpot>& spots) {
      for (const auto& sp : spots) {
        const int x = static_cast<int>(std::lround(sp.uv.x())), y = static_cast<int>(std::lround(sp.uv.y()));
        const int x0 = std::max(0, x - r), x1 = std::min(image.cols - 1, x + r);
        const int y0 = std::max(0, y - r), y1 = std::min(image.rows - 1, y + r);
        if (x0 <= x1 && y0 <= y1) mask_cooldown_(cv::Range(y0, y1 + 1), cv::Range(x0, x1 + 1)).setTo(0);
      }
    };
    if (cool) block(cooldown_);
    block(pinned_);
    mask = &mask_cooldown_;
  }
  const bool grid = config_.detection_grid_cols > 0 && config_.detection_grid_rows > 0;
  const bool gate = config_.max_detection_std_px > 0;
  if (grid) opts.max_keypoints = 0;  // all candidates: the grid chooses
  else if (gate) opts.max_keypoints = 4 * capacity;  // room for the ones the gate refuses
  auto kps = detector_->detect(image, *mask, opts);
  if (gate) kps = trackableOnly(kps, noise_sigma);
  if (grid) kps = spreadOverGrid(kps, capacity, image.cols, image.rows);
  // Starved (a mine's bare walls beside a hot light: the relative floor, set by the light, leaves
  // 2-5 corners): once more with the floor scaled down, the best of those up to the minimum.
  const int starving = config_.starvation_min_features - static_cast<int>(manager_.tracks().size() + kps.size());
  if (starving > 0 && config_.starvation_floor_scale < 1.0 && detector_->hasRelativeFloor()) {
    DetectorOptions low = opts;
    low.relative_floor_scale = static_cast<float>(config_.starvation_floor_scale);
    low.max_keypoints = starving + static_cast<int>(kps.size());  // room for the ones found above
    const auto more = detector_->detect(image, *mask, low);
    int taken = 0;
    for (const auto& kp : more) {
      if (taken >= starving) break;
      const bool known = std::any_of(kps.begin(), kps.end(), [&](const Keypoint& k) {
        return std::abs(k.x - kp.x) <= config_.nms_radius && std::abs(k.y - kp.y) <= config_.nms_radius;
      });
      if (known) continue;
      kps.push_back(kp);
      ++taken;
    }
    last_.starvation_detections += taken;
  }
  const auto added = manager_.addDetections(kps, image.cols, image.rows);
  if (added.empty()) return;
  const int first_new_slot = next_slot_;
  auto& tracks = manager_.tracks();
  keep_.assign(tracks.size(), 1);
  for (int i : added) {
    Track& tr = tracks[i];
    if (next_slot_ >= tmpl_cur_.slots()) {
      keep_[i] = 0;
      continue;
    }
    const auto xy = camera_.pixelToNormalized(tr.uv.cast<double>());
    if (!xy || !tracker_.makeTemplate(pyr_cur_, tr.uv, tmpl_cur_, next_slot_)) {
      keep_[i] = 0;
      continue;
    }
    tr.xy = *xy;
    tr.sigma_birth_px = static_cast<float>(noise_sigma * tmpl_cur_.positionStdPerNoise(next_slot_, 0));
    tr.slot = next_slot_++;
    ++last_.detected;
  }
  manager_.keepOnly(keep_);
  // The scene's strength counts the new detections too (the first frame has no tracks yet).
  const double coarse_noise = coarseFinishNoise(noise_sigma);
  if (coarse_noise > 0)
    for (const auto& tr : manager_.tracks())
      if (tr.slot >= first_new_slot)
        last_.coarse_finished += tracker_.chooseFinestLevel(pyr_cur_, tr.uv, tmpl_cur_, tr.slot, coarse_noise);
  if (config_.anchor_templates) {
    markAnchors();
    for (auto& tr : manager_.tracks())
      if (tr.slot >= first_new_slot) setAnchor(tr, tr.slot);
  }
}

void RadiometricFrontend::markAnchors() {
  anchor_used_.assign(static_cast<std::size_t>(anchors_.slots()), 0);
  for (const auto& tr : manager_.tracks())
    if (tr.anchor_slot >= 0) anchor_used_[static_cast<std::size_t>(tr.anchor_slot)] = 1;
}

int RadiometricFrontend::takeAnchorSlot() {
  for (std::size_t k = 0; k < anchor_used_.size(); ++k)
    if (!anchor_used_[k]) {
      anchor_used_[k] = 1;
      return static_cast<int>(k);
    }
  return -1;
}

void RadiometricFrontend::setAnchor(Track& tr, int tmpl_slot) {
  if (tr.anchor_slot < 0) tr.anchor_slot = takeAnchorSlot();
  if (tr.anchor_slot < 0) return;
  anchors_.copySlot(tmpl_cur_, tmpl_slot, tr.anchor_slot);
  tr.anchor_shape.setIdentity();
}

double RadiometricFrontend::coarseFinishNoise(double noise_sigma) const {
  const double limit = config_.klt.coarse_finish_std_px;
  if (!(limit > 0) || !(noise_sigma > 0)) return 0.0;
  return tracksLocalizedWithin(limit) < config_.coarse_finish_max_strong ? noise_sigma : 0.0;
}

int RadiometricFrontend::tracksLocalizedWithin(double limit_px) const {
  int n = 0;
  for (const auto& tr : manager_.tracks()) n += tr.sigma_birth_px > 0 && tr.sigma_birth_px <= limit_px;
  return n;
}

std::vector<Keypoint> RadiometricFrontend::trackableOnly(const std::vector<Keypoint>& candidates,
                                                         double noise_sigma) {
  tmpl_gate_.reset(1, 1, tracker_.numPoints());
  std::vector<Keypoint> out;
  out.reserve(candidates.size());
  const double limit = config_.max_detection_std_px;
  std::vector<Keypoint> refused;
  for (const auto& kp : candidates) {
    if (!tracker_.makeTemplate(pyr_cur_, Eigen::Vector2f(kp.x, kp.y), tmpl_gate_, 0)) continue;
    if (noise_sigma * tmpl_gate_.positionStdPerNoise(0, 0) > limit) {
      refused.push_back(kp);
      continue;
    }
    out.push_back(kp);
  }
  // A scene without a single well-localized corner (a low-contrast hall) must not leave the
  // frontend empty: below the floor, the refused ones fill up in the detector's order. (Best
  // localized first instead: corridors 0.40 -> 0.49 %, 0.45 -> 0.57 % on seed 3 with
  // Shi-Tomasi; with ThermalPoint in corridor_smoke_light seed 1 a failure, 32 % of the path:
  // the best localized of the refused are corners on depth edges, which slide.)
  const int have = static_cast<int>(manager_.tracks().size() + out.size());
  int fill = std::clamp(config_.detection_gate_min_features - have, 0, static_cast<int>(refused.size()));
  if (config_.detection_gate_fill_max_strong > 0 && fill > 0 &&
      static_cast<int>(out.size()) + tracksLocalizedWithin(limit) >= config_.detection_gate_fill_max_strong)
    fill = 0;
  out.insert(out.end(), refused.begin(), refused.begin() + fill);
  last_.untrackable += static_cast<int>(refused.size()) - fill;
  return out;
}

std::vector<Keypoint> RadiometricFrontend::spreadOverGrid(const std::vector<Keypoint>& candidates,
                                                          int capacity, int width, int height) {
  const int cols = config_.detection_grid_cols, rows = config_.detection_grid_rows;
  const auto cellOf = [&](float x, float y) {
    const int cx = std::clamp(static_cast<int>(x * cols / width), 0, cols - 1);
    const int cy = std::clamp(static_cast<int>(y * rows / height), 0, rows - 1);
    return cy * cols + cx;
  };
  cell_count_.assign(static_cast<size_t>(cols * rows), 0);
  for (const auto& tr : manager_.tracks()) ++cell_count_[static_cast<size_t>(cellOf(tr.uv.x(), tr.uv.y()))];
  const int share = std::max(1, (config_.max_features + cols * rows - 1) / (cols * rows));
  std::vector<Keypoint> chosen;
  std::vector<char> taken(candidates.size(), 0);
  chosen.reserve(static_cast<size_t>(capacity));
  // Pass 1: best candidates of each cell up to its share; pass 2: the rest by score.
  for (size_t k = 0; k < candidates.size() && static_cast<int>(chosen.size()) < capacity; ++k) {
    int& n = cell_count_[static_cast<size_t>(cellOf(candidates[k].x, candidates[k].y))];
    if (n >= share) continue;
    ++n;
    taken[k] = 1;
    chosen.push_back(candidates[k]);
  }
  for (size_t k = 0; k < candidates.size() && static_cast<int>(chosen.size()) < capacity; ++k)
    if (!taken[k]) chosen.push_back(candidates[k]);
  std::stable_sort(chosen.begin(), chosen.end(),
                   [](const Keypoint& a, const Keypoint& b) { return a.score > b.score; });
  return chosen;
}

FrameFeatures RadiometricFrontend::output(Timestamp t) const {
  FrameFeatures out;
  out.t = t;
  out.features.reserve(manager_.tracks().size());
  for (const auto& tr : manager_.tracks()) {
    FeatureObservation o;
    o.id = tr.id;
    o.uv = tr.uv.cast<double>();
    o.xy = tr.xy;
    o.track_length = tr.length;
    out.features.push_back(o);
  }
  return out;
}

FrameFeatures RadiometricFrontend::processFrame(Timestamp t, const cv::Mat& image, bool have_imu) {
  auto& tm = last_.timings;
  auto clock = Clock::now();
  const bool frozen = frozen_.update(image);
  last_.frame_difference = frozen_.lastDifference();
  last_.noise_sigma = frozen_.lastNoise();
  tm.frozen_check = lapMs(&clock);
  if (frozen && have_prev_) {
    // Keep the previous frame as the reference; the gyro keeps integrating over the freeze.
    last_.frozen = true;
    after_freeze_ = true;
    FrameFeatures out;
    out.t = t;
    return out;
  }

  const int levels = std::max(1, config_.klt.levels);
  const cv::Mat* input = &image;
  if (config_.defect_pixels.enabled && (image.depth() == CV_16U || image.depth() == CV_8U)) {
    last_.defect_pixels = correctDefectivePixels(image, corrected_, config_.defect_pixels, &median_scratch_, &pool_);
    input = &corrected_;
  }
  last_.fpn_confidence = 0;
  const cv::Mat* uncorrected = input;
  // A detector that takes float counts gets the pyramid's level 0; else a 16-bit corrected copy.
  const bool float_detector = detector_->takesFloat();
  const bool fpn = config_.fpn_correction.enabled;
  if (fpn && after_freeze_ && config_.fpn_correction.reset_after_freeze) {
    fpn_.reset();  // a NUC: a new offset table (and the update from before the freeze is moot)
    fpn_pending_valid_ = false;
  }
  const cv::Mat* pending = fpn && fpn_pending_valid_ ? &fpn_pending_ : nullptr;
  fpn_pending_valid_ = false;
  if (fpn && float_detector) {
    fpn_.updateThenCorrectToFloat(pending, fpn_pending_noise_, *input, pyr_cur_.base(), &pool_);
  } else {
    if (fpn) {
      if (pending) fpn_.update(*pending, fpn_pending_noise_);
      fpn_.correct(*input, fpn_corrected_, &pool_);
      input = &fpn_corrected_;
    }
    pyr_cur_.setBase(*input);
  }
  if (fpn) last_.fpn_confidence = fpn_.confidence();  // the correction's weight
  // The pixel noise for the detection gate: the frozen check has none on the first frame, so one
  // from the image before any smoothing (which hides most of the noise). The gate and the coarse
  // finish use the unsmoothed noise also on smoothed levels: the smoothing averages the noise
  // down, so their predicted stds are upper bounds there.
  const double noise = last_.noise_sigma > 0 ? last_.noise_sigma : estimateNoiseSigma(pyr_cur_.base(), 8);
  // klt_presmooth_weak_texture: where the previous frame's tracks (still those of the manager)
  // are weak only (no noise yet on the first frame: not smoothed).
  const bool weak_texture = config_.klt_presmooth_weak_texture && coarseFinishNoise(last_.noise_sigma) > 0;
  if (config_.klt_presmooth || weak_texture) pyr_cur_.smoothBase();
  pyr_cur_.buildFromBase(levels);
  if (float_detector) input = &pyr_cur_.level(0);
  tm.pyramid = lapMs(&clock);
  const int n_points = tracker_.numPoints();
  // Slots are handed out in order: to every track that passes the alignment (some are dropped
  // later by RANSAC / crowding, their slots stay unused), then to the new detections.
  tmpl_cur_.reset(2 * std::max(1, config_.max_features), pyr_cur_.levels(), n_points);
  next_slot_ = 0;
  auto& tracks = manager_.tracks();
  if (config_.anchor_templates &&
      (anchors_.levels() != pyr_cur_.levels() || anchors_.paddedPoints() != PatchTemplates::padPoints(n_points))) {
    anchors_.reset(std::max(1, config_.max_features) + 1, pyr_cur_.levels(), n_points);
    for (auto& tr : tracks) tr.anchor_slot = -1;  // a new layout: anchors are retaken
  }
  // The gyro's rotation since the previous frame: the tracker's prior and the fixed-pattern
  // update's motion test.
  const Mat3 R_gyro = have_prev_ && have_imu ? cameraRotation(t_prev_, t) : Mat3::Identity();

  if (have_prev_ && !tracks.empty()) {
    // --- prediction through the gyro rotation (infinite homography) ---
    const bool use_prior = config_.use_imu_prior && have_imu;
    const Mat3 R_c1_c0 = use_prior ? R_gyro : Mat3::Identity();
    const std::size_t n = tracks.size();
    pred_uv_.resize(n);
    pred_angle_.resize(n);
    if (n > pred_shape_.size()) pred_shape_.resize(n);
    // Between consecutive frames the homography is a rotation to within ~1 % (and its Jacobian
    // costs time and, measured, a few more outliers); across a freeze or a fast turn it is not.
    const double rotation_deg = Eigen::AngleAxisd(R_c1_c0).angle() * 180.0 / M_PI;
    const bool shape_prior =
        use_prior && config_.prior_shape && (after_freeze_ || rotation_deg >= config_.prior_shape_min_rotation_deg);
    for (std::size_t i = 0; i < n; ++i) {
      double a = 0;
      Mat2 J = Mat2::Identity();
      const Vec2 uv0 = tracks[i].uv.cast<double>();
      const auto p = use_prior ? predictWithRotation(camera_, R_c1_c0, uv0, &a, shape_prior ? &J : nullptr)
                               : std::optional<Vec2>(uv0);
      pred_uv_[i] = p ? *p : uv0;
      pred_angle_[i] = p ? a : 0.0;
      // The patch's shape in this frame: the prediction's local Jacobian (its template is sampled
      // on the previous frame's pixel axes).
      if (shape_prior) pred_shape_[i] = J.cast<float>();
      tracks[i].rotation_shift += (pred_uv_[i] - uv0).cast<float>();
    }
    std::size_t kept_pinned = 0;
    for (auto& sp : pinned_)
      if (--sp.frames_left > 0) pinned_[kept_pinned++] = sp;
    pinned_.resize(kept_pinned);
    // Cool-down spots follow the image through the same rotation prediction.
    std::size_t kept_spots = 0;
    for (auto& sp : cooldown_) {
      if (--sp.frames_left <= 0) continue;
      if (use_prior) {
        const auto p = predictWithRotation(camera_, R_c1_c0, sp.uv);
        if (!p) continue;
        sp.uv = *p;
      }
      cooldown_[kept_spots++] = sp;
    }
    cooldown_.resize(kept_spots);
    tm.prediction = lapMs(&clock);

    // --- tracking: forward, new template, backward ---
    const int top = pyr_cur_.levels() - 1;
    const int fb_top = (config_.fb_levels > 0 ? std::min(config_.fb_levels, pyr_cur_.levels()) : pyr_cur_.levels()) - 1;
    const Mat3 R_c0_c1 = R_c1_c0.transpose();
    keep_.assign(n, 0);
    prev_uv_.resize(n);
    for (std::size_t i = 0; i < n; ++i) prev_uv_[i] = tracks[i].uv;
    auto& lost = last_.lost;
    const double coarse_noise = coarseFinishNoise(last_.noise_sigma);
    // Counts the loss and, for the bench's diagnostics, records it (with the position the
    // tracker proposed, when there was one, so that the bench can tell right from wrong refusals).
    auto lose = [&](std::size_t i, LossReason why, const Eigen::Vector2f* candidate) {
      lost.add(why);
      if (!config_.record_lost_tracks) return;
      LostTrack l;
      l.id = tracks[i].id;
      l.reason = why;
      l.length = tracks[i].length;
      l.uv_prev = prev_uv_[i].cast<double>();
      if (candidate) {
        l.has_candidate = true;
        l.uv_candidate = candidate->cast<double>();
      }
      last_.lost_tracks.push_back(l);
    };
    // One alignment attempt of track i from the prediction shifted by `offset` (px): forward,
    // template of the new patch, backward. Returns Ok or why it failed (and the candidate).
    struct Attempt {
      bool ok = false;
      LossReason why = LossReason::BadTemplate;
      bool has_candidate = false;
      bool coarse = false;  ///< the new template ends at level 1
      bool anchored = false;  ///< the anchor template confirmed (and corrected) the position
      Eigen::Matrix2f M = Eigen::Matrix2f::Identity();  ///< linear part of this frame's warp
      TrackResult r;
    };
    const bool anchors = config_.anchor_templates;
    if (anchors) markAnchors();
    // Track i's templates go to slot i of tmpl_cur_ (new detections get slots n and up): the
    // attempts are independent and run in parallel, with the same result on any thread count.
    // change: the neighbours' local affine change of the image (nullptr: none). The patch's shape
    // is the prior's (or its angle's rotation) times it; without either, the tracker's rigid warp.
    auto attempt = [&](std::size_t i, const Vec2& offset, const Eigen::Matrix2f* change) {
      const int slot = static_cast<int>(i);
      Attempt at;
      Track& tr = tracks[i];
      const bool shaped = shape_prior || change;
      Eigen::Matrix2f shape;
      if (shaped) {
        shape = shape_prior ? pred_shape_[i] : Eigen::Rotation2Df(static_cast<float>(pred_angle_[i])).toRotationMatrix();
        if (change) shape = *change * shape;
      }
      const Eigen::Vector2f guess = (pred_uv_[i] + offset).cast<float>();
      const float guess_angle = static_cast<float>(pred_angle_[i]);
      const Eigen::Matrix2f* S = shaped ? &shape : nullptr;
      const bool use_anchor = anchors && tr.anchor_slot >= 0;
      // Where the anchor refines level 0 itself, the frame-to-frame alignment stops at level 1
      // and goes on to level 0 only if the anchor does not agree (the same answer as one
      // alignment to level 0; translation warp, both patches finishing at level 0).
      const bool split = use_anchor && config_.klt.warp == WarpModel::Translation && top >= 1 &&
                         tmpl_prev_.finestLevel(tr.slot) == 0 && anchors_.finestLevel(tr.anchor_slot) == 0;
      at.r = tracker_.track(pyr_cur_, tmpl_prev_, tr.slot, guess, guess_angle, top, use_prior, S, split ? 1 : 0);
      TrackResult& r = at.r;
      // The template's axes are the previous frame's: this frame's linear part, then the anchor's.
      if (use_anchor)
        at.M = shaped ? shape * Eigen::Rotation2Df(r.angle - guess_angle).toRotationMatrix()
                      : Eigen::Rotation2Df(r.angle).toRotationMatrix();
      Eigen::Vector2f uv_start = r.uv;  // where the anchor starts (level 1's answer when split)
      auto alignAnchor = [&]() {
        const Eigen::Matrix2f A = at.M * tr.anchor_shape;
        const TrackResult ra = tracker_.track(pyr_cur_, anchors_, tr.anchor_slot, uv_start, 0.f,
                                              anchors_.finestLevel(tr.anchor_slot), false, &A);
        if (ra.status == TrackStatus::Ok && (ra.uv - uv_start).norm() <= config_.anchor_max_correction_px &&
            camera_.inImage(ra.uv.cast<double>(), 1.0)) {
          r.uv = ra.uv;
          at.anchored = true;
        }
      };
      // The frame-to-frame alignment's level 0, after a split one stopped at level 1.
      auto finishLevel0 = [&]() { r = tracker_.track(pyr_cur_, tmpl_prev_, tr.slot, uv_start, guess_angle, 0, use_prior, S); };
      if (split && r.status == TrackStatus::Ok) {
        alignAnchor();
        if (!at.anchored) finishLevel0();
      }
      auto failed = [&]() {
        switch (r.status) {
          case TrackStatus::OutOfImage: at.why = LossReason::OutOfImage; break;
          case TrackStatus::NotConverged: at.why = LossReason::NotConverged; at.has_candidate = true; break;
          case TrackStatus::LowZncc: at.why = LossReason::LowZncc; at.has_candidate = true; break;
          default: at.why = LossReason::BadTemplate; break;
        }
        return at;
      };
      if (r.status != TrackStatus::Ok) return failed();
      if (use_anchor && !split) {
        uv_start = r.uv;
        alignAnchor();
      }
      const Eigen::Vector2f uv_anchored = r.uv;
      if (!camera_.inImage(r.uv.cast<double>(), 1.0)) {
        at.why = LossReason::OutOfImage;
        return at;
      }
      at.has_candidate = true;
      // The new template at r.uv, then the backward check. Returns whether both passed.
      auto templateAndBackward = [&]() {
        if (!tracker_.makeTemplate(pyr_cur_, r.uv, tmpl_cur_, slot)) {
          at.why = LossReason::BadTemplate;
          return false;
        }
        at.coarse = tracker_.chooseFinestLevel(pyr_cur_, r.uv, tmpl_cur_, slot, coarse_noise);
        if (!config_.forward_backward) return true;
        // The backward guess comes from the prior (and the same offset, reversed), not from the
        // forward answer, so the check is an independent second alignment.
        double a = 0;
        Mat2 Jb = Mat2::Identity();
        const Vec2 uv1 = r.uv.cast<double>();
        const auto g = use_prior ? predictWithRotation(camera_, R_c0_c1, uv1, &a, shape_prior ? &Jb : nullptr)
                                 : std::optional<Vec2>(uv1);
        const Vec2 guess = (g ? *g : uv1) - offset;
        Eigen::Matrix2f shape_back;  // the new template is on this frame's axes
        if (shaped) {
          shape_back = shape_prior ? Jb.cast<float>() : Eigen::Rotation2Df(static_cast<float>(a)).toRotationMatrix();
          if (change) shape_back = shape_back * change->inverse();
        }
        const TrackResult bw = tracker_.track(pyr_prev_, tmpl_cur_, slot, guess.cast<float>(), static_cast<float>(a),
                                              fb_top, use_prior, shaped ? &shape_back : nullptr);
        if (bw.status != TrackStatus::Ok || (bw.uv - tr.uv).norm() > config_.fb_threshold_px) {
          at.why = LossReason::ForwardBackward;
          return false;
        }
        return true;
      };
      if (!templateAndBackward()) {
        // The anchor's correction must not lose a track the frame-to-frame answer keeps.
        if (!at.anchored) return at;
        at.anchored = false;
        if (split) {
          finishLevel0();
          if (r.status != TrackStatus::Ok) return failed();
        } else {
          r.uv = uv_start;
        }
        if (r.uv == uv_anchored) return at;  // the same answer: the same refusal
        if (!camera_.inImage(r.uv.cast<double>(), 1.0)) {
          at.why = LossReason::OutOfImage;
          return at;
        }
        if (!templateAndBackward()) return at;
      }
      at.ok = true;
      return at;
    };
    auto accept = [&](std::size_t i, const Attempt& at) {
      keep_[i] = 1;
      Track& tr = tracks[i];
      tr.uv = at.r.uv;
      tr.angle = at.r.angle;
      tr.slot = static_cast<int>(i);
      if (!anchors) return;
      if (at.anchored) {
        tr.anchor_shape = at.M * tr.anchor_shape;
      } else {
        setAnchor(tr, tr.slot);  // failed or none yet: the patch of this frame
      }
    };
    std::vector<Attempt> first(n);
    pool_.parallelFor(static_cast<int>(n), 8, [&](int begin, int end) {
      for (int i = begin; i < end; ++i) first[i] = attempt(i, Vec2::Zero(), nullptr);
    });
    next_slot_ = static_cast<int>(n);
    std::vector<std::pair<std::size_t, Attempt>> failed;
    for (std::size_t i = 0; i < n; ++i) {
      if (first[i].ok) {
        accept(i, first[i]);
        last_.coarse_finished += first[i].coarse;
      } else {
        failed.push_back({i, first[i]});
      }
    }
    // Second chance from the neighbours' flow: where the gyro prediction is off (translation
    // parallax, long gaps such as a NUC freeze), the tracks around a failed one that did converge
    // tell how far off; retry from the prediction corrected by their median residual.
    // In rounds: the tracks a round recovers are the neighbours of the next (a failed track with
    // few converged neighbours first gets the global median, which is off where the depth differs).
    tried_offset_.assign(n, Vec2(0, 0));
    const bool retry = config_.retry_from_neighbours && (after_freeze_ || !config_.retry_only_after_freeze);
    for (int round = 0, recovered = 1; retry && recovered > 0 && round < config_.retry_rounds && !failed.empty(); ++round) {
      recovered = 0;
      residual_uv_.clear();
      residual_d_.clear();
      for (std::size_t i = 0; i < n; ++i)
        if (keep_[i]) {
          residual_uv_.push_back(pred_uv_[i]);
          residual_d_.push_back(tracks[i].uv.cast<double>() - pred_uv_[i]);
        }
      if (residual_d_.size() >= 3) {  // a median needs a few converged tracks
        const double r2 = double(config_.retry_radius_px) * config_.retry_radius_px;
        std::vector<double> dx, dy;
        auto median = [&]() {
          std::nth_element(dx.begin(), dx.begin() + dx.size() / 2, dx.end());
          std::nth_element(dy.begin(), dy.begin() + dy.size() / 2, dy.end());
          return Vec2(dx[dx.size() / 2], dy[dy.size() / 2]);
        };
        // Fallback where a failed track has fewer than 3 converged neighbours: the global median.
        for (const auto& d : residual_d_) {
          dx.push_back(d.x());
          dy.push_back(d.y());
        }
        const Vec2 global = median();
        // The local shape change of the image around a failed track (moving along the rays, or
        // past a slanted surface, across a long gap: a patch 20 % larger or sheared fails a
        // rigid alignment): the affine map A with q_k - q_c = A (p_k - p_c) over its converged
        // neighbours (p predicted, q tracked, c their centroid), fitted by least squares, refitted
        // once without those more than 3x the median residual off. Identity with fewer than 4
        // neighbours, a degenerate spread, or singular values outside
        // [1 / retry_max_stretch, retry_max_stretch].
        auto neighbourShape = [&](const Vec2& at_uv, double radius2) -> Mat2 {
          near_.clear();
          for (std::size_t k = 0; k < residual_uv_.size(); ++k)
            if ((residual_uv_[k] - at_uv).squaredNorm() < radius2) near_.push_back(k);
          Mat2 A = Mat2::Identity();
          for (int pass = 0; pass < 2; ++pass) {
            if (near_.size() < 4) return Mat2::Identity();
            Vec2 pc = Vec2::Zero(), qc = Vec2::Zero();
            for (std::size_t k : near_) {
              pc += residual_uv_[k];
              qc += residual_uv_[k] + residual_d_[k];
            }
            pc /= double(near_.size());
            qc /= double(near_.size());
            Mat2 Spp = Mat2::Zero(), Sqp = Mat2::Zero();
            for (std::size_t k : near_) {
              const Vec2 dp = residual_uv_[k] - pc, dq = residual_uv_[k] + residual_d_[k] - qc;
              Spp += dp * dp.transpose();
              Sqp += dq * dp.transpose();
            }
            // A spread of less than ~10 px along some direction does not fix A there.
            const Eigen::SelfAdjointEigenSolver<Mat2> es(Spp / double(near_.size()));
            if (es.eigenvalues()(0) < 100.0) return Mat2::Identity();
            A = Sqp * Spp.inverse();
            if (pass == 1) break;
            fit_residual_.clear();
            for (std::size_t k : near_)
              fit_residual_.push_back((residual_uv_[k] + residual_d_[k] - qc - A * (residual_uv_[k] - pc)).norm());
            fit_sorted_ = fit_residual_;
            std::nth_element(fit_sorted_.begin(), fit_sorted_.begin() + fit_sorted_.size() / 2, fit_sorted_.end());
            const double cut = 3.0 * std::max(fit_sorted_[fit_sorted_.size() / 2], 0.5);
            std::size_t kept = 0;
            for (std::size_t j = 0; j < near_.size(); ++j)
              if (fit_residual_[j] <= cut) near_[kept++] = near_[j];
            near_.resize(kept);
          }
          // A mirror, or a stretch beyond retry_max_stretch (squared singular values = eigenvalues
          // of A^T A): wrong neighbours.
          const Vec2 sv2 = Eigen::SelfAdjointEigenSolver<Mat2>(A.transpose() * A).eigenvalues();
          const double m2 = double(config_.retry_max_stretch) * config_.retry_max_stretch;
          if (A.determinant() <= 0 || sv2(0) < 1.0 / m2 || sv2(1) > m2) return Mat2::Identity();
          return A;
        };
        for (auto& [i, at] : failed) {
          if (keep_[i]) continue;  // recovered in an earlier round
          dx.clear();
          dy.clear();
          for (std::size_t k = 0; k < residual_uv_.size(); ++k)
            if ((residual_uv_[k] - pred_uv_[i]).squaredNorm() < r2) {
              dx.push_back(residual_d_[k].x());
              dy.push_back(residual_d_[k].y());
            }
          const bool local = dx.size() >= 3;
          const Vec2 offset = local ? median() : global;
          const Mat2 shape = local && config_.retry_shape ? neighbourShape(pred_uv_[i], r2) : Mat2::Identity();
          if ((offset - tried_offset_[i]).norm() < config_.retry_min_offset_px &&
              (shape - Mat2::Identity()).norm() < config_.retry_min_shape_change)
            continue;  // same start: same answer
          tried_offset_[i] = offset;
          const Eigen::Matrix2f change = shape.cast<float>();
          Attempt again = attempt(i, offset, shape.isIdentity() ? nullptr : &change);
          if (again.ok) {
            accept(i, again);
            last_.coarse_finished += again.coarse;
            ++last_.retried_ok;
            ++recovered;
          } else {
            at = again;
          }
        }
      }
    }
    // A fixed-pattern-noise corner: it stayed where it was detected although the rotation alone
    // would have carried a scene point at infinity away (FrontendConfig::reject_pinned).
    const auto pinnedAt = [&](const Track& tr, const Eigen::Vector2f& uv) {
      return config_.reject_pinned && use_prior && tr.rotation_shift.norm() > config_.pinned_min_rotation_px &&
             (uv - tr.uv_birth).norm() <= config_.pinned_max_motion_px;
    };
    const auto losePinned = [&](std::size_t i, const Eigen::Vector2f& uv) {
      keep_[i] = 0;
      lose(i, LossReason::SensorPinned, &uv);
      if (config_.pinned_mask_frames > 0) pinned_.push_back({tracks[i].uv_birth.cast<double>(), config_.pinned_mask_frames});
    };
    for (auto& [i, at] : failed)
      if (!keep_[i]) {
        if (at.has_candidate && pinnedAt(tracks[i], at.r.uv)) {  // refused by a check, but pinned all the same
          losePinned(i, at.r.uv);
          continue;
        }
        lose(i, at.why, at.has_candidate ? &at.r.uv : nullptr);
        // A fresh detection that fails at once usually sits on something untrackable (an
        // occlusion corner, a T-junction of a depth edge): keep the detector away from it for a while.
        if (config_.cooldown_frames > 0 && tracks[i].length <= config_.cooldown_max_age && at.why != LossReason::OutOfImage)
          cooldown_.push_back({pred_uv_[i], config_.cooldown_frames});
      }
    tm.tracking = lapMs(&clock);

    // (before RANSAC, which may drop them too but would leave the detector free to pick them again)
    for (std::size_t i = 0; i < n; ++i)
      if (keep_[i] && pinnedAt(tracks[i], tracks[i].uv)) losePinned(i, tracks[i].uv);
    // --- geometric check on bearings ---
    f0_.clear();
    f1_.clear();
    xy0_.clear();
    xy1_.clear();
    idx_.clear();
    for (std::size_t i = 0; i < n; ++i) {
      if (!keep_[i]) continue;
      const auto xy1 = camera_.pixelToNormalized(tracks[i].uv.cast<double>());
      if (!xy1) {
        keep_[i] = 0;
        lose(i, LossReason::OutOfImage, nullptr);
        continue;
      }
      xy0_.push_back(tracks[i].xy);
      xy1_.push_back(*xy1);
      f0_.push_back(Vec3(tracks[i].xy.x(), tracks[i].xy.y(), 1.0).normalized());
      f1_.push_back(Vec3(xy1->x(), xy1->y(), 1.0).normalized());
      idx_.push_back(static_cast<int>(i));
      tracks[i].xy = *xy1;
    }
    GeometricCheck check = config_.geometric_check;
    if (check == GeometricCheck::Auto) check = use_prior ? GeometricCheck::TwoPoint : GeometricCheck::Essential;
    if (check != GeometricCheck::None) {
      RansacConfig rc;
      rc.threshold = config_.ransac_threshold_px / camera_.fx();
      const auto inl = check == GeometricCheck::TwoPoint ? ransacTranslationKnownRotation(f0_, f1_, R_c1_c0, rc)
                                                         : ransacEssential(xy0_, xy1_, rc);
      for (std::size_t k = 0; k < idx_.size(); ++k)
        if (!inl[k]) {
          keep_[idx_[k]] = 0;
          lose(idx_[k], LossReason::Geometric, &tracks[idx_[k]].uv);
        }
    }
    const bool want_flow = config_.fpn_correction.enabled;
    for (std::size_t i = 0; i < n; ++i)
      if (keep_[i]) {
        ++tracks[i].length;
        if (want_flow) step_flow_.push_back((tracks[i].uv - prev_uv_[i]).norm());
      }
    manager_.keepOnly(keep_);
    lost.crowded += manager_.removeCrowded();
    last_.tracked = static_cast<int>(manager_.tracks().size());
    tm.rejection = lapMs(&clock);
  } else if (!tracks.empty()) {
    manager_.keepOnly(std::vector<std::uint8_t>(tracks.size(), 0));
  }

  // This frame enters the fixed-pattern estimate after its own correction, and only if the image
  // moved: on a still image the scene itself would become the pattern. Moved: the gyro's rotation
  // at the principal point, or the median tracked step (translation, which the gyro does not see).
  bool update_fpn = false;
  if (config_.fpn_correction.enabled && have_prev_) {
    double motion_px = std::acos(std::clamp(0.5 * (R_gyro.trace() - 1.0), -1.0, 1.0)) * camera_.fx();
    if (step_flow_.size() >= 10) {
      auto mid = step_flow_.begin() + step_flow_.size() / 2;
      std::nth_element(step_flow_.begin(), mid, step_flow_.end());
      motion_px = std::max(motion_px, static_cast<double>(*mid));
    }
    update_fpn = motion_px >= config_.fpn_correction.min_motion_px;
  }
  step_flow_.clear();

  // --- detection in the free regions (and, on a second thread, the estimate's update) ---
  // The update writes only the estimate, which the next frame reads; detection reads the
  // corrected image. Side by side, the pair's wall time counts as detection.
  if (update_fpn && pool_.threads() > 1) {
    pool_.parallelFor(2, 1, [&](int job, int) {
      if (job == 0)
        detectNew(*input, noise);
      else
        fpn_.update(*uncorrected, last_.noise_sigma);
    });
    tm.detection = lapMs(&clock);
  } else {
    detectNew(*input, noise);
    tm.detection = lapMs(&clock);
    // On one thread the update waits for the next frame's correction and runs in its pass
    // (the same estimate; it is read once per frame, not twice: 0.1 ms per 640x512 frame). The
    // frame is kept for it (the caller's frame would not last: without the defect pass, now).
    if (update_fpn && uncorrected == &corrected_) {
      std::swap(fpn_pending_, corrected_);
      fpn_pending_valid_ = true;
      fpn_pending_noise_ = last_.noise_sigma;
    } else if (update_fpn) {
      fpn_.update(*uncorrected, last_.noise_sigma);
    }
  }
  tm.pyramid += lapMs(&clock);  // the estimate's update alone counts with the correction (image preparation)

  std::swap(pyr_prev_, pyr_cur_);
  std::swap(tmpl_prev_, tmpl_cur_);
  have_prev_ = true;
  after_freeze_ = false;
  t_prev_ = t;
  pruneImu(t);
  return output(t);
}

}  // namespace tptio
