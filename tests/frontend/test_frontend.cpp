// The frontend end to end on synthetic rotating-camera sequences: IMU prior, frozen frames,
// NUC-like photometric jumps, the OpenCV baseline, per-stage timings and loss counters.
#include <gtest/gtest.h>

#include <map>
#include <tuple>

#include "rotating_rig.h"
#include "synthetic_images.h"
#include "tptio/frontend/frontend.h"
#include "tptio/frontend/frozen_frame.h"
#include "tptio/frontend/gyro_prior.h"

namespace tptio {
namespace {

constexpr int kW = 640, kH = 512;
constexpr Timestamp kDt = 33'333'333;

using test::RotatingRig;

struct Check {
  int continued = 0;   ///< ids present in both frames
  int correct = 0;     ///< ... within 0.5 px of the truth
  double median_err = 1e9;
};

/// Compares the features of two consecutive outputs against the pure-rotation truth.
Check compare(const CameraModel& cam, const FrameFeatures& a, const FrameFeatures& b, const Mat3& R_c1_c0) {
  std::map<std::int64_t, Vec2> prev;
  for (const auto& f : a.features) prev[f.id] = f.uv;
  Check c;
  std::vector<double> errs;
  for (const auto& f : b.features) {
    auto it = prev.find(f.id);
    if (it == prev.end()) continue;
    ++c.continued;
    const auto truth = predictWithRotation(cam, R_c1_c0, it->second);
    const double e = truth ? (*truth - f.uv).norm() : 1e9;
    errs.push_back(e);
    if (e < 0.5) ++c.correct;
  }
  if (!errs.empty()) {
    std::sort(errs.begin(), errs.end());
    c.median_err = errs[errs.size() / 2];
  }
  return c;
}

// Fixed-pattern-noise corners are pinned to the sensor: they "track" with zero flow while the
// camera turns. They must be dropped and the detector kept off them, so that the feature budget
// goes to the scene.
TEST(Frontend, SensorPinnedCornersAreDroppedAndKeptOffTheDetector) {
  RotatingRig rig(31);
  std::vector<cv::Point> spots;  // bright 5x5 squares fixed on the sensor, far above the texture
  for (int k = 0; k < 24; ++k) spots.push_back({70 + (k % 6) * 100, 70 + (k / 6) * 110});
  const auto withPattern = [&](cv::Mat img) {
    for (const auto& p : spots) img(cv::Rect(p.x - 2, p.y - 2, 5, 5)) += cv::Scalar(3000);
    return img;
  };
  const auto nearSpots = [&](const FrameFeatures& f) {
    int n = 0;
    for (const auto& o : f.features)
      for (const auto& p : spots) n += (o.uv - Vec2(p.x, p.y)).norm() < 2.5;
    return n;
  };
  const Vec3 w(0.0, 0.012, 0.004);  // rad per frame: ~5 px of flow per frame at f = 400
  std::map<bool, int> near_last, correct_last;
  std::map<bool, long> pinned;
  for (const bool reject : {false, true}) {
    FrontendConfig cfg;
    cfg.reject_pinned = reject;
    auto fe = makeFrontend("radiometric", rig.camera(), SE3(), cfg);
    Mat3 R = Mat3::Identity();
    FrameFeatures prev = fe->process(0, withPattern(rig.render(R, 1, 0, 1)), {});
    EXPECT_GE(nearSpots(prev), 20) << "the pattern's corners are the strongest in the image";
    for (int k = 1; k <= 8; ++k) {
      const Mat3 Rn = R * so3::exp(w);
      const FrameFeatures f = fe->process(k * kDt, withPattern(rig.render(Rn, 1, 0, 1 + k)),
                                          RotatingRig::gyro(R, Rn, (k - 1) * kDt, k * kDt));
      if (k == 8) {
        near_last[reject] = nearSpots(f);
        correct_last[reject] = compare(rig.camera(), prev, f, Rn.transpose() * R).correct;
      }
      prev = f;
      R = Rn;
    }
    pinned[reject] = fe->totalLost().sensor_pinned;
  }
  EXPECT_EQ(pinned[false], 0);
  EXPECT_GE(pinned[true], 20);
  // Without the check the detector keeps picking the pattern (RANSAC drops each new track a
  // frame later); with it, the pattern's pixels stay masked.
  EXPECT_GE(near_last[false], 12);
  EXPECT_LE(near_last[true], 1);
  EXPECT_GE(correct_last[true], correct_last[false]) << "the freed budget goes to scene features";
  EXPECT_GE(correct_last[true], 60);
}

TEST(Frontend, ImuPriorRecoversALargeRotationWhereTrackingWithoutItFails) {
  RotatingRig rig(21);
  const Mat3 R0 = Mat3::Identity();
  const Mat3 R1 = so3::exp(Vec3(0.02, 11.0 * M_PI / 180.0, 0.01));  // ~78 px of flow in one frame
  const cv::Mat img0 = rig.render(R0, 1, 0, 1), img1 = rig.render(R1, 1, 0, 2);
  const auto imu = RotatingRig::gyro(R0, R1, 0, kDt);
  const Mat3 R_c1_c0 = R1.transpose() * R0;
  // Features still visible after the turn: those whose truth stays inside.
  for (const std::string name : {"radiometric-se2", "radiometric", "radiometric-noimu"}) {
    auto fe = makeFrontend(name, rig.camera(), SE3());
    const auto f0 = fe->process(0, img0, {});
    ASSERT_GE(f0.features.size(), 150u);
    const auto f1 = fe->process(kDt, img1, imu);
    int visible = 0;
    for (const auto& f : f0.features) {
      const auto p = predictWithRotation(rig.camera(), R_c1_c0, f.uv);
      visible += p && rig.camera().inImage(*p, 12.0);
    }
    const Check c = compare(rig.camera(), f0, f1, R_c1_c0);
    if (name == "radiometric-se2") {
      EXPECT_GE(c.correct, 0.9 * visible) << c.correct << " of " << visible;
      EXPECT_LT(c.median_err, 0.15);       // SE(2) does not model the perspective change fully
      EXPECT_LE(c.continued - c.correct, 0.03 * c.continued);  // (almost) nothing wrong kept
    } else if (name == "radiometric") {
      // Translation with the gyro's in-plane angle: the local rotation that the perspective
      // adds at 78 px of flow is not modelled (measured: median 0.17 px, 5 of 123 off > 0.5 px).
      EXPECT_GE(c.correct, 0.9 * visible) << c.correct << " of " << visible;
      EXPECT_LT(c.median_err, 0.2);
      EXPECT_LE(c.continued - c.correct, 0.06 * c.continued);
    } else {
      EXPECT_LT(c.correct, 0.3 * visible) << "tracking without the prior should fail here";
    }
  }
}

TEST(Frontend, GyroBiasIsSubtractedInThePrior) {
  RotatingRig rig(22);
  const Mat3 R1 = so3::exp(Vec3(0, 15.0 * M_PI / 180.0, 0));
  const cv::Mat img0 = rig.render(Mat3::Identity(), 1, 0, 1), img1 = rig.render(R1, 1, 0, 2);
  auto imu = RotatingRig::gyro(Mat3::Identity(), R1, 0, kDt);
  const Vec3 bias(0.0, -3.0, 0.0);  // a wrong 3 rad/s on y would ruin the prior if not removed
  for (auto& s : imu) s.gyro += bias;
  auto fe = makeFrontend("radiometric", rig.camera(), SE3());
  const auto f0 = fe->process(0, img0, {});
  const auto f1 = fe->process(kDt, img1, imu, bias);
  const Check c = compare(rig.camera(), f0, f1, R1.transpose());
  EXPECT_GE(c.correct, 0.5 * f0.features.size());
  EXPECT_EQ(fe->gyroBias(), bias);
}

TEST(Frontend, FrozenFramesAreReportedAndSkipped) {
  RotatingRig rig(23);
  const Mat3 R1 = so3::exp(Vec3(0.004, 0.01, 0.0));
  const Mat3 R2 = so3::exp(Vec3(0.008, 0.06, 0.01));  // the rig kept turning during the freeze
  const cv::Mat img0 = rig.render(Mat3::Identity(), 1, 0, 1), img1 = rig.render(R1, 1, 0, 2),
                img2 = rig.render(R2, 1.0, 0, 3);
  auto fe = makeFrontend("radiometric", rig.camera(), SE3());
  const auto f0 = fe->process(0, img0, {});
  const auto f1 = fe->process(kDt, img1, RotatingRig::gyro(Mat3::Identity(), R1, 0, kDt));
  EXPECT_FALSE(f1.frozen);
  // Three repeats of img1 (the camera holds its last frame), while the gyro sees the turn.
  std::vector<ImuSample> during = RotatingRig::gyro(R1, R2, kDt, 5 * kDt);
  std::vector<ImuSample> part;
  for (int k = 2; k <= 4; ++k) {
    part.clear();
    for (const auto& s : during)
      if (s.t > (k - 1) * kDt && s.t <= k * kDt) part.push_back(s);
    const auto fz = fe->process(k * kDt, img1, part);
    EXPECT_TRUE(fz.frozen) << "frame " << k;
    EXPECT_TRUE(fz.features.empty());
    EXPECT_EQ(fz.t, k * kDt);
  }
  part.clear();
  for (const auto& s : during)
    if (s.t > 4 * kDt) part.push_back(s);
  const auto f5 = fe->process(5 * kDt, img2, part);
  EXPECT_FALSE(f5.frozen);
  EXPECT_EQ(fe->framesFrozen(), 3);
  const Check c = compare(rig.camera(), f1, f5, R2.transpose() * R1);
  EXPECT_GE(c.correct, 0.9 * f1.features.size());
  EXPECT_LT(c.median_err, 0.15);
  // Track lengths continue over the freeze: 1 (frame 0), 2 (frame 1), 3 (frame 5).
  int len3 = 0;
  for (const auto& f : f5.features) len3 += f.track_length == 3;
  EXPECT_GE(len3, 0.8 * f1.features.size());
}

TEST(FrozenFrameDetector, IdenticalFramesAreFrozenNoisyNewFramesAreNot) {
  const cv::Mat tex = test::makeTexture(320, 256, 5);
  FrozenFrameDetector d;
  EXPECT_FALSE(d.update(test::to16(tex, 8.0, 1)));  // first frame
  EXPECT_FALSE(d.update(test::to16(tex, 8.0, 2)));  // same scene, new noise: a real frame
  EXPECT_GT(d.lastDifference(), 5.0);
  EXPECT_NEAR(d.lastNoise(), 8.0, 3.0);
  const cv::Mat repeat = test::to16(tex, 8.0, 2);
  EXPECT_TRUE(d.update(repeat));
  EXPECT_TRUE(d.update(repeat));
  EXPECT_FALSE(d.update(test::to16(tex, 8.0, 3)));
}

TEST(FrozenFrameDetector, NoiseEstimateOf16BitImagesIsExactAndUnbiased) {
  // The 16-bit path runs in integers (vectorized); the float path is the reference. Odd sizes
  // exercise the scalar tails; the smooth texture leaves the noise as the only second difference.
  for (const cv::Size size : {cv::Size(640, 512), cv::Size(37, 11), cv::Size(3, 3)}) {
    const cv::Mat img = test::to16(test::makeTexture(size.width, size.height, 7), 6.0, 4);
    cv::Mat f;
    img.convertTo(f, CV_32F);
    for (int step : {1, 8}) EXPECT_EQ(estimateNoiseSigma(img, step), estimateNoiseSigma(f, step)) << size << " step " << step;
  }
  cv::Mat flat(512, 640, CV_16UC1, cv::Scalar(30000)), noise(512, 640, CV_32F);
  cv::RNG rng(3);
  rng.fill(noise, cv::RNG::NORMAL, 0.0, 20.0);
  cv::Mat noisy;
  cv::Mat(noise + 30000.0).convertTo(noisy, CV_16U);
  EXPECT_NEAR(estimateNoiseSigma(noisy, 8), 20.0, 0.5);
  // Saturated extremes (|kernel response| = 16 x 65535 per pixel) do not overflow.
  cv::Mat checker(64, 640, CV_16UC1);
  for (int y = 0; y < checker.rows; ++y)
    for (int x = 0; x < checker.cols; ++x) checker.at<std::uint16_t>(y, x) = ((x + y) & 1) ? 65535 : 0;
  cv::Mat cf;
  checker.convertTo(cf, CV_32F);
  EXPECT_EQ(estimateNoiseSigma(checker, 1), estimateNoiseSigma(cf, 1));
  EXPECT_GT(estimateNoiseSigma(checker, 1), 1e5);
}

TEST(Frontend, TracksSurviveANucLikeGainAndOffsetJump) {
  RotatingRig rig(24);
  const Mat3 R1 = so3::exp(Vec3(0.003, 0.012, 0.002)), R2 = so3::exp(Vec3(0.006, 0.024, 0.004));
  const cv::Mat img0 = rig.render(Mat3::Identity(), 1, 0, 1), img1 = rig.render(R1, 1, 0, 2);
  // 30% gain jump plus a level jump of 1500 counts.
  const cv::Mat img2 = rig.render(R2, 1.3, 1500.0, 3);
  for (const std::string name : {"radiometric", "radiometric-se2"}) {
    auto fe = makeFrontend(name, rig.camera(), SE3());
    fe->process(0, img0, {});
    const auto f1 = fe->process(kDt, img1, RotatingRig::gyro(Mat3::Identity(), R1, 0, kDt));
    const auto f2 = fe->process(2 * kDt, img2, RotatingRig::gyro(R1, R2, kDt, 2 * kDt));
    EXPECT_FALSE(f2.frozen);
    const Check c = compare(rig.camera(), f1, f2, R2.transpose() * R1);
    EXPECT_GE(c.correct, 0.9 * f1.features.size()) << name;
    EXPECT_LT(c.median_err, 0.15) << name;
  }
}

// The alignments of a frame run on FrontendConfig::threads threads: the tracks must be the same
// on any count (replay is deterministic), here through a rotation, a gain jump and new detections.
TEST(Frontend, TracksAreTheSameOnAnyThreadCount) {
  RotatingRig rig(29);
  std::vector<std::vector<FrameFeatures>> runs;
  for (int threads : {1, 2, 3}) {
    FrontendConfig cfg;
    cfg.threads = threads;
    auto fe = makeFrontend("radiometric", rig.camera(), SE3(), cfg);
    std::vector<FrameFeatures> out;
    Mat3 R = Mat3::Identity();
    out.push_back(fe->process(0, rig.render(R, 1, 0, 1), {}));
    for (int k = 1; k < 8; ++k) {
      const Mat3 Rn = R * so3::exp(Vec3(0.002 * k, 0.015, -0.003));
      out.push_back(fe->process(k * kDt, rig.render(Rn, k < 5 ? 1.0 : 1.3, 0, 1 + k),
                                RotatingRig::gyro(R, Rn, (k - 1) * kDt, k * kDt)));
      R = Rn;
    }
    runs.push_back(out);
  }
  ASSERT_GT(runs[0].back().features.size(), 50u);
  for (std::size_t r = 1; r < runs.size(); ++r)
    for (std::size_t k = 0; k < runs[0].size(); ++k) {
      const auto& a = runs[0][k].features;
      const auto& b = runs[r][k].features;
      ASSERT_EQ(a.size(), b.size()) << "frame " << k;
      for (std::size_t i = 0; i < a.size(); ++i) {
        EXPECT_EQ(a[i].id, b[i].id);
        EXPECT_EQ(a[i].uv, b[i].uv) << "frame " << k << " feature " << a[i].id;
        EXPECT_EQ(a[i].track_length, b[i].track_length);
      }
    }
}

// Frame-to-frame templates carry each step's error into the track, and a sensor-fixed pattern
// pulls every step toward zero motion: on weak texture the track slides off its point. The anchor
// template (the track's first patch, FrontendConfig::anchor_templates) is not moved by that pull.
// A slow pan over a low-contrast scene with column stripes and a pixel pattern on the sensor (no
// fixed-pattern correction, so the pattern stays): the tracks alive over all 40 frames must end
// nearer their points with the anchor than without it.
TEST(Frontend, AnchorTemplatesKeepTracksOnTheirPointsOverAFixedPattern) {
  RotatingRig rig(31, 640, 512, 400.0, 60.0);  // texture std 60 counts
  cv::Mat pattern(512, 640, CV_32F);
  cv::RNG rng(5);
  rng.fill(pattern, cv::RNG::NORMAL, 0.0, 6.0);  // pixel offsets
  for (int c = 0; c < 640; ++c) pattern.col(c) += rng.gaussian(6.0);  // column stripes
  const int frames = 40;
  std::map<bool, double> median_drift;
  for (bool anchors : {false, true}) {
    FrontendConfig cfg;
    cfg.fpn_correction.enabled = false;
    cfg.anchor_templates = anchors;
    auto fe = makeFrontend("radiometric", rig.camera(), SE3(), cfg);
    std::vector<Mat3> R(frames);
    std::map<std::int64_t, std::pair<int, Vec2>> birth;  // id -> first frame, pixel
    std::vector<double> drift;
    for (int k = 0; k < frames; ++k) {
      R[k] = so3::exp(Vec3(0.0005 * k, 0.002 * k, 0.0));  // ~0.8 px per frame
      cv::Mat img = rig.view(R[k]) + pattern;
      const auto out = fe->process(k * kDt, test::to16(img, 4.0, 100 + k),
                                   k ? RotatingRig::gyro(R[k - 1], R[k], (k - 1) * kDt, k * kDt) : std::vector<ImuSample>{});
      for (const auto& f : out.features) {
        birth.emplace(f.id, std::make_pair(k, f.uv));
        if (k != frames - 1 || birth[f.id].first != 0) continue;
        // The point at infinity seen at the first pixel, in this frame: R_ck_c0 = R_k^T R_0.
        const auto truth = predictWithRotation(rig.camera(), R[k].transpose() * R[0], birth[f.id].second);
        if (truth) drift.push_back((f.uv - *truth).norm());
      }
    }
    ASSERT_GE(drift.size(), 20u) << "anchors " << anchors;
    std::sort(drift.begin(), drift.end());
    median_drift[anchors] = drift[drift.size() / 2];
  }
  EXPECT_LT(median_drift[true], 0.5 * median_drift[false]) << "without " << median_drift[false] << " px, with "
                                                           << median_drift[true] << " px";
  EXPECT_LT(median_drift[true], 0.5);
}

TEST(Frontend, ASceneCutEndsAllTracks) {
  // Frame 1 shows a different world: forward-backward, ZNCC and RANSAC must end (almost) every
  // track, and the reasons are counted.
  RotatingRig rig(27), other(28);
  const Mat3 R1 = so3::exp(Vec3(0.003, 0.01, 0.0));
  auto fe = makeFrontend("radiometric", rig.camera(), SE3());
  const auto f0 = fe->process(0, rig.render(Mat3::Identity(), 1, 0, 1), {});
  const auto f1 = fe->process(kDt, other.render(R1, 1, 0, 2), RotatingRig::gyro(Mat3::Identity(), R1, 0, kDt));
  std::map<std::int64_t, int> ids;
  for (const auto& f : f0.features) ids[f.id] = 1;
  int continued = 0;
  for (const auto& f : f1.features) continued += ids.count(f.id);
  EXPECT_LT(continued, 0.05 * f0.features.size());
  const auto& lost = fe->lastStats().lost;
  EXPECT_GE(lost.total(), 0.95 * f0.features.size());
  EXPECT_GT(lost.forward_backward + lost.low_zncc + lost.not_converged, 0);
  EXPECT_EQ(fe->totalLost().total(), lost.total());
}

TEST(Frontend, LostTracksAreRecordedWithTheirReasonAndCandidate) {
  // With record_lost_tracks, every loss (except merges) is listed once, for a track of the
  // previous frame, with its previous pixel; on a scene cut the candidates are far from the truth.
  RotatingRig rig(27), other(28);
  const Mat3 R1 = so3::exp(Vec3(0.003, 0.01, 0.0));
  FrontendConfig cfg;
  cfg.record_lost_tracks = true;
  for (const std::string name : {"radiometric", "opencv-lk"}) {
    auto fe = makeFrontend(name, rig.camera(), SE3(), cfg);
    const auto f0 = fe->process(0, rig.render(Mat3::Identity(), 1, 0, 1), {});
    EXPECT_TRUE(fe->lastStats().lost_tracks.empty());
    fe->process(kDt, other.render(R1, 1, 0, 2), RotatingRig::gyro(Mat3::Identity(), R1, 0, kDt));
    const auto& st = fe->lastStats();
    std::map<std::int64_t, Vec2> before;
    for (const auto& f : f0.features) before[f.id] = f.uv;
    TrackLossCounts counted;
    int with_candidate = 0, candidate_far = 0;
    for (const auto& l : st.lost_tracks) {
      ASSERT_EQ(before.count(l.id), 1u) << name;
      EXPECT_LT((before[l.id] - l.uv_prev).norm(), 1e-3) << name;
      EXPECT_EQ(l.length, 1);
      switch (l.reason) {
        case LossReason::OutOfImage: ++counted.out_of_image; break;
        case LossReason::NotConverged: ++counted.not_converged; break;
        case LossReason::LowZncc: ++counted.low_zncc; break;
        case LossReason::BadTemplate: ++counted.bad_template; break;
        case LossReason::ForwardBackward: ++counted.forward_backward; break;
        case LossReason::Geometric: ++counted.geometric; break;
        case LossReason::Crowded: ++counted.crowded; break;
        case LossReason::LkFailed: ++counted.lk_failed; break;
        case LossReason::SensorPinned: ++counted.sensor_pinned; break;
      }
      if (!l.has_candidate) continue;
      ++with_candidate;
      const auto truth = predictWithRotation(rig.camera(), R1.transpose(), l.uv_prev);
      candidate_far += !truth || (*truth - l.uv_candidate).norm() > 1.0;
    }
    EXPECT_EQ(static_cast<long>(st.lost_tracks.size()), st.lost.total() - st.lost.crowded) << name;
    EXPECT_EQ(counted.forward_backward, st.lost.forward_backward) << name;
    EXPECT_EQ(counted.not_converged, st.lost.not_converged) << name;
    EXPECT_EQ(counted.geometric, st.lost.geometric) << name;
    EXPECT_EQ(counted.lk_failed, st.lost.lk_failed) << name;
    EXPECT_EQ(counted.sensor_pinned, st.lost.sensor_pinned) << name;
    EXPECT_GT(with_candidate, 0.5 * st.lost_tracks.size()) << name;
    EXPECT_GE(candidate_far, 0.9 * with_candidate) << name;
  }
  // Off by default.
  auto fe = makeFrontend("radiometric", rig.camera(), SE3());
  fe->process(0, rig.render(Mat3::Identity(), 1, 0, 1), {});
  fe->process(kDt, other.render(R1, 1, 0, 2), RotatingRig::gyro(Mat3::Identity(), R1, 0, kDt));
  EXPECT_GT(fe->lastStats().lost.total(), 0);
  EXPECT_TRUE(fe->lastStats().lost_tracks.empty());
}

TEST(Frontend, NeighboursFlowRecoversTracksWhereTheGyroPredictionIsFarOff) {
  // The gyro reports no rotation while the camera turned (as if the prediction missed a large
  // image motion, e.g. translation parallax over a NUC freeze): only the tracks whose coarse
  // level happens to reach the motion converge; the others get a second start from the residual
  // of their converged neighbours.
  RotatingRig rig(33);
  const Mat3 R1 = so3::exp(Vec3(0.0, 0.09, 0.0));  // ~36 px of image motion
  const auto still = RotatingRig::gyro(Mat3::Identity(), Mat3::Identity(), 0, kDt);
  auto run = [&](bool retry) {
    FrontendConfig cfg;
    cfg.retry_from_neighbours = retry;
    cfg.retry_only_after_freeze = false;  // no freeze here
    cfg.geometric_check = GeometricCheck::None;  // the 2-point check would trust the wrong gyro
    auto fe = makeFrontend("radiometric", rig.camera(), SE3(), cfg);
    const auto f0 = fe->process(0, rig.render(Mat3::Identity(), 1, 0, 1), still);
    const auto f1 = fe->process(kDt, rig.render(R1, 1, 0, 2), still);
    int visible = 0;
    for (const auto& f : f0.features) {
      const auto p = predictWithRotation(rig.camera(), R1.transpose(), f.uv);
      visible += p && rig.camera().inImage(*p, 12.0);
    }
    Check c = compare(rig.camera(), f0, f1, R1.transpose());
    return std::make_tuple(visible, c, fe->lastStats().retried_ok);
  };
  const auto [visible_off, off, saved_off] = run(false);
  const auto [visible_on, on, saved_on] = run(true);
  EXPECT_EQ(saved_off, 0);
  EXPECT_LT(off.correct, 0.8 * visible_off) << "the far-off prediction should defeat part of the tracks";
  EXPECT_GE(on.correct, 0.8 * visible_on);  // measured: 122 of 145 (23 without the second start)
  EXPECT_GE(on.correct, 3 * off.correct);
  EXPECT_GE(saved_on, on.correct - off.correct);
  // Forward-backward alone guards here (no geometric check): few continued tracks are off by > 0.5 px.
  EXPECT_LE(on.continued - on.correct, 0.08 * on.continued);
}

TEST(Frontend, NoRedetectionWhereFreshTracksJustFailed) {
  // A static scene with one region that alternates between two unrelated textures (a stand-in
  // for the occlusion corners of the simulator: the detector likes them, no tracker can follow
  // them). Without the cool-down the detector refills that region every frame and every new track
  // dies at once; with it, the region is left alone after the first failures and the budget
  // goes to trackable features elsewhere, which then live on.
  RotatingRig rig(31);
  const cv::Rect region(400, 100, 200, 200);
  const cv::Mat base = test::makeTexture(kW, kH, 31, 400.0);
  const cv::Mat texture[2] = {test::makeTexture(region.width, region.height, 41, 1500.0),
                              test::makeTexture(region.width, region.height, 42, 1500.0)};
  auto frame = [&](int k) {
    cv::Mat f = base.clone();
    texture[k % 2].copyTo(f(region));
    return test::to16(f, 8.0, 100 + k);
  };
  auto inRegion = [&](const Vec2& uv) { return region.contains(cv::Point(int(uv.x()), int(uv.y()))); };
  struct Result {
    long born_in_region = 0;    // new ids inside the region, frames 4..11
    long outside_before = 0, outside_continued = 0;
  };
  auto run = [&](int cooldown, bool grid = false, int min_tracks = 0) {
    FrontendConfig cfg;
    cfg.cooldown_frames = cooldown;
    cfg.cooldown_min_tracks = min_tracks;
    cfg.detection_grid_cols = grid ? 8 : 0;  // the grid alone also caps the region's share
    cfg.detection_grid_rows = 6;
    auto fe = makeFrontend("radiometric", rig.camera(), SE3(), cfg);
    Result res;
    std::map<std::int64_t, Vec2> prev;
    for (int k = 0; k < 12; ++k) {
      const auto ff = fe->process(k * kDt, frame(k), {});
      std::map<std::int64_t, Vec2> cur;
      for (const auto& f : ff.features) {
        cur[f.id] = f.uv;
        if (k >= 4 && f.track_length == 1 && inRegion(f.uv)) ++res.born_in_region;
      }
      if (k >= 4)
        for (const auto& [id, uv] : prev)
          if (!inRegion(uv)) {
            ++res.outside_before;
            res.outside_continued += cur.count(id);
          }
      prev = std::move(cur);
    }
    return res;
  };
  const Result off = run(0), on = run(30);
  EXPECT_GE(off.born_in_region, 8 * 8) << "the region should attract detections every frame";
  EXPECT_LE(on.born_in_region, off.born_in_region / 4) << on.born_in_region << " vs " << off.born_in_region;
  ASSERT_GT(on.outside_before, 8 * 80);
  EXPECT_GE(on.outside_continued, 0.98 * on.outside_before);
  // Without it the region's strong corners take the whole budget and starve the rest of the image.
  EXPECT_GT(on.outside_before, 2 * off.outside_before);
  // Below its track floor the cool-down stays off (where tracks are few every candidate counts).
  const Result floor = run(30, false, 1000);
  EXPECT_EQ(floor.born_in_region, off.born_in_region);
  EXPECT_EQ(floor.outside_before, off.outside_before);
  // The detection grid (an option) caps the region's cells at their share of the budget, so
  // the rest of the image is not starved even without the cool-down.
  const Result grid = run(0, true);
  EXPECT_GT(grid.outside_before, 2 * off.outside_before) << grid.outside_before << " vs " << off.outside_before;
  EXPECT_LT(grid.born_in_region, off.born_in_region);
}

TEST(Frontend, OpenCvBaselineTracksSmallMotionAndReportsTimings) {
  RotatingRig rig(25);
  const Mat3 R1 = so3::exp(Vec3(0.003, 0.01, 0.0));
  const cv::Mat img0 = rig.render(Mat3::Identity(), 1, 0, 1), img1 = rig.render(R1, 1, 0, 2);
  auto fe = makeFrontend("opencv-lk", rig.camera(), SE3());
  EXPECT_EQ(fe->name(), "opencv-lk");
  const auto f0 = fe->process(0, img0, {});
  EXPECT_GT(f0.features.size(), 100u);
  EXPECT_LE(f0.features.size(), 160u);
  const auto f1 = fe->process(kDt, img1, {});
  const Check c = compare(rig.camera(), f0, f1, R1.transpose());
  EXPECT_GE(c.correct, 0.8 * f0.features.size());
  EXPECT_GT(fe->lastStats().timings.tracking, 0.0);
  EXPECT_THROW(makeFrontend("nope", rig.camera(), SE3()), std::invalid_argument);
}

TEST(Frontend, OutputIsConsistentAndLimited) {
  RotatingRig rig(26);
  auto fe = makeFrontend("radiometric", rig.camera(), SE3());
  Mat3 R = Mat3::Identity();
  FrameFeatures prev;
  for (int k = 0; k < 5; ++k) {
    const Mat3 Rn = so3::exp(Vec3(0.002 * k, 0.01 * k, 0.0));
    const auto ff = fe->process(k * kDt, rig.render(Rn, 1, 0, 10 + k), RotatingRig::gyro(R, Rn, (k - 1) * kDt, k * kDt));
    R = Rn;
    EXPECT_LE(ff.features.size(), 160u);
    std::map<std::int64_t, int> prev_len;
    for (const auto& f : prev.features) prev_len[f.id] = f.track_length;
    for (const auto& f : ff.features) {
      // xy is the undistorted normalized point of uv.
      const Vec2 back = rig.camera().normalizedToPixel(f.xy);
      EXPECT_LT((back - f.uv).norm(), 1e-6);
      auto it = prev_len.find(f.id);
      EXPECT_EQ(f.track_length, it == prev_len.end() ? 1 : it->second + 1);
    }
    const auto& st = fe->lastStats();
    EXPECT_GE(st.timings.pyramid, 0.0);
    if (k > 0) {
      EXPECT_GT(st.tracked, 100);
    }
    prev = ff;
  }
}

}  // namespace
}  // namespace tptio

