// Google Benchmark microbenchmarks of the per-frame kernels: the frontend's image preparation,
// the radiometric KLT (AVX2 against the scalar reference kernels), the Shi-Tomasi response
// (ours against cv::cornerMinEigenVal), and the backend's preintegration, factors and
// marginalization. Pairs that compare an implementation with its baseline run in the same
// process, so read their ratio, not the absolute times (this machine is shared):
//   build/release/bench_kernels --benchmark_repetitions=5 --benchmark_report_aggregates_only=true
// End-to-end per-frame figures come from `tptio bench tracking|backend|pipeline`.
#include <benchmark/benchmark.h>
#include <ceres/ceres.h>

#include <memory>
#include <opencv2/imgproc.hpp>
#include <random>
#include <vector>

#include "tptio/backend/factors.h"
#include "tptio/backend/preintegration.h"
#include "tptio/core/lie.h"
#include "tptio/core/simd.h"
#include "tptio/frontend/defect_pixels.h"
#include "tptio/frontend/fpn_correction.h"
#include "tptio/frontend/frozen_frame.h"
#include "tptio/frontend/image_pyramid.h"
#include "tptio/frontend/klt_tracker.h"
#include "tptio/frontend/shi_tomasi.h"

namespace {

using namespace tptio;
using namespace tptio::backend;

constexpr int kWidth = 640, kHeight = 512;
constexpr int kFeatures = 160;  // the paper's tracking test

/// A thermal-like 16-bit frame: smooth blobs and edges a few hundred counts deep on an offset
/// of 8000 counts, white noise of ~8 counts, a few defective pixels. `shift` moves the scene.
cv::Mat thermalFrame(cv::Point2f shift, unsigned seed) {
  static const cv::Mat scene = [] {
    cv::Mat s(kHeight + 64, kWidth + 64, CV_32F);
    cv::RNG rng(7);
    rng.fill(s, cv::RNG::NORMAL, 0.0, 1.0);
    cv::GaussianBlur(s, s, cv::Size(0, 0), 3.0);
    cv::Mat big;
    cv::GaussianBlur(s, big, cv::Size(0, 0), 12.0);
    s = 4000.0f * s + 20000.0f * big;
    for (int k = 0; k < 60; ++k) {  // warm objects with sharp outlines: corners
      const cv::Point c(rng.uniform(0, s.cols), rng.uniform(0, s.rows));
      cv::rectangle(s, c, c + cv::Point(rng.uniform(8, 40), rng.uniform(8, 40)), cv::Scalar(rng.uniform(-400, 400)), -1);
    }
    return s;
  }();
  // dst(x) = scene(x + 32 - shift): the content moves by +shift.
  const cv::Mat M = (cv::Mat_<double>(2, 3) << 1, 0, 32 - shift.x, 0, 1, 32 - shift.y);
  cv::Mat warped;
  cv::warpAffine(scene, warped, M, cv::Size(kWidth, kHeight), cv::INTER_LINEAR | cv::WARP_INVERSE_MAP);
  cv::Mat noise(warped.size(), CV_32F);
  cv::RNG rng(seed);
  rng.fill(noise, cv::RNG::NORMAL, 0.0, 8.0);
  cv::Mat out;
  cv::Mat(warped + noise + 8000.0f).convertTo(out, CV_16U);
  for (int k = 0; k < 40; ++k) out.at<unsigned short>(rng.uniform(0, kHeight), rng.uniform(0, kWidth)) = 65000;
  return out;
}

/// The kFeatures strongest Shi-Tomasi corners at least 16 px apart and 40 px from the border.
std::vector<Eigen::Vector2f> corners(const cv::Mat& image16) {
  cv::Mat f;
  image16.convertTo(f, CV_32F);
  std::vector<cv::Point2f> pts;
  cv::Mat mask = cv::Mat::zeros(f.size(), CV_8U);
  mask(cv::Rect(40, 40, kWidth - 80, kHeight - 80)).setTo(255);
  cv::goodFeaturesToTrack(f, pts, kFeatures, 1e-4, 16, mask, 5);
  std::vector<Eigen::Vector2f> out;
  for (const auto& p : pts) out.emplace_back(p.x, p.y);
  return out;
}

// ---- frontend: image preparation ----

/// Arg 1: the AVX2 pass (medians only where a replacement is possible); arg 0: the reference
/// (cv::medianBlur, then the replacement). The same output.
void BM_DefectPixels(benchmark::State& state) {
  const cv::Mat img = thermalFrame({0, 0}, 1);
  cv::Mat out, scratch;
  DefectPixelConfig config;
  config.simd = state.range(0) == 1;
  state.SetLabel(config.simd && cpuHasAvx2Fma() ? "avx2" : "cv::medianBlur (reference)");
  for (auto _ : state) benchmark::DoNotOptimize(correctDefectivePixels(img, out, config, &scratch));
}
BENCHMARK(BM_DefectPixels)->Arg(0)->Arg(1)->Unit(benchmark::kMillisecond);

void BM_FpnCorrect(benchmark::State& state) {
  FpnCorrector fpn;
  for (int k = 0; k < 5; ++k) fpn.update(thermalFrame({2.0f * k, 0}, k + 1), 8.0);
  const cv::Mat img = thermalFrame({0, 0}, 9);
  cv::Mat out;
  for (auto _ : state) {
    fpn.correct(img, out);
    benchmark::DoNotOptimize(out.data);
  }
}
BENCHMARK(BM_FpnCorrect)->Unit(benchmark::kMillisecond);

void BM_FpnUpdate(benchmark::State& state) {
  FpnCorrector fpn;
  const cv::Mat img = thermalFrame({0, 0}, 9);
  for (auto _ : state) fpn.update(img, 8.0);
}
BENCHMARK(BM_FpnUpdate)->Unit(benchmark::kMillisecond);

void BM_FrozenFrameCheck(benchmark::State& state) {
  const cv::Mat a = thermalFrame({0, 0}, 1), b = thermalFrame({1.5f, 0.5f}, 2);
  FrozenFrameDetector frozen;
  std::size_t k = 0;
  for (auto _ : state) benchmark::DoNotOptimize(frozen.update((k++ & 1) ? a : b));
}
BENCHMARK(BM_FrozenFrameCheck)->Unit(benchmark::kMillisecond);

void BM_NoiseEstimate(benchmark::State& state) {
  const cv::Mat img = thermalFrame({0, 0}, 1);
  for (auto _ : state) benchmark::DoNotOptimize(estimateNoiseSigma(img, 8));
}
BENCHMARK(BM_NoiseEstimate)->Unit(benchmark::kMillisecond);

void BM_PyramidBuild(benchmark::State& state) {
  const cv::Mat img = thermalFrame({0, 0}, 1);
  ImagePyramid pyr;
  for (auto _ : state) {
    pyr.build(img, 4);
    benchmark::DoNotOptimize(pyr.level(3).data);
  }
}
BENCHMARK(BM_PyramidBuild)->Unit(benchmark::kMillisecond);

/// The whole image preparation of a frame as RadiometricFrontend runs it on one thread
/// (frozen-frame test, defective pixels, the last frame's fixed-pattern update and this frame's
/// correction in one pass, pyramid), cycling over 8 different frames (5 MB) so that each arrives
/// cold in the cache, as a decoded frame does.
void BM_ImagePreparation(benchmark::State& state) {
  std::vector<cv::Mat> frames;
  for (int k = 0; k < 8; ++k) frames.push_back(thermalFrame({1.5f * k, 0.5f * k}, k + 1));
  FrozenFrameDetector frozen;
  FpnCorrector fpn;
  ImagePyramid pyr;
  cv::Mat corrected, previous, scratch;
  std::size_t k = 0;
  for (auto _ : state) {
    const cv::Mat& img = frames[k++ % frames.size()];
    benchmark::DoNotOptimize(frozen.update(img));
    correctDefectivePixels(img, corrected, {}, &scratch);
    // float level 0 directly (Shi-Tomasi and ThermalPoint take it)
    fpn.updateThenCorrectToFloat(previous.empty() ? nullptr : &previous, 8.0, corrected, pyr.base());
    pyr.buildFromBase(4);
    std::swap(previous, corrected);
    benchmark::DoNotOptimize(pyr.level(3).data);
  }
}
BENCHMARK(BM_ImagePreparation)->Unit(benchmark::kMillisecond);

// ---- frontend: Shi-Tomasi response, ours (arg 1) against OpenCV's (arg 0) ----

void BM_MinEigenResponse(benchmark::State& state) {
  cv::Mat f, r;
  thermalFrame({0, 0}, 1).convertTo(f, CV_32F);
  std::vector<float> scratch;
  const bool ours = state.range(0) == 1;
  state.SetLabel(ours ? "tptio::minEigenResponse" : "cv::cornerMinEigenVal (baseline)");
  for (auto _ : state) {
    if (ours)
      minEigenResponse(f, 5, r, &scratch);
    else
      cv::cornerMinEigenVal(f, r, 5, 3);
    benchmark::DoNotOptimize(r.data);
  }
}
BENCHMARK(BM_MinEigenResponse)->Arg(0)->Arg(1)->Unit(benchmark::kMillisecond);

// ---- frontend: KLT on 160 patches, AVX2 (arg 1) against the scalar reference (arg 0) ----

struct KltFixture {
  ImagePyramid prev, cur;
  std::vector<Eigen::Vector2f> pts;
  cv::Point2f shift{3.3f, -2.1f};
  KltFixture() {
    // The defective pixels replaced first, as the frontend does (else they are the strongest
    // corners, and they do not move).
    cv::Mat a, b;
    correctDefectivePixels(thermalFrame({0, 0}, 1), a, {});
    correctDefectivePixels(thermalFrame(shift, 2), b, {});
    prev.build(a, 4);
    cur.build(b, 4);
    pts = corners(a);
  }
};

const KltFixture& kltFixture() {
  static const KltFixture fx;
  return fx;
}

/// The default tracker, on the AVX2 kernels (state.range(0) == 1) or the scalar reference, and
/// room for the fixture's templates.
PatchTracker kltTracker(benchmark::State& state, PatchTemplates* tmpl) {
  KltConfig cfg;
  cfg.simd = state.range(0) == 1;
  PatchTracker tracker(cfg);
  tmpl->reset(kFeatures, kltFixture().prev.levels(), tracker.numPoints());
  state.SetLabel(tracker.usesSimd() ? "avx2" : "scalar");
  return tracker;
}

void BM_KltMakeTemplates(benchmark::State& state) {
  const KltFixture& fx = kltFixture();
  PatchTemplates tmpl;
  const PatchTracker tracker = kltTracker(state, &tmpl);
  for (auto _ : state)
    for (int i = 0; i < static_cast<int>(fx.pts.size()); ++i)
      benchmark::DoNotOptimize(tracker.makeTemplate(fx.prev, fx.pts[i], tmpl, i));
  state.counters["patches"] = static_cast<double>(fx.pts.size());
}
BENCHMARK(BM_KltMakeTemplates)->Arg(0)->Arg(1)->Unit(benchmark::kMicrosecond);

/// Forward alignment of every patch from a guess 2 px off the true shift, coarse-to-fine over
/// the 4 levels (what one frame's tracking costs before the backward check).
void BM_KltTrack(benchmark::State& state) {
  const KltFixture& fx = kltFixture();
  PatchTemplates tmpl;
  const PatchTracker tracker = kltTracker(state, &tmpl);
  for (int i = 0; i < static_cast<int>(fx.pts.size()); ++i) tracker.makeTemplate(fx.prev, fx.pts[i], tmpl, i);
  const Eigen::Vector2f guess_offset(fx.shift.x + 2.0f, fx.shift.y - 1.0f);
  int ok = 0, total = 0;
  for (auto _ : state) {
    for (int i = 0; i < static_cast<int>(fx.pts.size()); ++i) {
      const TrackResult r = tracker.track(fx.cur, tmpl, i, fx.pts[i] + guess_offset, 0.f, 3);
      ok += r.status == TrackStatus::Ok;
      ++total;
    }
  }
  state.counters["patches"] = static_cast<double>(fx.pts.size());
  state.counters["ok_ratio"] = total ? static_cast<double>(ok) / total : 0.0;
}
BENCHMARK(BM_KltTrack)->Arg(0)->Arg(1)->Unit(benchmark::kMicrosecond);

// ---- backend ----

/// 200 Hz readings of a body turning and accelerating smoothly.
std::vector<ImuSample> imuSamples(int n) {
  std::vector<ImuSample> s(n);
  for (int k = 0; k < n; ++k) {
    const double t = k * 0.005;
    s[k].t = static_cast<Timestamp>(1'000'000'000LL + k * 5'000'000LL);
    s[k].gyro = Vec3(0.3 * std::sin(2 * t), 0.2 * std::cos(3 * t), 0.5);
    s[k].accel = Vec3(0.4 * std::cos(2 * t), 0.1, 9.81 + 0.3 * std::sin(4 * t));
  }
  return s;
}

/// One keyframe interval at 200 Hz (0.33 s): what a new frame adds.
void BM_PreintegrationPush(benchmark::State& state) {
  const auto s = imuSamples(67);
  for (auto _ : state) {
    Preintegration pre(s[0], Vec3::Zero(), Vec3::Zero(), ImuNoise{});
    for (std::size_t k = 1; k < s.size(); ++k) pre.push(s[k]);
    benchmark::DoNotOptimize(pre.alpha().data());
  }
}
BENCHMARK(BM_PreintegrationPush)->Unit(benchmark::kMicrosecond);

void BM_PreintegrationRepropagate(benchmark::State& state) {
  const auto s = imuSamples(67);
  Preintegration pre(s[0], Vec3::Zero(), Vec3::Zero(), ImuNoise{});
  for (std::size_t k = 1; k < s.size(); ++k) pre.push(s[k]);
  double b = 0;
  for (auto _ : state) {
    b += 1e-4;
    pre.repropagate(Vec3(b, 0, 0), Vec3(0, b, 0));
    benchmark::DoNotOptimize(pre.alpha().data());
  }
}
BENCHMARK(BM_PreintegrationRepropagate)->Unit(benchmark::kMicrosecond);

std::vector<double> poseBlock(const Vec3& p, const Quat& q) {
  std::vector<double> a(kPoseSize);
  poseToArray(p, q, a.data());
  return a;
}

void BM_ImuFactorEvaluate(benchmark::State& state) {
  const auto s = imuSamples(67);
  Preintegration pre(s[0], Vec3::Zero(), Vec3::Zero(), ImuNoise{});
  for (std::size_t k = 1; k < s.size(); ++k) pre.push(s[k]);
  const ImuFactor f(&pre, Vec3(0, 0, -9.81));
  const auto p0 = poseBlock(Vec3::Zero(), Quat::Identity());
  const auto p1 = poseBlock(Vec3(0.3, 0.02, 0.01), so3::expQuat(Vec3(0.05, 0.03, 0.16)));
  const std::vector<double> sb0 = {1, 0, 0, 0.01, 0, 0, 0, 0.001, 0}, sb1 = {1.05, 0, 0, 0.01, 0, 0, 0, 0.001, 0};
  const double* params[4] = {p0.data(), sb0.data(), p1.data(), sb1.data()};
  double r[15], J0[15 * 7], J1[15 * 9], J2[15 * 7], J3[15 * 9];
  double* J[4] = {J0, J1, J2, J3};
  for (auto _ : state) benchmark::DoNotOptimize(f.Evaluate(params, r, J));
}
BENCHMARK(BM_ImuFactorEvaluate);

void BM_ReprojectionFactorEvaluate(benchmark::State& state) {
  const ReprojectionFactor f(Vec2(0.1, -0.2), Vec2(0.15, -0.1), Vec2(0.3, -0.1), Vec2(-0.2, 0.4), 460.0 / 1.5);
  const auto pi = poseBlock(Vec3(0.1, 0.2, 0.3), Quat(Eigen::AngleAxisd(0.3, Vec3(0, 0, 1))));
  const auto pj = poseBlock(Vec3(0.3, 0.1, 0.3), Quat(Eigen::AngleAxisd(0.35, Vec3(0, 0, 1))));
  const auto ex = poseBlock(Vec3(0.04, 0.015, 0.03), Quat::Identity());
  const double lambda = 0.25, td = 0.002;
  const double* params[5] = {pi.data(), pj.data(), ex.data(), &lambda, &td};
  double r[2], J0[14], J1[14], J2[14], J3[2], J4[2];
  double* J[5] = {J0, J1, J2, J3, J4};
  for (auto _ : state) benchmark::DoNotOptimize(f.Evaluate(params, r, J));
}
BENCHMARK(BM_ReprojectionFactorEvaluate);

/// Marginalizing the oldest of two frames: an IMU factor and `range(0)` reprojection factors
/// anchored in it (their inverse depths dropped with it), as when the window slides.
void BM_Marginalize(benchmark::State& state) {
  const int nf = static_cast<int>(state.range(0));
  const auto s = imuSamples(67);
  Preintegration pre(s[0], Vec3::Zero(), Vec3::Zero(), ImuNoise{});
  for (std::size_t k = 1; k < s.size(); ++k) pre.push(s[k]);
  auto p0 = poseBlock(Vec3::Zero(), Quat::Identity());
  auto p1 = poseBlock(Vec3(0.3, 0.02, 0.01), so3::expQuat(Vec3(0.05, 0.03, 0.16)));
  auto ex = poseBlock(Vec3(0.04, 0.015, 0.03), Quat::Identity());
  std::vector<double> s0 = {1, 0, 0, 0.01, 0, 0, 0, 0.001, 0}, s1 = {1.05, 0, 0, 0.01, 0, 0, 0, 0.001, 0};
  std::vector<double> td = {0.0};
  std::vector<std::vector<double>> lambda(nf, std::vector<double>(1));
  std::mt19937 rng(5);
  std::uniform_real_distribution<double> U(-0.4, 0.4);
  std::vector<ResidualBlockInfo> blocks;
  {
    ResidualBlockInfo rb;
    rb.cost = std::make_shared<ImuFactor>(&pre, Vec3(0, 0, -9.81));
    rb.blocks = {p0.data(), s0.data(), p1.data(), s1.data()};
    rb.drop = {0, 1};
    blocks.push_back(rb);
  }
  for (int k = 0; k < nf; ++k) {
    lambda[k][0] = 1.0 / (3.0 + 0.1 * k);
    const Vec2 xi(U(rng), U(rng));
    ResidualBlockInfo rb;
    rb.cost = std::make_shared<ReprojectionFactor>(xi, xi + Vec2(U(rng), U(rng)) * 0.1, Vec2::Zero(), Vec2::Zero(), 300.0);
    rb.loss = std::make_shared<ceres::CauchyLoss>(1.0);
    rb.blocks = {p0.data(), p1.data(), ex.data(), lambda[k].data(), td.data()};
    rb.drop = {0, 3};
    blocks.push_back(rb);
  }
  for (auto _ : state) {
    MarginalizationInfo info;
    for (const auto& b : blocks) info.add(b);
    benchmark::DoNotOptimize(info.marginalize());
  }
}
BENCHMARK(BM_Marginalize)->Arg(50)->Arg(150)->Unit(benchmark::kMicrosecond);

}  // namespace

BENCHMARK_MAIN();
