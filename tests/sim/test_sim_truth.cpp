// Ground-truth image correspondences under the microbolometer lag (Simulator::seenCorrespondence).
#include <gtest/gtest.h>

#include <algorithm>
#include <cstdio>
#include <opencv2/imgproc.hpp>
#include <opencv2/video/tracking.hpp>
#include <vector>

#include "tptio/sim/simulator.h"

using namespace tptio;

namespace {
double median(std::vector<double> v) {
  std::nth_element(v.begin(), v.begin() + v.size() / 2, v.end());
  return v[v.size() / 2];
}
}  // namespace

TEST(SimulatorTruth, SeenPixelIsTheMiddleOfTheLagSmear) {
  sim::SimConfig cfg = sim::scenarioConfig("lab_loop");
  cfg.duration_s = 5;
  sim::Simulator lagged(cfg);
  cfg.sensor.time_constant_s = 0;
  sim::Simulator sharp(cfg);
  const Timestamp t = lagged.frameTime(90);
  const SE3 T_w_c = lagged.cameraPose(t);
  const Vec3 p = T_w_c * Vec3(0.3, -0.2, 4.0);  // in front of the camera
  Vec2 now, past;
  ASSERT_TRUE(lagged.camera().project(T_w_c.inverse() * p, &now));
  ASSERT_TRUE(lagged.camera().project(lagged.cameraPose(t - fromSeconds(2 * lagged.config().sensor.time_constant_s)).inverse() * p, &past));
  const auto seen = lagged.seenPixel(p, t), seen_sharp = sharp.seenPixel(p, t);
  ASSERT_TRUE(seen && seen_sharp);
  EXPECT_LT((*seen - 0.5 * (now + past)).norm(), 1e-9);
  EXPECT_LT((*seen_sharp - now).norm(), 1e-9);  // no lag: the projection at the timestamp
}

TEST(SimulatorTruth, LaggedImagesMoveAsTheSeenCorrespondenceSays) {
  // OpenCV's LK between consecutive noise-free lagged frames of lab_loop's walk: its flow
  // projected on the true flow is 1.000 of the seen correspondence's, but 0.988 of the one from
  // the poses tau before the exposures (SimFrame::T_w_c_seen), which ignores that the lag
  // shortens the walk's bounce (a smear along the path has its centre off the delayed pose
  // wherever the image motion is not uniform).
  sim::SimConfig cfg = sim::scenarioConfig("lab_loop");
  cfg.duration_s = 6;
  cfg.sensor.noise = false;
  cfg.sensor.fpn = false;
  sim::Simulator sim(cfg);
  std::vector<double> ratio_seen, ratio_delay;
  for (int k = 60; k + 1 < sim.frameCount(); k += 4) {
    const sim::SimFrame a = sim.frame(k), b = sim.frame(k + 1);
    cv::Mat a8, b8;
    double lo, hi;
    cv::minMaxLoc(a.image, &lo, &hi);
    a.image.convertTo(a8, CV_8U, 255.0 / (hi - lo), -lo * 255.0 / (hi - lo));
    b.image.convertTo(b8, CV_8U, 255.0 / (hi - lo), -lo * 255.0 / (hi - lo));
    std::vector<cv::Point2f> pa, pb;
    cv::goodFeaturesToTrack(a8, pa, 150, 0.01, 10, cv::Mat(), 5);
    if (pa.empty()) continue;
    std::vector<uchar> ok;
    std::vector<float> err;
    cv::calcOpticalFlowPyrLK(a8, b8, pa, pb, ok, err, cv::Size(21, 21), 3,
                             cv::TermCriteria(cv::TermCriteria::COUNT | cv::TermCriteria::EPS, 30, 0.001));
    for (std::size_t i = 0; i < pa.size(); ++i) {
      if (!ok[i]) continue;
      const Vec2 ua(pa[i].x, pa[i].y), ub(pb[i].x, pb[i].y);
      const auto seen = sim.seenCorrespondence(a.T_w_c_seen, a.source_t_ns, ua, b.T_w_c_seen, b.source_t_ns);
      const auto delay = sim.correspondence(a.T_w_c_seen, ua, b.T_w_c_seen);
      if (!seen || !delay) continue;
      const Vec2 step = *seen - ua, step_d = *delay - ua;
      if (step.norm() < 0.5 || (ub - *seen).norm() > 0.5) continue;  // moving, and not an outlier
      ratio_seen.push_back((ub - ua).dot(step) / step.squaredNorm());
      ratio_delay.push_back((ub - ua).dot(step_d) / step_d.squaredNorm());
    }
  }
  ASSERT_GT(ratio_seen.size(), 500u);
  std::printf("flow ratio, median over %zu steps: seen %.4f, delayed pose %.4f\n", ratio_seen.size(), median(ratio_seen),
              median(ratio_delay));
  EXPECT_NEAR(median(ratio_seen), 1.0, 0.004);
  EXPECT_LT(median(ratio_delay), 0.995);  // 0.9875 when written (seen: 1.0000)
}
