#include "tptio/frontend/opencv_lk_frontend.h"

#include <algorithm>
#include <chrono>
#include <numeric>
#include <opencv2/calib3d.hpp>
#include <opencv2/imgproc.hpp>
#include <opencv2/video/tracking.hpp>

#include "tptio/core/log.h"
#include "tptio/core/stopwatch.h"

namespace tptio {

namespace {
using Clock = std::chrono::steady_clock;
}  // namespace

void stretchTo8Bit(const cv::Mat& image, cv::Mat& out8, EightBitStretch mode) {
  if (image.depth() == CV_8U) {
    image.copyTo(out8);
    return;
  }
  double lo = 0, hi = 0;
  if (mode == EightBitStretch::MinMax) {
    cv::minMaxLoc(image, &lo, &hi);
  } else {
    // Percentiles from a histogram of the 16-bit values (subsampled rows).
    std::vector<int> hist(65536, 0);
    long count = 0;
    for (int y = 0; y < image.rows; y += 2) {
      const auto* p = image.ptr<unsigned short>(y);
      for (int x = 0; x < image.cols; x += 2) {
        ++hist[p[x]];
        ++count;
      }
    }
    long acc = 0;
    const long c_lo = count / 100, c_hi = count - count / 100;
    bool lo_set = false;
    for (int v = 0; v < 65536; ++v) {
      acc += hist[v];
      if (!lo_set && acc > c_lo) {
        lo = v;
        lo_set = true;
      }
      if (acc >= c_hi) {
        hi = v;
        break;
      }
    }
  }
  const double range = std::max(1.0, hi - lo);
  image.convertTo(out8, CV_8U, 255.0 / range, -lo * 255.0 / range);  // saturate_cast clips
}

OpenCvLkFrontend::OpenCvLkFrontend(const CameraModel& camera, const SE3& T_c_i, const FrontendConfig& config)
    : Frontend(camera, T_c_i, config),
      manager_(FeatureManagerConfig{config.max_features, config.nms_radius, config.border, 0.0f}) {
  TPTIO_LOG(Info) << "frontend opencv-lk (baseline): 16-bit frames are stretched to an 8-bit view per frame ("
                  << (config.lk_stretch == EightBitStretch::MinMax ? "min-max" : "1-99 percentile")
                  << "), as VINS-Mono/OpenVINS users do; tracking runs on the 8-bit view";
}

FrameFeatures OpenCvLkFrontend::processFrame(Timestamp t, const cv::Mat& image, bool /*have_imu*/) {
  auto& tm = last_.timings;
  auto clock = Clock::now();
  stretchTo8Bit(image, cur8_, config_.lk_stretch);
  const cv::Size win(config_.lk_window, config_.lk_window);
  cv::buildOpticalFlowPyramid(cur8_, cur_pyr_, win, config_.lk_levels);
  tm.pyramid = lapMs(&clock);
  auto& tracks = manager_.tracks();
  const int W = image.cols, H = image.rows;

  if (have_prev_ && !tracks.empty()) {
    std::vector<cv::Point2f> p0(tracks.size()), p1;
    for (std::size_t i = 0; i < tracks.size(); ++i) p0[i] = {tracks[i].uv.x(), tracks[i].uv.y()};
    std::vector<uchar> status;
    std::vector<float> err;
    cv::calcOpticalFlowPyrLK(prev_pyr_, cur_pyr_, p0, p1, status, err, win, config_.lk_levels);
    std::vector<std::uint8_t> keep(tracks.size(), 0);
    auto lose = [&](std::size_t i, LossReason why) {
      last_.lost.add(why);
      if (!config_.record_lost_tracks) return;
      LostTrack l;
      l.id = tracks[i].id;
      l.reason = why;
      l.length = tracks[i].length;
      l.uv_prev = {p0[i].x, p0[i].y};
      l.has_candidate = true;
      l.uv_candidate = {p1[i].x, p1[i].y};
      last_.lost_tracks.push_back(l);
    };
    for (std::size_t i = 0; i < tracks.size(); ++i) {
      if (!status[i]) {
        lose(i, LossReason::LkFailed);
        continue;
      }
      // VINS inBorder: 1 px.
      if (p1[i].x < 1 || p1[i].y < 1 || p1[i].x >= W - 1 || p1[i].y >= H - 1) {
        lose(i, LossReason::OutOfImage);
        continue;
      }
      keep[i] = 1;
    }
    tm.tracking = lapMs(&clock);
    // VINS rejectWithF: undistort, map to a virtual camera with focal 460, F-RANSAC.
    std::vector<cv::Point2f> u0, u1;
    std::vector<int> idx;
    for (std::size_t i = 0; i < tracks.size(); ++i) {
      if (!keep[i]) continue;
      const auto a = camera_.pixelToNormalized(Vec2(p0[i].x, p0[i].y));
      const auto b = camera_.pixelToNormalized(Vec2(p1[i].x, p1[i].y));
      if (!a || !b) {
        keep[i] = 0;
        ++last_.lost.out_of_image;
        continue;
      }
      constexpr double kFocal = 460.0;
      u0.emplace_back(static_cast<float>(a->x() * kFocal + W / 2.0), static_cast<float>(a->y() * kFocal + H / 2.0));
      u1.emplace_back(static_cast<float>(b->x() * kFocal + W / 2.0), static_cast<float>(b->y() * kFocal + H / 2.0));
      idx.push_back(static_cast<int>(i));
      tracks[i].xy = *b;
    }
    if (u0.size() >= 8) {
      std::vector<uchar> inl;
      cv::setRNGSeed(7);
      cv::findFundamentalMat(u0, u1, cv::FM_RANSAC, config_.lk_fundamental_threshold_px, 0.99, inl);
      if (inl.size() == u0.size())
        for (std::size_t k = 0; k < idx.size(); ++k)
          if (!inl[k]) {
            keep[idx[k]] = 0;
            lose(idx[k], LossReason::Geometric);
          }
    }
    for (std::size_t i = 0; i < tracks.size(); ++i)
      if (keep[i]) {
        tracks[i].uv = {p1[i].x, p1[i].y};
        ++tracks[i].length;
      }
    manager_.keepOnly(keep);
    // VINS setMask: longest tracks first, drop those inside the circle of a longer one.
    {
      auto& tr = manager_.tracks();
      std::vector<int> order(tr.size());
      std::iota(order.begin(), order.end(), 0);
      std::stable_sort(order.begin(), order.end(), [&](int a, int b) { return tr[a].length > tr[b].length; });
      cv::Mat mask(H, W, CV_8UC1, cv::Scalar(255));
      std::vector<std::uint8_t> k2(tr.size(), 0);
      for (int i : order) {
        const cv::Point p(cvRound(tr[i].uv.x()), cvRound(tr[i].uv.y()));
        if (mask.at<uchar>(p) == 255) {
          k2[i] = 1;
          cv::circle(mask, p, config_.nms_radius, 0, -1);
        } else {
          ++last_.lost.crowded;
        }
      }
      manager_.keepOnly(k2);
    }
    last_.tracked = static_cast<int>(manager_.tracks().size());
    tm.rejection = lapMs(&clock);
  } else if (!tracks.empty()) {
    manager_.keepOnly(std::vector<std::uint8_t>(tracks.size(), 0));
  }

  // goodFeaturesToTrack in the free regions of the 8-bit view.
  const int capacity = manager_.freeCapacity();
  if (capacity > 0) {
    cv::Mat mask(H, W, CV_8UC1, cv::Scalar(255));
    for (const auto& tr : manager_.tracks())
      cv::circle(mask, cv::Point(cvRound(tr.uv.x()), cvRound(tr.uv.y())), config_.nms_radius, 0, -1);
    std::vector<cv::Point2f> corners;
    cv::goodFeaturesToTrack(cur8_, corners, capacity, config_.lk_quality_level, config_.nms_radius, mask);
    std::vector<Keypoint> kps;
    for (const auto& c : corners) kps.push_back({c.x, c.y, 1.0f});
    const auto added = manager_.addDetections(kps, W, H);
    std::vector<std::uint8_t> keep(manager_.tracks().size(), 1);
    for (int i : added) {
      auto& tr = manager_.tracks()[i];
      const auto xy = camera_.pixelToNormalized(tr.uv.cast<double>());
      if (!xy) {
        keep[i] = 0;
        continue;
      }
      tr.xy = *xy;
      ++last_.detected;
    }
    manager_.keepOnly(keep);
  }
  tm.detection = lapMs(&clock);

  std::swap(prev_pyr_, cur_pyr_);
  std::swap(prev8_, cur8_);
  have_prev_ = true;
  pruneImu(t);
  FrameFeatures out;
  out.t = t;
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

}  // namespace tptio
