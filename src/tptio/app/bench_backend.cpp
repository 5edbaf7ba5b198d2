// `tptio bench backend DATASET [--config tptio.yaml] [--variant NAME=YAML]... [--reps N]`:
// the estimator alone, on one recorded frontend output, under several configurations.
//
// The frontend runs once (the --config's frontend, replay mode) and its per-frame features are
// kept; then every variant's estimator is fed the same features and IMU samples, `--reps` times,
// the variants interleaved (A B C A B C ...) so that a shared machine's load drifts over all of
// them alike. Per variant: ATE (posyaw, when the dataset has ground truth), resets, and the
// estimator's time per frame as thread CPU time (robust to other processes on the machine) and
// wall time, the solve and marginalization shares, and the ratio of CPU time to the first
// variant. A variant is YAML over the defaults, e.g. `--variant "it4=estimator: {max_iterations: 4}"`.
// The frontend's gyro-bias input came from the base run's estimator; the replays do not feed
// back into tracking (the features are the same for all).
#include <time.h>

#include <algorithm>
#include <cstdio>
#include <iostream>
#include <numeric>

#include "tptio/app/command.h"
#include "tptio/core/error.h"
#include "tptio/core/log.h"
#include "tptio/core/stopwatch.h"
#include "tptio/data/dataset.h"
#include "tptio/data/sequence.h"
#include "tptio/odometry/pipeline.h"
#include "tptio/results/eval.h"

