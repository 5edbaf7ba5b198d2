// `tptio bench faults [--scenario NAME] [--duration S] [--width W --height H] [--seed N]
//  [--faults name=SPEC;name=SPEC...] [--out DIR] [--config tptio.yaml]`: the odometry under
// injected faults (data/fault_injection.h). Simulates the scenario once (DIR/<scenario>_.../data,
// reused when present), runs it without faults (the nominal run) and with each fault in the same
// process (replay mode, DIR/.../run_<fault>/ with run.log and events.csv), and prints per fault:
// ATE RMSE (m, % of path), ratio to the nominal ATE, resets, failures (the run threw), frames
// posed, and whether the target holds (the run finishes and ATE <= 2x nominal).
// Default faults (times scale with the duration D): 10 % dropped frames, 3 frozen bursts of 0.5 s,
// a 2 s blackout at 0.25 D (uniform frames, and no frames), a 0.5 s IMU dropout at 0.6 D, 2 ms
// stamp jitter, a 20 ms camera-IMU time offset, and all of them together.
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <sstream>
#include <string>
#include <vector>

#include "tptio/app/command.h"
#include "tptio/core/error.h"
#include "tptio/core/log.h"
#include "tptio/data/fault_injection.h"
#include "tptio/odometry/run.h"
#include "tptio/sim/simulator.h"

