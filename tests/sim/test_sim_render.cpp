// Rendering and sensor tests: a known 3D point renders where the camera model projects it; the
// sensor's noise, FPN, drift and NUC statistics match their configuration.
#include <gtest/gtest.h>

#include <cmath>
#include <numeric>

#include "tptio/sim/render.h"
#include "tptio/sim/scenario.h"
#include "tptio/sim/sensor.h"
#include "tptio/sim/simulator.h"

using namespace tptio;
using namespace tptio::sim;

namespace {

Scene uniformRoom(float T) {
  Scene s;
  s.ambient_K = T;
  Material m;
  m.base_K = T;
  m.low_amp_K = m.fine_amp_K = m.patch_amp_K = 0;
  m.emissivity = 1.0f;
  const int id = s.addMaterial(m);
  const int mats[6] = {id, id, id, id, id, id};
  s.addRoom(Vec3f(-20, -20, -20), Vec3f(20, 20, 20), mats);
  return s;
}

double mean(const std::vector<double>& v) { return std::accumulate(v.begin(), v.end(), 0.0) / v.size(); }
double stdev(const std::vector<double>& v) {
  const double m = mean(v);
  double s = 0;
  for (double x : v) s += (x - m) * (x - m);
  return std::sqrt(s / (v.size() - 1));
}

}  // namespace

TEST(Render, HotSpotRendersWhereTheCameraProjectsIt) {
  for (Distortion dist : {Distortion::RadTan, Distortion::Equidistant}) {
    SimCameraConfig cc;
    cc.width = 320;
    cc.height = 256;
    cc.distortion = dist;
    const CameraModel cam = buildCamera(cc);
    Scene s = uniformRoom(294.0f);
    Material hot;
    hot.base_K = 330.0f;
    hot.low_amp_K = hot.fine_amp_K = 0;
    hot.emissivity = 1.0f;
    const int hid = s.addMaterial(hot);
    const SE3 T_w_c(so3::exp(Vec3(0.3, -0.5, 0.2)), Vec3(1.0, -2.0, 0.5));
    for (const Vec3& p_c : {Vec3(0.0, 0.0, 3.0), Vec3(1.2, -0.8, 3.0), Vec3(-1.4, 0.9, 2.5)}) {
      Scene scene = s;
      const Vec3 p_w = T_w_c * p_c;
      scene.addSphere(p_w.cast<float>(), 0.04f, hid, "hot spot");
      Renderer r(&scene, cam, 2);
      RenderOptions opt;
      opt.vignetting = 0;
      RenderBuffers out;
      r.render(T_w_c, nullptr, opt, &out);
      double sw = 0, su = 0, sv = 0;
      for (int y = 0; y < cam.height(); ++y)
        for (int x = 0; x < cam.width(); ++x) {
          const double w = out.temperature[y * cam.width() + x] - 294.0;
          if (w > 1.0) {
            sw += w;
            su += w * x;
            sv += w * y;
          }
        }
      ASSERT_GT(sw, 0) << "hot spot not visible";
      Vec2 uv;
      ASSERT_TRUE(cam.project(p_c, &uv));
      EXPECT_NEAR(su / sw, uv.x(), 0.2) << distortionName(dist) << " p_c=" << p_c.transpose();
      EXPECT_NEAR(sv / sw, uv.y(), 0.2) << distortionName(dist) << " p_c=" << p_c.transpose();
      // The depth at the projected pixel is the sphere's front surface.
      const int px = static_cast<int>(std::lround(uv.x())), py = static_cast<int>(std::lround(uv.y()));
      EXPECT_NEAR(out.depth[py * cam.width() + px], p_c.z() - 0.04, 0.01);
      // And ray casting that pixel returns a point on the sphere.
      const auto q = r.raycast(T_w_c, uv);
      ASSERT_TRUE(q.has_value());
      EXPECT_NEAR((*q - p_w).norm(), 0.04, 1e-3);
    }
  }
}

TEST(Render, OutputDoesNotDependOnThreadCount) {
  SimConfig cfg = scenarioConfig("demo");
  cfg.camera.width = 96;
  cfg.camera.height = 80;
  cfg.duration_s = 5;
  cfg.threads = 1;
  Simulator a(cfg);
  cfg.threads = 3;
  Simulator b(cfg);
  for (int k : {0, 80, 140}) {
    const SimFrame fa = a.frame(k), fb = b.frame(k);
    EXPECT_EQ(cv::norm(fa.image, fb.image, cv::NORM_INF), 0.0) << k;
  }
}