namespace tptio::app {
odometry::OdometryConfig resolveConfig(const std::string& config_path, const std::string& frontend, bool realtime,
                                       int max_frames);
namespace {

double threadCpuMs() {
  timespec ts{};
  clock_gettime(CLOCK_THREAD_CPUTIME_ID, &ts);
  return ts.tv_sec * 1e3 + ts.tv_nsec * 1e-6;
}

double percentile(std::vector<double> v, double q) {
  if (v.empty()) return 0.0;
  const std::size_t k = std::min(v.size() - 1, static_cast<std::size_t>(q * (v.size() - 1) + 0.5));
  std::nth_element(v.begin(), v.begin() + static_cast<long>(k), v.end());
  return v[k];
}

double mean(const std::vector<double>& v) {
  return v.empty() ? 0.0 : std::accumulate(v.begin(), v.end(), 0.0) / static_cast<double>(v.size());
}

struct Variant {
  std::string name;
  odometry::OdometryConfig config;
  std::vector<double> cpu_ms, wall_ms, solve_ms, marg_ms, iterations, solves;  // per frame, over all reps
  double ate_m = -1, ate_pct = -1;
  double td_ms = 0;  ///< the time-offset estimate at the end
  int resets = 0;
  long valid = 0, frames = 0;
};

struct Recorded {
  std::vector<FrameFeatures> frames;
};

// One estimator pass over the recorded features; appends the timings, sets ATE and resets.
void replay(const Recorded& rec, const std::vector<ImuSample>& imu, const Trajectory& gt,
            const CameraCalibration& cam, const ImuCalibration& imu_cal, Variant* v) {
  backend::EstimatorConfig ec = v->config.estimator;
  ec.imu_noise = odometry::toImuNoise(imu_cal);
  backend::Estimator est(ec, cam.camera, cam.T_c_i);
  Trajectory traj;
  std::size_t next_imu = 0;
  long valid = 0;
  for (const FrameFeatures& ff : rec.frames) {
    const double c0 = threadCpuMs();
    const auto w0 = std::chrono::steady_clock::now();
    while (next_imu < imu.size() && imu[next_imu].t <= ff.t) est.addImu(imu[next_imu++]);
    const backend::FrameResult r = est.addFrame(ff);
    v->cpu_ms.push_back(threadCpuMs() - c0);
    v->wall_ms.push_back(msSince(w0));
    v->solve_ms.push_back(r.solve_ms);
    v->marg_ms.push_back(r.marginalization_ms);
    v->iterations.push_back(r.solver_iterations);
    v->solves.push_back(r.solves);
    if (r.valid) {
      traj.push_back({r.state.t, r.state.T_w_b});
      ++valid;
    }
  }
  v->resets = est.resetCount();
  v->td_ms = 1e3 * est.timeOffset();
  v->valid = valid;
  v->frames = static_cast<long>(rec.frames.size());
  if (!gt.empty()) {
    try {
      results::EvalOptions eo;
      eo.alignment = results::Alignment::PosYaw;
      const results::EvalResult e = results::evaluate(gt, traj, eo);
      v->ate_m = e.ate_trans_m.rmse;
      v->ate_pct = e.ate_percent_of_length;
    } catch (const InputError& e) {
      TPTIO_LOG(Warn) << "bench backend: " << v->name << ": no evaluation: " << e.what();
    }
  }
}

struct BackendArgs {
  std::string dataset, config, frontend;
  std::vector<std::string> variants;
  int reps = 3;
  int max_frames = 0;
};

}  // namespace

void addBenchBackend(CLI::App& app, Registry& reg) {
  auto a = std::make_shared<BackendArgs>();
  auto* sub = app.add_subcommand("backend", "the estimator alone on one recorded frontend output: time and ATE per configuration");
  sub->add_option("dataset", a->dataset, "EuRoC/ASL folder or ROS1 bag (calibration next to it)")->required();
  sub->add_option("--config", a->config, "tptio.yaml of the frontend run and of the first variant");
  sub->add_option("--frontend", a->frontend, "frontend name (overrides the config)");
  sub->add_option("--variant", a->variants, "NAME=YAML over the defaults, e.g. \"it4=estimator: {max_iterations: 4}\" (repeatable)");
  sub->add_option("--reps", a->reps, "estimator passes per variant (interleaved)")->capture_default_str();
  sub->add_option("--max-frames", a->max_frames, "stop after this many frames");
  reg.push_back({sub, [a] {
    const odometry::OdometryConfig base = resolveConfig(a->config, a->frontend, false, a->max_frames);
    auto seq = openSequence(a->dataset);
    const DatasetCalibration dc = loadDatasetCalibration(seq->calibrationFiles());
    if (!dc.camera) throw InputError(a->dataset + ": no camera calibration next to the dataset (camchain.yaml)");
    const CameraCalibration cam = *dc.camera;
    const ImuCalibration imu = dc.imu ? *dc.imu : ImuCalibration{};
    if (cam.timeshift_cam_imu != 0.0) {
      SequenceOptions so;
      so.dataset.timeshift_cam_imu = cam.timeshift_cam_imu;
      seq = openSequence(a->dataset, so);
    }
    std::vector<Variant> vars;
    Variant first;
    first.name = a->config.empty() ? "default" : a->config;
    first.config = base;
    vars.push_back(std::move(first));
    for (const std::string& spec : a->variants) {
      const auto eq = spec.find('=');
      if (eq == std::string::npos || eq == 0)
        throw InputError("--variant " + spec + ": expected NAME=YAML, e.g. \"it4=estimator: {max_iterations: 4}\"");
      Variant v;
      v.name = spec.substr(0, eq);
      v.config = odometry::parseOdometryConfig(spec.substr(eq + 1), "--variant " + v.name);
      vars.push_back(std::move(v));
    }

    Recorded rec;
    const odometry::RunStats st = odometry::runSequence(*seq, base, cam, imu, [&](const odometry::FrameRecord& r) {
      if (r.frame_features) rec.frames.push_back(*r.frame_features);
    });
    TPTIO_LOG(Info) << "bench backend: frontend " << base.frontend_name << " recorded " << rec.frames.size()
                    << " frames (" << st.frozen << " frozen)";
    std::vector<ImuSample> imu_samples(seq->imu().begin(), seq->imu().end());
    Trajectory gt;
    if (seq->hasGroundTruth())
      for (const auto& s : seq->groundTruth()) gt.push_back({s.t, s.T_w_b});

    for (int rep = 0; rep < std::max(1, a->reps); ++rep)
      for (auto& v : vars) replay(rec, imu_samples, gt, cam, imu, &v);

    const double base_cpu = percentile(vars.front().cpu_ms, 0.5);
    const double base_cpu_mean = mean(vars.front().cpu_ms);
    std::printf("estimator on %zu recorded frames (%s), %d passes per variant, interleaved; time per frame, ms\n",
                rec.frames.size(), a->dataset.c_str(), std::max(1, a->reps));
    std::printf("%-22s %8s %7s %7s %6s %7s %9s %9s %9s %9s %9s %9s %6s %6s %8s\n", "variant", "ATE_m", "ATE_%", "td_ms", "resets", "valid",
                "cpu_mean", "cpu_med", "cpu_p95", "wall_mean", "solve", "marg", "iters", "solves", "cpu_x");
    for (const auto& v : vars) {
      std::printf("%-22s %8.3f %7.2f %7.1f %6d %6.0f%% %9.2f %9.2f %9.2f %9.2f %9.2f %9.2f %6.1f %6.2f %8.2f\n", v.name.c_str(), v.ate_m,
                  v.ate_pct, v.td_ms, v.resets, v.frames ? 100.0 * v.valid / v.frames : 0.0, mean(v.cpu_ms),
                  percentile(v.cpu_ms, 0.5), percentile(v.cpu_ms, 0.95), mean(v.wall_ms), mean(v.solve_ms),
                  mean(v.marg_ms), mean(v.iterations), mean(v.solves), base_cpu_mean > 0 ? mean(v.cpu_ms) / base_cpu_mean : 0.0);
    }
    std::printf("cpu_x: mean thread CPU time relative to the first variant (median of the first: %.2f ms)\n", base_cpu);
    return 0;
  }});
}

}  // namespace tptio::app
