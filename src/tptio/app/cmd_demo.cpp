// `tptio demo [--out DIR] [--seed N] [--duration S] [--resolution WxH] [--frontend NAME] [--video]`:
// simulates the `demo` scenario into DIR/data, runs the odometry into DIR/run (with --video also
// DIR/run/tracks.mp4), evaluates and prints a summary. The README's main command.
#include <filesystem>
#include <iostream>

#include "tptio/app/command.h"
#include "tptio/core/error.h"
#include "tptio/core/log.h"
#include "tptio/odometry/config.h"
#include "tptio/odometry/run.h"
#include "tptio/app/progress.h"
#include "tptio/sim/simulator.h"

namespace tptio::app {
odometry::OdometryConfig resolveConfig(const std::string& config_path, const std::string& frontend, bool realtime,
                                       int max_frames);
namespace {
struct DemoArgs {
  std::string out = "tptio_demo", resolution, frontend, config, scenario = "demo";
  std::uint64_t seed = 1;
  double duration = -1;
  bool video = false;
};
void parseWxH(const std::string& s, int* w, int* h) {
  const auto x = s.find('x');
  try {
    if (x == std::string::npos) throw std::invalid_argument("");
    *w = std::stoi(s.substr(0, x));
    *h = std::stoi(s.substr(x + 1));
  } catch (const std::exception&) {
    throw InputError("--resolution: expected WxH, e.g. 640x512, got '" + s + "'");
  }
  if (*w < 32 || *h < 32) throw InputError("--resolution: at least 32x32");
}
}  // namespace

void addDemo(CLI::App& app, Registry& reg) {
  auto a = std::make_shared<DemoArgs>();
  auto* sub = app.add_subcommand("demo", "simulate the demo scenario, run the odometry on it, print the ATE");
  sub->add_option("--out", a->out, "output folder (data/ and run/ inside)")->capture_default_str();
  sub->add_option("--scenario", a->scenario, "scenario to simulate")->capture_default_str();
  sub->add_option("--seed", a->seed, "simulator seed")->capture_default_str();
  sub->add_option("--duration", a->duration, "seconds (default: the scenario's)");
  sub->add_option("--resolution", a->resolution, "WxH (default 640x512)");
  sub->add_option("--frontend", a->frontend, "frontend name");
  sub->add_option("--config", a->config, "tptio.yaml");
  sub->add_flag("--video", a->video, "also write the track video DIR/run/tracks.mp4 (PNG frames without ffmpeg)");
  reg.push_back({sub, [a] {
    namespace fs = std::filesystem;
    sim::SimConfig sc = sim::scenarioConfig(a->scenario);
    sc.seed = a->seed;
    if (a->duration > 0) sc.duration_s = a->duration;
    if (!a->resolution.empty()) parseWxH(a->resolution, &sc.camera.width, &sc.camera.height);
    const std::string data = (fs::path(a->out) / "data").string();
    const std::string run = (fs::path(a->out) / "run").string();
    {
      sim::Simulator simulator(sc);
      TPTIO_LOG(Info) << "demo: simulating '" << sc.scenario << "' (" << simulator.frameCount() << " frames "
                      << sc.camera.width << "x" << sc.camera.height << ", seed " << sc.seed << ") into " << data;
      sim::WriteOptions wo;
      wo.progress = true;
      sim::writeDataset(simulator, data, wo);
    }
    odometry::RunRequest req;
    req.dataset = data;
    req.out = run;
    req.config = resolveConfig(a->config, a->frontend, false, 0);
    if (a->video) req.track_video = (fs::path(run) / "tracks.mp4").string();
    req.track_video_options.fps = 0;  // the sequence's frame rate
    Progress progress("run", 0);
    const auto rep = odometry::runDataset(req, [&](std::size_t d, std::size_t t) {
      progress.setTotal(t);
      progress.update(d);
    });
    progress.finish();
    std::cout << "demo: scenario " << sc.scenario << ", frontend " << req.config.frontend_name << "\n"
              << odometry::formatSummary(rep);
    return rep.stats.valid > 0 ? 0 : static_cast<int>(kExitFailure);
  }});
}

}  // namespace tptio::app
