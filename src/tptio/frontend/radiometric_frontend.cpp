#include "tptio/frontend/radiometric_frontend.h"

#include <chrono>

#include "tptio/core/log.h"
#include "tptio/frontend/detector_factory.h"
#include "tptio/frontend/gyro_prior.h"

namespace tptio {

namespace {
using Clock = std::chrono::steady_clock;
double msSince(Clock::time_point& t0) {
  const auto t1 = Clock::now();
  const double ms = std::chrono::duration<double, std::milli>(t1 - t0).count();
  t0 = t1;
  return ms;
}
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
      frozen_(config.frozen) {
  DetectorFactoryOptions dopts;
  dopts.model_path = config.detector_model;
  detector_ = makeDetector(config.detector, dopts);
  TPTIO_LOG(Debug) << "frontend " << name_ << ": warp " << toString(config.klt.warp) << ", photometric "
                   << toString(config.klt.photometric) << ", pattern " << toString(config.klt.pattern) << " ("
                   << tracker_.numPoints() << " samples), " << config.klt.levels << " levels, detector "
                   << detector_->name() << ", imu prior " << (config.use_imu_prior ? "on" : "off");
}

void RadiometricFrontend::detectNew(const cv::Mat& image) {
  const int capacity = manager_.freeCapacity();
  if (capacity <= 0) return;
  DetectorOptions opts;
  opts.max_keypoints = capacity;
  opts.nms_radius = config_.nms_radius;
  opts.border = config_.border;
  opts.threshold = config_.detector_threshold;
  const cv::Mat& mask = manager_.freeMask(image.cols, image.rows);
  const auto kps = detector_->detect(image, mask, opts);
  const auto added = manager_.addDetections(kps, image.cols, image.rows);
  if (added.empty()) return;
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
    tr.slot = next_slot_++;
    ++last_.detected;
  }
  manager_.keepOnly(keep_);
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
  tm.frozen_check = msSince(clock);
  if (frozen && have_prev_) {
    // Keep the previous frame as the reference; the gyro keeps integrating over the freeze.
    last_.frozen = true;
    FrameFeatures out;
    out.t = t;
    return out;
  }

  const int levels = std::max(1, config_.klt.levels);
  const cv::Mat* input = &image;
  if (config_.defect_pixels.enabled && (image.depth() == CV_16U || image.depth() == CV_8U)) {
    last_.defect_pixels = correctDefectivePixels(image, corrected_, config_.defect_pixels, &median_scratch_);
    input = &corrected_;
  }
  pyr_cur_.build(*input, levels);
  tm.pyramid = msSince(clock);
  const int n_points = tracker_.numPoints();
  // Slots are handed out in order: to every track that passes the alignment (some are dropped
  // later by RANSAC / crowding, their slots stay unused), then to the new detections.
  tmpl_cur_.reset(2 * std::max(1, config_.max_features), pyr_cur_.levels(), n_points);
  next_slot_ = 0;
  auto& tracks = manager_.tracks();

