// `tptio bench pipeline [--scenarios a,b,...] [--frontends tp-klt,st-klt,st-lk] [--duration S]
//  [--resolution WxH] [--out DIR] [--config tptio.yaml]`: simulates each scenario (reused when
// DIR/<scenario>/data exists), runs the odometry in replay mode with each frontend ablation and
// prints per scenario and frontend: ATE RMSE (m, % of path), RPE per frame, resets, mean and 95th
// percentile time per frame and stage, real-time factor.
// Ablations: tp-klt = ThermalPoint + radiometric KLT, st-klt = Shi-Tomasi + radiometric KLT,
// st-lk = Shi-Tomasi + OpenCV LK on an 8-bit stretch (the VINS-like baseline).
#include <cstdio>
#include <filesystem>
#include <iostream>
#include <sstream>

#include "tptio/app/command.h"
#include "tptio/core/error.h"
#include "tptio/core/log.h"
#include "tptio/frontend/detector_factory.h"
#include "tptio/odometry/run.h"
#include "tptio/sim/simulator.h"

namespace tptio::app {
odometry::OdometryConfig resolveConfig(const std::string& config_path, const std::string& frontend, bool realtime,
                                       int max_frames);
namespace {
struct BenchArgs {
  std::string scenarios = "demo", frontends = "st-klt,st-lk", resolution, out = "tptio_bench_pipeline", config;
  double duration = -1;
  std::uint64_t seed = 1;
};
void applyAblation(const std::string& name, odometry::OdometryConfig* c) {
  if (name == "tp-klt") {
    c->frontend_name = "radiometric";
    c->frontend.detector = "thermalpoint";
  } else if (name == "st-klt") {
    c->frontend_name = "radiometric";
    c->frontend.detector = "shi-tomasi";
  } else if (name == "st-lk") {
    c->frontend_name = "opencv-lk";
    c->frontend.detector = "shi-tomasi";
  } else {
    c->frontend_name = name;  // any frontend name as is
  }
}
}  // namespace

void addBenchPipeline(CLI::App& app, Registry& reg) {
  auto a = std::make_shared<BenchArgs>();
  auto* sub = app.add_subcommand("pipeline", "end-to-end ATE/RPE/time per scenario and frontend");
  sub->add_option("--scenarios", a->scenarios, "comma-separated scenario names")->capture_default_str();
  sub->add_option("--frontends", a->frontends, "tp-klt, st-klt, st-lk or frontend names")->capture_default_str();
  sub->add_option("--duration", a->duration, "seconds per scenario (default: the scenario's)");
  sub->add_option("--resolution", a->resolution, "WxH (default 640x512)");
  sub->add_option("--seed", a->seed, "simulator seed")->capture_default_str();
  sub->add_option("--out", a->out, "work folder")->capture_default_str();
  sub->add_option("--config", a->config, "tptio.yaml");
  reg.push_back({sub, [a] {
    namespace fs = std::filesystem;
    struct Row {
      std::string scenario, frontend;
      odometry::RunReport rep;
      std::string error;
    };
    std::vector<Row> rows;
    for (const auto& sc_name : splitCommaList(a->scenarios)) {
      sim::SimConfig sc = sim::scenarioConfig(sc_name);
      sc.seed = a->seed;
      if (a->duration > 0) sc.duration_s = a->duration;
      if (!a->resolution.empty()) {
        const auto x = a->resolution.find('x');
        if (x == std::string::npos) throw InputError("--resolution: expected WxH");
        sc.camera.width = std::stoi(a->resolution.substr(0, x));
        sc.camera.height = std::stoi(a->resolution.substr(x + 1));
      }
      const fs::path data = fs::path(a->out) / sc_name / "data";
      if (!fs::exists(data / "mav0" / "cam0" / "data.csv")) {
        sim::Simulator simulator(sc);
        TPTIO_LOG(Info) << "bench pipeline: simulating " << sc_name << " (" << simulator.frameCount() << " frames)";
        sim::writeDataset(simulator, data.string(), {});
      }
      for (const auto& fe : splitCommaList(a->frontends)) {
        Row row{sc_name, fe, {}, {}};
        odometry::RunRequest req;
        req.dataset = data.string();
        req.out = (fs::path(a->out) / sc_name / ("run_" + fe)).string();
        req.config = resolveConfig(a->config, "", false, 0);
        applyAblation(fe, &req.config);
        try {
          row.rep = odometry::runDataset(req);
        } catch (const std::exception& e) {
          row.error = e.what();
          TPTIO_LOG(Warn) << "bench pipeline: " << sc_name << " / " << fe << ": " << e.what();
        }
        rows.push_back(std::move(row));
      }
    }
    std::printf("%-22s %-8s %9s %7s %9s %6s %6s %9s %9s %9s %9s %9s %6s\n", "scenario", "frontend", "ATE_m",
                "ATE_%", "RPE_m/f", "resets", "valid", "mean_ms", "p95_ms", "fe_mean", "fe_p95", "be_mean", "RTF");
    for (const auto& r : rows) {
      if (!r.error.empty()) {
        std::printf("%-22s %-8s  error: %s\n", r.scenario.c_str(), r.frontend.c_str(), r.error.c_str());
        continue;
      }
      const auto& e = r.rep.eval;
      const double rtf = r.rep.stats.wall_s > 0 ? r.rep.sequence_s / r.rep.stats.wall_s : 0.0;
      std::printf("%-22s %-8s %9.3f %7.2f %9.4f %6d %5.0f%% %9.2f %9.2f %9.2f %9.2f %9.2f %6.2f\n", r.scenario.c_str(),
                  r.frontend.c_str(), e ? e->ate_trans_m.rmse : NAN, e ? e->ate_percent_of_length : NAN,
                  e ? e->rpe_frame_trans_m.rmse : NAN, r.rep.stats.resets,
                  r.rep.stats.frames ? 100.0 * r.rep.stats.valid / r.rep.stats.frames : 0.0, r.rep.mean_total_ms,
                  r.rep.p95_total_ms, r.rep.mean_frontend_ms, r.rep.p95_frontend_ms, r.rep.mean_backend_ms, rtf);
    }
    return 0;
  }});
}

}  // namespace tptio::app
