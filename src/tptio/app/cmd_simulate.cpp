// `tptio simulate`: renders a thermal-inertial sequence into an EuRoC/ASL folder with Kalibr
// calibration files (see docs/simulator.md).
#include <cstdio>
#include <memory>
#include <string>

#include "tptio/app/command.h"
#include "tptio/app/progress.h"
#include "tptio/core/error.h"
#include "tptio/core/log.h"
#include "tptio/data/calibration.h"
#include "tptio/sim/simulator.h"

namespace tptio::app {

namespace {
struct SimulateArgs {
  bool list = false;
  std::string scenario = "demo", out, resolution, trajectory, imu, textures, distortion, extrinsic;
  std::uint64_t seed = 1;
  double duration = -1, rate = -1, timeshift = 0;
  bool depth = false, cam1 = false, clean = false, no_fpn = false, no_lag = false;
  int threads = 0;
};

void parseResolution(const std::string& s, int* w, int* h) {
  const auto x = s.find_first_of("xX");
  try {
    if (x == std::string::npos) throw std::invalid_argument("no x");
    size_t a = 0, b = 0;
    *w = std::stoi(s.substr(0, x), &a);
    *h = std::stoi(s.substr(x + 1), &b);
    if (a != x || b != s.size() - x - 1) throw std::invalid_argument("junk");
  } catch (const std::exception&) {
    throw InputError("--resolution: expected WxH, e.g. 640x512, got '" + s + "'");
  }
}
}  // namespace

void addSimulate(CLI::App& app, Registry& reg) {
  auto args = std::make_shared<SimulateArgs>();
  auto* sub = app.add_subcommand("simulate", "render a thermal-inertial sequence (EuRoC layout + Kalibr yaml)");
  sub->add_flag("--list", args->list, "list the scenarios and exit");
  sub->add_option("--scenario", args->scenario, "scenario name (see --list)")->capture_default_str();
  sub->add_option("--out", args->out, "output folder (EuRoC/ASL layout)");
  sub->add_option("--seed", args->seed, "random seed (same seed => byte-identical output)")->capture_default_str();
  sub->add_option("--duration", args->duration, "seconds (default: the scenario's; >= 5 for the suite)");
  sub->add_option("--resolution", args->resolution, "WxH (default 640x512)");
  sub->add_option("--rate", args->rate, "camera frame rate, Hz (default 30)");
  sub->add_option("--distortion", args->distortion, "radtan (default), equidistant or none");
  sub->add_option("--timeshift", args->timeshift, "Kalibr timeshift_cam_imu, s (t_imu = t_cam + shift)");
  sub->add_flag("--depth", args->depth, "also write ground-truth depth maps (mav0/depth0, uint16 mm)");
  sub->add_flag("--cam1", args->cam1, "also write a co-registered 8-bit visible camera (mav0/cam1)");
  sub->add_option("--trajectory", args->trajectory, "render along this trajectory (TUM or EuRoC csv, body in world)");
  sub->add_option("--imu", args->imu, "use this real IMU csv (EuRoC format) instead of simulating one");
  sub->add_option("--extrinsic", args->extrinsic,
                  "take T_cam_imu and timeshift from this Kalibr camchain.yaml or EuRoC cam sensor.yaml "
                  "(e.g. with --trajectory of a real rig)");
  sub->add_option("--textures", args->textures, "folder of 16-bit thermal images to use as wall textures");
  sub->add_flag("--clean", args->clean, "no temporal noise, no FPN, no NUC, no gain events, noise-free IMU");
  sub->add_flag("--no-fpn", args->no_fpn, "no fixed-pattern noise (a perfectly corrected sensor; for ablations)");
  sub->add_flag("--no-lag", args->no_lag, "no microbolometer lag (time constant 0: a sharp image at the stamp; for ablations)");
  sub->add_option("--threads", args->threads, "render threads (0 = all; output does not depend on it)");
  reg.push_back({sub, [args] {
    if (args->list) {
      for (const auto& s : sim::listScenarios()) std::printf("%-24s %s\n", s.name.c_str(), s.summary.c_str());
      return 0;
    }
    if (args->out.empty()) throw InputError("simulate: --out DIR is required (or --list)");
    sim::SimConfig cfg = sim::scenarioConfig(args->scenario);
    cfg.seed = args->seed;
    if (args->duration > 0) {
      if (args->duration < 0.5) throw InputError("--duration: must be at least 0.5 s");
      cfg.duration_s = args->duration;
    } else if (args->duration == 0 || (!args->trajectory.empty() && args->duration < 0)) {
      cfg.duration_s = 1e9;  // the whole given trajectory
    }
    if (!args->resolution.empty()) parseResolution(args->resolution, &cfg.camera.width, &cfg.camera.height);
    if (args->rate > 0) cfg.camera.rate_hz = args->rate;
    if (!args->distortion.empty()) cfg.camera.distortion = parseDistortion(args->distortion);
    cfg.camera.timeshift_cam_imu = args->timeshift;
    if (!args->extrinsic.empty()) {
      const bool euroc = args->extrinsic.find("sensor.yaml") != std::string::npos;
      const CameraCalibration c = euroc ? loadEurocCameraYaml(args->extrinsic) : loadCamchain(args->extrinsic);
      cfg.camera.T_c_i = c.T_c_i;
      if (args->timeshift == 0) cfg.camera.timeshift_cam_imu = c.timeshift_cam_imu;
    }
    cfg.depth = args->depth;
    cfg.cam1 = cfg.cam1 || args->cam1;
    cfg.trajectory_file = args->trajectory;
    cfg.imu_file = args->imu;
    cfg.textures_dir = args->textures;
    cfg.threads = args->threads;
    if (args->no_fpn) cfg.sensor.fpn = false;
    if (args->no_lag) cfg.sensor.time_constant_s = 0.0;
    if (args->clean) {
      cfg.sensor.noise = false;
      cfg.sensor.fpn = false;
      cfg.sensor.nuc_interval_max_s = 0;
      cfg.sensor.gain_event_rate_per_min = 0;
      cfg.sensor.global_drift_K_per_min = 0;
      cfg.imu.noise = false;
    }
    if (!args->imu.empty() && args->trajectory.empty())
      TPTIO_LOG(Warn) << "--imu without --trajectory: the images follow the scenario's motion, not the real IMU";
    sim::Simulator simulator(cfg);
    TPTIO_LOG(Info) << "simulate: scenario " << cfg.scenario << ", world '" << simulator.scene().name << "' ("
                    << simulator.scene().prims.size() << " primitives), " << simulator.frameCount() << " frames "
                    << cfg.camera.width << "x" << cfg.camera.height << " @ " << cfg.camera.rate_hz << " Hz, "
                    << simulator.config().duration_s << " s, seed " << cfg.seed << ", "
                    << simulator.sensor().nucEvents().size() << " NUC events";
    sim::WriteOptions wo;
    wo.progress = app::Progress::enabledByDefault();  // terminal only, hidden by --quiet
    const int n = sim::writeDataset(simulator, args->out, wo);
    TPTIO_LOG(Info) << "simulate: wrote " << n << " frames and " << simulator.imu().samples.size()
                    << " IMU samples to " << args->out;
    return 0;
  }});
}

}  // namespace tptio::app