namespace tptio {
namespace {

// detection_interval: an expensive detector runs only every N frames while the frame keeps
// enough tracks; below detection_min_fraction x max_features it runs at once.
TEST(Frontend, DetectionIntervalSkipsFramesWhileTracksLast) {
  RotatingRig rig(37);
  auto run = [&](int interval, double min_fraction) {
    FrontendConfig cfg;
    cfg.detection_interval = interval;
    cfg.detection_min_fraction = min_fraction;
    auto fe = makeFrontend("radiometric", rig.camera(), SE3(), cfg);
    std::vector<int> detected_in;  // frames with fresh detections
    Mat3 R = Mat3::Identity();
    for (int k = 0; k < 13; ++k) {
      // A steady pan: ~10 px per frame, tracks leave at one edge and leave room for new ones.
      const Mat3 Rn = k == 0 ? R : Mat3(R * so3::exp(Vec3(0.0, 0.025, 0.0)));
      const auto ff = fe->process(k * kDt, rig.render(Rn, 1, 0, 1 + k),
                                  k == 0 ? std::vector<ImuSample>{} : RotatingRig::gyro(R, Rn, (k - 1) * kDt, k * kDt));
      R = Rn;
      for (const auto& f : ff.features)
        if (f.track_length == 1) {
          detected_in.push_back(k);
          break;
        }
    }
    return detected_in;
  };
  const auto every = run(1, 0.5), third = run(3, 0.0), starved = run(3, 1.01);
  EXPECT_GE(every.size(), 12u);  // room opens every frame
  EXPECT_EQ(third, (std::vector<int>{0, 3, 6, 9, 12}));
  EXPECT_EQ(starved, every);  // never enough tracks: every frame, as without the interval
}

}  // namespace
}  // namespace tptio