namespace tptio::app {
odometry::OdometryConfig resolveConfig(const std::string& config_path, const std::string& frontend, bool realtime,
                                       int max_frames);
namespace {

struct FaultsArgs {
  std::string scenario = "demo", out = "tptio_bench_faults", config, faults;
  double duration = -1;
  int width = 0, height = 0;
  std::uint64_t seed = 1;
};

struct NamedFault {
  std::string name, spec;
};

std::string num(double v) {
  char b[32];
  std::snprintf(b, sizeof b, "%g", v);
  return b;
}

std::vector<NamedFault> defaultFaults(double duration_s) {
  const std::string blackout = "blackout=" + num(0.25 * duration_s) + ":2";
  const std::string imu = "imu_dropout=" + num(0.6 * duration_s) + ":0.5";
  return {{"drop10", "drop=0.1"},
          {"frozen", "frozen_bursts=3:0.5"},
          {"blackout", blackout},
          {"blackout_none", blackout + ":none"},
          {"imu_dropout", imu},
          {"accel_jump", "accel_bias_jump=" + num(0.5 * duration_s) + ":0.5:0:0"},
          {"jitter2ms", "jitter_ms=2"},
          {"offset20ms", "offset_ms=20"},
          {"all", "drop=0.1,frozen_bursts=3:0.5," + blackout + "," + imu + ",jitter_ms=2,offset_ms=20"}};
}

// "name=spec;name=spec" (a spec's own items are comma-separated).
std::vector<NamedFault> parseFaultList(const std::string& s) {
  std::vector<NamedFault> out;
  std::stringstream ss(s);
  std::string item;
  while (std::getline(ss, item, ';')) {
    if (item.empty()) continue;
    const auto eq = item.find('=');
    if (eq == std::string::npos || eq == 0)
      throw InputError("--faults: '" + item + "': expected NAME=SPEC (e.g. blackout=blackout=5:2)");
    NamedFault f{item.substr(0, eq), item.substr(eq + 1)};
    parseFaultSpec(f.spec);  // fail before simulating
    out.push_back(f);
  }
  return out;
}

}  // namespace

/// Shared by bench faults and soak: a scenario with the command line's overrides (<= 0: keep).
sim::SimConfig benchScenario(const std::string& name, std::uint64_t seed, double duration_s, int width, int height,
                             double rate_hz) {
  sim::SimConfig sc = sim::scenarioConfig(name);
  sc.seed = seed;
  if (duration_s > 0) sc.duration_s = duration_s;
  if (width > 0) sc.camera.width = width;
  if (height > 0) sc.camera.height = height;
  if (rate_hz > 0) sc.camera.rate_hz = rate_hz;
  if (sc.camera.width < 32 || sc.camera.height < 32) throw InputError("--width/--height: at least 32x32");
  return sc;
}

void addBenchFaults(CLI::App& app, Registry& reg) {
  auto a = std::make_shared<FaultsArgs>();
  auto* sub = app.add_subcommand("faults", "ATE, resets and failures under injected faults vs the nominal run");
  sub->add_option("--scenario", a->scenario, "simulator scenario")->capture_default_str();
  sub->add_option("--duration", a->duration, "seconds (default: the scenario's)");
  sub->add_option("--width", a->width, "image width (default: the scenario's, 640)");
  sub->add_option("--height", a->height, "image height (default: the scenario's, 512)");
  sub->add_option("--seed", a->seed, "simulator seed")->capture_default_str();
  sub->add_option("--faults", a->faults,
                  "NAME=SPEC;... (SPEC as `tptio run --inject`; default: drop, frozen bursts, blackout (uniform "
                  "and none), IMU dropout, jitter, offset, all)");
  sub->add_option("--out", a->out, "work folder (the simulated data is reused)")->capture_default_str();
  sub->add_option("--config", a->config, "tptio.yaml");
  reg.push_back({sub, [a] {
    namespace fs = std::filesystem;
    const sim::SimConfig sc = benchScenario(a->scenario, a->seed, a->duration, a->width, a->height, 0);
    std::vector<NamedFault> faults = a->faults.empty() ? defaultFaults(sc.duration_s) : parseFaultList(a->faults);
    faults.insert(faults.begin(), {"nominal", ""});

    const fs::path base = fs::path(a->out) / (a->scenario + "_" + std::to_string(sc.camera.width) + "x" +
                                              std::to_string(sc.camera.height) + "_" + num(sc.duration_s) + "s_seed" +
                                              std::to_string(sc.seed));
    const fs::path data = base / "data";
    if (!fs::exists(data / "mav0" / "cam0" / "data.csv")) {
      sim::Simulator simulator(sc);
      TPTIO_LOG(Info) << "bench faults: simulating " << a->scenario << " (" << simulator.frameCount() << " frames) into "
                      << data.string();
      sim::writeDataset(simulator, data.string(), {});
    }
    struct Row {
      NamedFault fault;
      odometry::RunReport rep;
      std::string error;
    };
    std::vector<Row> rows;
    for (const auto& f : faults) {
      Row row{f, {}, {}};
      odometry::RunRequest req;
      req.dataset = data.string();
      req.out = (base / ("run_" + f.name)).string();
      req.config = resolveConfig(a->config, "", false, 0);
      req.inject = f.spec;
      TPTIO_LOG(Info) << "bench faults: " << f.name << (f.spec.empty() ? "" : " [" + f.spec + "]");
      try {
        row.rep = odometry::runDataset(req);
      } catch (const std::exception& e) {  // a fault must never end the run: report it as a failure
        row.error = e.what();
        TPTIO_LOG(Error) << "bench faults: " << f.name << ": " << e.what();
      }
      rows.push_back(std::move(row));
    }

    const double nominal = rows[0].rep.eval ? rows[0].rep.eval->ate_trans_m.rmse : NAN;
    std::printf("scenario %s, %dx%d, %s s, seed %llu (replay mode; ATE posyaw-aligned)\n", a->scenario.c_str(),
                sc.camera.width, sc.camera.height, num(sc.duration_s).c_str(), static_cast<unsigned long long>(sc.seed));
    std::printf("%-14s %9s %7s %8s %6s %8s %14s %6s  %s\n", "fault", "ATE_m", "ATE_%", "x_nom", "resets", "failures",
                "frames_posed", "target", "spec");
    int missed = 0;
    for (const auto& r : rows) {
      const auto& e = r.rep.eval;
      const double ate = e ? e->ate_trans_m.rmse : NAN;
      const double ratio = ate / nominal;
      const bool ok = r.error.empty() && e && ratio <= 2.0;
      missed += !ok;
      char posed[32];
      std::snprintf(posed, sizeof posed, "%ld/%ld", r.rep.stats.valid, r.rep.stats.frames);
      std::printf("%-14s %9.3f %7.2f %8.2f %6d %8d %14s %6s  %s\n", r.fault.name.c_str(), ate,
                  e ? e->ate_percent_of_length : NAN, ratio, r.rep.stats.resets, r.error.empty() ? 0 : 1, posed,
                  ok ? "ok" : "MISSED", r.fault.spec.empty() ? "-" : r.fault.spec.c_str());
      if (!r.error.empty()) std::printf("%-14s   failure: %s\n", "", r.error.c_str());
      else if (!e) std::printf("%-14s   no evaluation: %s\n", "", r.rep.eval_error.c_str());
    }
    std::printf("target (issue 8): every run finishes, ATE <= 2x nominal: %s (%d of %zu missed); runs in %s\n",
                missed ? "MISSED" : "met", missed, rows.size() - 1, base.string().c_str());
    return 0;
  }});
}

}  // namespace tptio::app
