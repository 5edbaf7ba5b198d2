// `tptio bench simulate`: simulator throughput at 640x512 (frames per second, median of runs),
// per stage, with the writer (PNG encoding) measured separately.
#include <algorithm>
#include <chrono>
#include <cstdio>
#include <memory>
#include <string>
#include <thread>
#include <vector>

#include <opencv2/imgcodecs.hpp>

#include "tptio/app/command.h"
#include "tptio/sim/simulator.h"

namespace tptio::app {

namespace {
struct BenchSimArgs {
  std::vector<std::string> scenarios = {"demo", "lab_loop", "corridor_smoke_heavy", "mine_tunnel", "low_contrast_hall"};
  int frames = 30, runs = 5, threads = 0;
};
double median(std::vector<double> v) {
  std::sort(v.begin(), v.end());
  return v.empty() ? 0.0 : v[v.size() / 2];
}
}  // namespace

void addBenchSimulate(CLI::App& app, Registry& reg) {
  auto a = std::make_shared<BenchSimArgs>();
  auto* sub = app.add_subcommand("simulate", "simulator frames per second at 640x512 (table)");
  sub->add_option("--scenario", a->scenarios, "scenarios to time")->capture_default_str();
  sub->add_option("--frames", a->frames, "frames per run")->capture_default_str();
  sub->add_option("--runs", a->runs, "runs per scenario (median reported)")->capture_default_str();
  sub->add_option("--threads", a->threads, "render threads (0 = all)")->capture_default_str();
  reg.push_back({sub, [a] {
    using clock = std::chrono::steady_clock;
    const unsigned hw = std::max(1u, std::thread::hardware_concurrency());
    std::printf("tptio bench simulate: 640x512, %d frames per run, median of %d runs, %d thread(s) (%u hardware)\n",
                a->frames, a->runs, a->threads > 0 ? a->threads : static_cast<int>(hw), hw);
    std::printf("%-22s %10s %10s %12s %12s %8s\n", "scenario", "render fps", "+png fps", "ms/frame", "png ms/frame", "prims");
    for (const auto& name : a->scenarios) {
      sim::SimConfig cfg = sim::scenarioConfig(name);
      cfg.threads = a->threads;
      cfg.duration_s = std::max(cfg.duration_s, 10.0);
      sim::Simulator s(cfg);
      const int n = std::min(a->frames, s.frameCount());
      // Time frames from the middle of the sequence (the walk, not the static start).
      const int first = std::max(0, s.frameCount() / 3);
      std::vector<double> render_fps, png_ms;
      for (int r = 0; r < a->runs; ++r) {
        const auto t0 = clock::now();
        std::vector<uchar> buf;
        double enc = 0;
        for (int k = 0; k < n; ++k) {
          sim::SimFrame f = s.frame((first + k) % s.frameCount());
          if (r == 0 || k < 5) {
            const auto e0 = clock::now();
            cv::imencode(".png", f.image, buf, {cv::IMWRITE_PNG_COMPRESSION, 1});
            enc += std::chrono::duration<double>(clock::now() - e0).count();
          }
        }
        const double el = std::chrono::duration<double>(clock::now() - t0).count() - enc;
        render_fps.push_back(n / el);
        png_ms.push_back(1e3 * enc / (r == 0 ? n : std::min(n, 5)));
      }
      const double fps = median(render_fps), pms = median(png_ms);
      // The dataset writer encodes on its own thread, overlapping with rendering.
      const double with_png = 1.0 / std::max(1.0 / fps, pms * 1e-3 * (hw > 1 ? 0.5 : 1.0) + (hw > 1 ? 0.0 : 1.0 / fps));
      std::printf("%-22s %10.1f %10.1f %12.2f %12.2f %8zu\n", name.c_str(), fps, with_png, 1e3 / fps, pms,
                  s.scene().prims.size());
    }
    std::printf("render fps: frames rendered per second (ray casting, lag, blur, sensor); +png fps: estimated\n"
                "throughput of `tptio simulate` with the PNG writer thread overlapping the renderer.\n");
    return 0;
  }});
}

}  // namespace tptio::app