TEST(Sensor, TemporalNoiseMatchesNetd) {
  ThermalSensorConfig cfg;
  cfg.nuc_interval_max_s = 0;
  cfg.gain_event_rate_per_min = 0;
  const int w = 320, h = 256;
  ThermalSensor s(cfg, w, h, 5, 100.0);
  const std::vector<float> irr(w * h, 296.0f);
  std::vector<std::uint16_t> a(w * h), b(w * h);
  s.detect(irr, 10, 1.0, a.data());
  s.detect(irr, 11, 1.0, b.data());  // same time: identical FPN, new noise
  std::vector<double> d(w * h);
  for (int i = 0; i < w * h; ++i) d[i] = (static_cast<double>(a[i]) - b[i]) / std::sqrt(2.0);
  const double measured_K = stdev(d) / cfg.counts_per_kelvin;
  // Gaussian: no outliers beyond 6 sigma (a broken sampler gives NaN -> 0 counts, or spikes).
  for (double x : d) ASSERT_LT(std::abs(x), 6.5 * cfg.netd_K * cfg.counts_per_kelvin + 1.0);
  const double sd = stdev(d);
  double kurt = 0;
  for (double x : d) kurt += std::pow(x / sd, 4);
  EXPECT_NEAR(kurt / d.size(), 3.0, 0.15);  // Gaussian kurtosis
  // Rounding adds 1/12 count^2 to each frame's variance.
  const double expected_K = std::sqrt(std::pow(cfg.netd_K * cfg.counts_per_kelvin, 2) + 1.0 / 12) / cfg.counts_per_kelvin;
  EXPECT_NEAR(measured_K, expected_K, 0.03 * expected_K);
  EXPECT_NEAR(measured_K, cfg.netd_K, 0.1 * cfg.netd_K);
}

TEST(Sensor, FixedPatternMatchesConfiguration) {
  ThermalSensorConfig cfg;
  cfg.noise = false;
  cfg.nuc_interval_max_s = 0;
  cfg.gain_event_rate_per_min = 0;
  cfg.fpn_lowfreq_K = 0;
  cfg.fpn_column_K = 0.08;
  cfg.fpn_pixel_K = 0.05;
  const int w = 640, h = 256;
  ThermalSensor s(cfg, w, h, 9, 200.0);
  const std::vector<float> irr(w * h, static_cast<float>(cfg.reference_K));  // gain NU drops out
  std::vector<std::uint16_t> img(w * h), later(w * h);
  s.detect(irr, 0, 0.0, img.data());
  std::vector<double> col(w, 0.0);
  for (int x = 0; x < w; ++x) {
    for (int y = 0; y < h; ++y) col[x] += img[y * w + x];
    col[x] /= h;
  }
  const double k = cfg.counts_per_kelvin;
  EXPECT_NEAR(stdev(col) / k, cfg.fpn_column_K, 0.12 * cfg.fpn_column_K);
  std::vector<double> resid(w * h);
  for (int y = 0; y < h; ++y)
    for (int x = 0; x < w; ++x) resid[y * w + x] = img[y * w + x] - col[x];
  const double pix = std::sqrt(std::max(0.0, std::pow(stdev(resid), 2) - 1.0 / 12)) / k;
  EXPECT_NEAR(pix, cfg.fpn_pixel_K, 0.08 * cfg.fpn_pixel_K);
  // Drift: after one minute the offsets have moved by fpn_drift_K_per_min (std), plus a global
  // offset change of global_drift_K_per_min.
  s.detect(irr, 1, 60.0, later.data());
  std::vector<double> d(w * h);
  for (int i = 0; i < w * h; ++i) d[i] = static_cast<double>(later[i]) - img[i];
  EXPECT_NEAR(mean(d) / k, cfg.global_drift_K_per_min, 0.05);
  const double drift = std::sqrt(std::max(0.0, std::pow(stdev(d), 2) - 2.0 / 12)) / k;
  EXPECT_NEAR(drift, cfg.fpn_drift_K_per_min, 0.15 * cfg.fpn_drift_K_per_min);
}

TEST(Sensor, NucScheduleMatchesConfiguration) {
  const SimConfig cfg = scenarioConfig("nuc_storm");
  for (std::uint64_t seed : {1ULL, 2ULL, 3ULL}) {
    ThermalSensor s(cfg.sensor, 32, 32, seed, 120.0);
    const auto& e = s.nucEvents();
    ASSERT_GE(e.size(), 20u);
    EXPECT_GE(e.front().t_start, cfg.sensor.nuc_first_after_s);
    for (size_t i = 0; i < e.size(); ++i) {
      EXPECT_GE(e[i].duration, 0.2);
      EXPECT_LE(e[i].duration, 0.5);
      if (i > 0) {
        const double gap = e[i].t_start - (e[i - 1].t_start + e[i - 1].duration);
        EXPECT_GE(gap, 3.0);
        EXPECT_LE(gap, 5.0);
      }
    }
  }
}