  if (have_prev_ && !tracks.empty()) {
    // --- prediction through the gyro rotation (infinite homography) ---
    const bool use_prior = config_.use_imu_prior && have_imu;
    const Mat3 R_c1_c0 = use_prior ? cameraRotation(t_prev_, t) : Mat3::Identity();
    const std::size_t n = tracks.size();
    pred_uv_.resize(n);
    pred_angle_.resize(n);
    for (std::size_t i = 0; i < n; ++i) {
      double a = 0;
      const Vec2 uv0 = tracks[i].uv.cast<double>();
      const auto p = use_prior ? predictWithRotation(camera_, R_c1_c0, uv0, &a) : std::optional<Vec2>(uv0);
      pred_uv_[i] = p ? *p : uv0;
      pred_angle_[i] = p ? a : 0.0;
    }
    tm.prediction = msSince(clock);

    // --- tracking: forward, new template, backward ---
    const int top = pyr_cur_.levels() - 1;
    const int fb_top = (config_.fb_levels > 0 ? std::min(config_.fb_levels, pyr_cur_.levels()) : pyr_cur_.levels()) - 1;
    const Mat3 R_c0_c1 = R_c1_c0.transpose();
    keep_.assign(n, 0);
    prev_uv_.resize(n);
    for (std::size_t i = 0; i < n; ++i) prev_uv_[i] = tracks[i].uv;
    auto& lost = last_.lost;
    // Counts the loss and, for the bench's diagnostics, records it (with the position the
    // tracker proposed, when there was one, so that the bench can tell right from wrong refusals).
    auto lose = [&](std::size_t i, LossReason why, const Eigen::Vector2f* candidate) {
      switch (why) {
        case LossReason::OutOfImage: ++lost.out_of_image; break;
        case LossReason::NotConverged: ++lost.not_converged; break;
        case LossReason::LowZncc: ++lost.low_zncc; break;
        case LossReason::BadTemplate: ++lost.bad_template; break;
        case LossReason::ForwardBackward: ++lost.forward_backward; break;
        case LossReason::Geometric: ++lost.geometric; break;
        case LossReason::Crowded: ++lost.crowded; break;
        case LossReason::LkFailed: ++lost.lk_failed; break;
      }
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
    for (std::size_t i = 0; i < n; ++i) {
      Track& tr = tracks[i];
      const TrackResult r = tracker_.track(pyr_cur_, tmpl_prev_, tr.slot, pred_uv_[i].cast<float>(),
                                           static_cast<float>(pred_angle_[i]), top);
      if (r.status != TrackStatus::Ok) {
        switch (r.status) {
          case TrackStatus::OutOfImage: lose(i, LossReason::OutOfImage, nullptr); break;
          case TrackStatus::NotConverged: lose(i, LossReason::NotConverged, &r.uv); break;
          case TrackStatus::LowZncc: lose(i, LossReason::LowZncc, &r.uv); break;
          default: lose(i, LossReason::BadTemplate, nullptr); break;
        }
        continue;
      }
      if (!camera_.inImage(r.uv.cast<double>(), 1.0)) {
        lose(i, LossReason::OutOfImage, nullptr);
        continue;
      }
      if (!tracker_.makeTemplate(pyr_cur_, r.uv, tmpl_cur_, next_slot_)) {
        lose(i, LossReason::BadTemplate, &r.uv);
        continue;
      }
      if (config_.forward_backward) {
        // The backward guess comes from the prior only (not from the forward answer), so the
        // check is an independent second alignment.
        double a = 0;
        const Vec2 uv1 = r.uv.cast<double>();
        const auto g = use_prior ? predictWithRotation(camera_, R_c0_c1, uv1, &a) : std::optional<Vec2>(uv1);
        const Vec2 guess = g ? *g : uv1;
        const TrackResult b =
            tracker_.track(pyr_prev_, tmpl_cur_, next_slot_, guess.cast<float>(), static_cast<float>(a), fb_top);
        if (b.status != TrackStatus::Ok || (b.uv - tr.uv).norm() > config_.fb_threshold_px) {
          lose(i, LossReason::ForwardBackward, &r.uv);
          continue;
        }
      }
      keep_[i] = 1;
      tr.uv = r.uv;
      tr.angle = r.angle;
      tr.slot = next_slot_++;
    }
    tm.tracking = msSince(clock);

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
    for (std::size_t i = 0; i < n; ++i)
      if (keep_[i]) ++tracks[i].length;
    manager_.keepOnly(keep_);
    lost.crowded += manager_.removeCrowded();
    last_.tracked = static_cast<int>(manager_.tracks().size());
    tm.rejection = msSince(clock);
  } else if (!tracks.empty()) {
    manager_.keepOnly(std::vector<std::uint8_t>(tracks.size(), 0));
  }

  // --- detection in the free regions ---
  detectNew(*input);
  tm.detection = msSince(clock);

  std::swap(pyr_prev_, pyr_cur_);
  std::swap(tmpl_prev_, tmpl_cur_);
  have_prev_ = true;
  t_prev_ = t;
  pruneImu(t);
  return output(t);
}

}  // namespace tptio