namespace tptio {
namespace {

// One hot object sets Shi-Tomasi's relative floor (quality_level x the strongest corner), and the
// weak texture around it gets no detection: a mine's lights beside its bare walls. A starved frame
// detects once more with the floor lowered, up to starvation_min_features.
TEST(Frontend, AStarvedFrameDetectsAgainBelowTheRelativeFloor) {
  cv::Mat scene = test::makeTexture(kW, kH, 5, 40.0);
  scene(cv::Rect(300, 220, 40, 40)) += cv::Scalar(1500);  // a hot square: four strong corners
  const cv::Mat image = test::to16(scene, 2.0, 3);
  RotatingRig rig(41);
  auto count = [&](int starvation_min) {
    FrontendConfig cfg;
    cfg.starvation_min_features = starvation_min;
    auto fe = makeFrontend("radiometric", rig.camera(), SE3(), cfg);
    const auto ff = fe->process(0, image, {});
    int far_from_square = 0;
    for (const auto& f : ff.features)
      far_from_square += f.uv.x() < 280 || f.uv.x() > 360 || f.uv.y() < 200 || f.uv.y() > 280;
    return std::make_tuple(static_cast<int>(ff.features.size()), far_from_square, fe->lastStats().starvation_detections);
  };
  const auto [n_off, far_off, extra_off] = count(0);
  const auto [n_on, far_on, extra_on] = count(30);
  EXPECT_LT(n_off, 15);  // the square's corners and a few more
  EXPECT_EQ(extra_off, 0);
  EXPECT_GE(n_on, 30);
  EXPECT_GE(far_on, far_off + 15);  // the new ones lie on the weak texture
  EXPECT_EQ(extra_on, n_on - n_off);
}

}  // namespace
}  // namespace tptio