TEST(Sensor, NucFreezesThenResetsPattern) {
  SimConfig cfg = scenarioConfig("nuc_storm");
  cfg.camera.width = 64;
  cfg.camera.height = 48;
  cfg.duration_s = 12;
  Simulator sim(cfg);
  const auto& nucs = sim.sensor().nucEvents();
  ASSERT_GE(nucs.size(), 2u);
  std::vector<SimFrame> frames;
  for (int k = 0; k < sim.frameCount(); ++k) frames.push_back(sim.frame(k));
  for (const NucEvent& e : nucs) {
    if (e.t_start + e.duration > cfg.duration_s - 0.1) break;
    int frozen = 0, first = -1;
    for (const auto& f : frames) {
      const double t = toSeconds(f.t_ns - cfg.epoch_ns);
      if (t >= e.t_start && t < e.t_start + e.duration) {
        EXPECT_TRUE(f.frozen);
        if (first < 0) first = f.index;
        ++frozen;
        // The camera repeats the last frame before the NUC, byte for byte.
        EXPECT_EQ(cv::norm(f.image, frames[first - 1].image, cv::NORM_INF), 0.0);
      }
    }
    // Repetition lasts the configured freeze (to one frame period).
    EXPECT_NEAR(frozen / cfg.camera.rate_hz, e.duration, 1.0 / cfg.camera.rate_hz + 1e-9);
    // The frame after the freeze is a fresh exposure of the next FPN epoch.
    const SimFrame& after = frames[first + frozen];
    EXPECT_FALSE(after.frozen);
    EXPECT_EQ(after.nuc_epoch, frames[first - 1].nuc_epoch + 1);
    EXPECT_GT(cv::norm(after.image, frames[first - 1].image, cv::NORM_INF), 0.0);
  }
  // Frozen frames are never at frame 0 and the non-frozen ones all differ from their successor.
  for (size_t k = 1; k < frames.size(); ++k) {
    if (!frames[k].frozen) {
      EXPECT_GT(cv::norm(frames[k].image, frames[k - 1].image, cv::NORM_INF), 0.0);
    }
  }
}

TEST(Sensor, LagSmearsFastMotion) {
  // High-frequency energy of a frame during a fast pan drops with the 10 ms time constant.
  SimConfig cfg = scenarioConfig("fast_rotation");
  cfg.camera.width = 160;
  cfg.camera.height = 128;
  cfg.sensor.noise = false;
  cfg.sensor.fpn = false;
  cfg.sensor.blur_sigma_px = 0;
  cfg.duration_s = 5;
  // Find the fastest-turning frame.
  Simulator probe(cfg);
  int best = 0;
  double wmax = 0;
  for (int k = 0; k < probe.frameCount(); ++k) {
    const double w = probe.motion(probe.frameTime(k)).omega_b.norm();
    if (w > wmax) {
      wmax = w;
      best = k;
    }
  }
  ASSERT_GT(wmax, 2.0);
  auto energy = [&](double tau) {
    SimConfig c = cfg;
    c.sensor.time_constant_s = tau;
    Simulator s(c);
    cv::Mat f;
    s.frame(best).image.convertTo(f, CV_64F);
    cv::Mat dx = f(cv::Rect(1, 0, f.cols - 1, f.rows)) - f(cv::Rect(0, 0, f.cols - 1, f.rows));
    return cv::norm(dx);
  };
  EXPECT_LT(energy(0.010), 0.85 * energy(0.0));
}

/// A lagged view of a hot spot 3 m ahead by a camera panned about y from -pan/2 (2 tau before the
/// frame) to +pan/2 (now), no optical blur: the centroid of the counts above the uniform 294 K
/// background (above 294 + threshold) as the fraction of the way from the spot's pixel now to
/// its pixel 2 tau ago, and that distance in px.
std::pair<double, double> lagCentroidFraction(int width, double pan_rad, double threshold_K) {
  SimCameraConfig cc;
  cc.width = width;
  cc.height = 128;
  cc.distortion = Distortion::None;
  const CameraModel cam = buildCamera(cc);
  Scene s = uniformRoom(294.0f);
  Material hot;
  hot.base_K = 330.0f;
  hot.low_amp_K = hot.fine_amp_K = 0;
  hot.emissivity = 1.0f;
  s.addSphere(Vec3f(0, 0, 3), width > 160 ? 0.04f : 0.05f, s.addMaterial(hot), "hot spot");
  ThermalSensorConfig sc;
  sc.blur_sigma_px = 0;
  ThermalSensor sensor(sc, cam.width(), cam.height(), 1, 10.0);
  EXPECT_NEAR(sensor.lagReference(), 0.02, 1e-12);
  const SE3 now(so3::exp(Vec3(0, 0.5 * pan_rad, 0)), Vec3::Zero());
  const SE3 past(so3::exp(Vec3(0, -0.5 * pan_rad, 0)), Vec3::Zero());
  Renderer r(&s, cam, 2);
  RenderOptions opt;
  opt.vignetting = 0;
  RenderBuffers buf;
  r.render(now, &past, opt, &buf);
  std::vector<float> irr;
  sensor.optics(buf, &irr);
  double sw = 0, su = 0;
  for (int y = 0; y < cam.height(); ++y)
    for (int x = 0; x < cam.width(); ++x) {
      const double w = std::max(0.0, irr[y * cam.width() + x] - 294.0 - threshold_K);
      sw += w;
      su += w * x;
    }
  Vec2 uv_now, uv_past;
  EXPECT_TRUE(cam.project(now.inverse() * Vec3(0, 0, 3), &uv_now));
  EXPECT_TRUE(cam.project(past.inverse() * Vec3(0, 0, 3), &uv_past));
  return {(su / sw - uv_now.x()) / (uv_past.x() - uv_now.x()), (uv_past - uv_now).norm()};
}

TEST(Sensor, LagTrailsTowardsWherePointsWere) {
  // A hot spot seen by a panning camera: the lagged image's blob lies between where the spot is
  // now and where it was 2 tau ago, closer to now (the exponential's mean is tau: half way; the
  // threshold cuts off some of the faint tail).
  const auto [frac, dist_px] = lagCentroidFraction(160, 0.08, 0.5);
  ASSERT_GT(dist_px, 5.0);
  EXPECT_GT(frac, 0.3);
  EXPECT_LT(frac, 0.6);
}

TEST(Sensor, LagDelaysTheImageByTauAtEverySpeed) {
  // Without a threshold the centroid sits where the spot was the kernel's mean delay ago: tau,
  // half way to 2 tau ago, whatever the speed (the speed chooses 4, 8, 16 or 32 kernel samples;
  // samples at the bins' medians instead of their means put it 0.46-0.49 of the way: 0.916-0.989
  // tau). SimFrame::T_w_c_seen is taken at this delay. Speeds where the smear's pixels all take
  // the same number of samples (between these a few pixels of the trail take the next count,
  // which moves the centroid by a few %).
  for (double pan_rad : {0.02, 0.03, 0.05, 0.2}) {
    const auto [frac, dist_px] = lagCentroidFraction(240, pan_rad, 0.0);
    EXPECT_NEAR(frac, 0.5, 0.01) << "pan " << pan_rad << " rad over 2 tau, " << dist_px << " px";
  }
}

// The diagnostics' ground truth of the fixed pattern (ThermalSensor::fixedPattern, with the
// gain non-uniformity's share of the frame) is what separates a frame from the same frame of a
// perfectly corrected sensor: the same seed without FPN, to the two roundings (1 count), in
// every FPN epoch.
TEST(Sensor, FixedPatternIsTheFrameMinusTheCorrectedFrame) {
  SimConfig cfg = scenarioConfig("nuc_storm");
  cfg.camera.width = 64;
  cfg.camera.height = 48;
  cfg.duration_s = 8;
  SimConfig clean = cfg;
  clean.sensor.fpn = false;
  Simulator sim(cfg), sim_clean(clean);
  ASSERT_FALSE(sim.sensor().nucEvents().empty());
  std::vector<float> pattern;
  int epochs_seen = 0, last_epoch = -1;
  double max_err = 0, pattern_std = 0;
  for (int k = 0; k < sim.frameCount(); k += 7) {
    const SimFrame f = sim.frame(k);
    if (f.frozen) continue;
    const SimFrame g = sim_clean.frame(k);
    sim.sensor().fixedPattern(toSeconds(f.source_t_ns - cfg.epoch_ns), &sim.lastIrradiance(), &pattern);
    ASSERT_EQ(pattern.size(), f.image.total());
    double s2 = 0;
    for (int y = 0; y < f.image.rows; ++y)
      for (int x = 0; x < f.image.cols; ++x) {
        const double d = double(f.image.at<std::uint16_t>(y, x)) - g.image.at<std::uint16_t>(y, x);
        const double p = pattern[static_cast<std::size_t>(y) * f.image.cols + x];
        max_err = std::max(max_err, std::abs(d - p));
        s2 += p * p;
      }
    pattern_std = std::max(pattern_std, std::sqrt(s2 / f.image.total()));
    if (f.nuc_epoch != last_epoch) ++epochs_seen, last_epoch = f.nuc_epoch;
  }
  EXPECT_GE(epochs_seen, 2);
  EXPECT_LE(max_err, 1.0 + 1e-3);
  EXPECT_GT(pattern_std, 2.0);  // counts: a pattern, not zeros (columns 0.04 K, pixels 0.03 K at 40 counts/K)
}
