// `tptio bench simulate`: simulator throughput at 640x512 -- frames rendered per second (median
// of runs), CPU time per frame, the single-thread baseline measured in the same process, and the
// end-to-end rate of writing a dataset (PNG encoding on the writer thread included).
#include <time.h>

#include <algorithm>
#include <chrono>
#include <cstdio>
#include <filesystem>
#include <memory>
#include <string>
#include <thread>
#include <vector>

#include "tptio/app/command.h"
#include "tptio/sim/simulator.h"

namespace tptio::app {

namespace {
struct BenchSimArgs {
  std::vector<std::string> scenarios = {"demo", "lab_loop", "corridor_smoke_heavy", "mine_tunnel", "low_contrast_hall",
                                        "fast_rotation"};
  int frames = 30, runs = 3, threads = 0;
  bool write = true;
};
double median(std::vector<double> v) {
  std::sort(v.begin(), v.end());
  return v.empty() ? 0.0 : v[v.size() / 2];
}
double cpuSeconds() {
  timespec ts;
  clock_gettime(CLOCK_PROCESS_CPUTIME_ID, &ts);
  return ts.tv_sec + 1e-9 * ts.tv_nsec;
}
struct Timing {
  double fps, cpu_ms;
};
/// Renders frames [first, first + n) `runs` times; median wall fps and median CPU ms per frame.
Timing timeRender(sim::Simulator& s, int first, int n, int runs) {
  std::vector<double> fps, cpu;
  for (int r = 0; r < runs; ++r) {
    const auto t0 = std::chrono::steady_clock::now();
    const double c0 = cpuSeconds();
    for (int k = 0; k < n; ++k) s.frame(first + k);
    const double el = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
    fps.push_back(n / el);
    cpu.push_back(1e3 * (cpuSeconds() - c0) / n);
  }
  return {median(fps), median(cpu)};
}
}  // namespace

void addBenchSimulate(CLI::App& app, Registry& reg) {
  auto a = std::make_shared<BenchSimArgs>();
  auto* sub = app.add_subcommand("simulate", "simulator frames per second at 640x512 (table)");
  sub->add_option("--scenario", a->scenarios, "scenarios to time")->capture_default_str();
  sub->add_option("--frames", a->frames, "frames per run")->capture_default_str();
  sub->add_option("--runs", a->runs, "runs per scenario (median reported)")->capture_default_str();
  sub->add_option("--threads", a->threads, "render threads (0 = all hardware threads)")->capture_default_str();
  sub->add_flag("!--no-write", a->write, "skip the dataset-writing measurement");
  reg.push_back({sub, [a] {
    const int hw = static_cast<int>(std::max(1u, std::thread::hardware_concurrency()));
    const int threads = a->threads > 0 ? a->threads : hw;
    std::printf("tptio bench simulate: 640x512 @ 30 Hz, %d frames per run, median of %d runs, %d render thread(s), "
                "%d hardware threads\n\n",
                a->frames, a->runs, threads, hw);
    std::printf("| %-22s | %5s | %10s | %12s | %14s | %8s | %10s |\n", "scenario", "prims", "render fps",
                "cpu ms/frame", "1-thread fps", "speedup", "write fps");
    std::printf("|%s|%s|%s|%s|%s|%s|%s|\n", std::string(24, '-').c_str(), std::string(7, '-').c_str(),
                std::string(12, '-').c_str(), std::string(14, '-').c_str(), std::string(16, '-').c_str(),
                std::string(10, '-').c_str(), std::string(12, '-').c_str());
    for (const auto& name : a->scenarios) {
      sim::SimConfig cfg = sim::scenarioConfig(name);
      cfg.threads = threads;
      // Frames from the middle of the motion (not the static start): 4 s in.
      const int first = 120;
      cfg.duration_s = std::max(cfg.duration_s, (first + a->frames) / cfg.camera.rate_hz + 1.0);
      sim::Simulator s(cfg);
      s.frame(first);  // warm up (FPN epoch, tables)
      const Timing t = timeRender(s, first, a->frames, a->runs);
      sim::SimConfig c1 = cfg;
      c1.threads = 1;
      sim::Simulator s1(c1);
      s1.frame(first);
      const Timing t1 = timeRender(s1, first, std::max(5, a->frames / 3), 1);
      double write_fps = 0;
      if (a->write) {
        sim::SimConfig cw = cfg;
        cw.start_offset_s = first / cfg.camera.rate_hz;  // the same moving part
        cw.duration_s = (a->frames - 1) / cfg.camera.rate_hz;
        sim::Simulator sw(cw);
        const auto dir = std::filesystem::temp_directory_path() / ("tptio_bench_simulate_" + name);
        const auto t0 = std::chrono::steady_clock::now();
        const int n = sim::writeDataset(sw, dir.string());
        write_fps = n / std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
        std::error_code ec;
        std::filesystem::remove_all(dir, ec);
      }
      std::printf("| %-22s | %5zu | %10.1f | %12.1f | %14.1f | %7.2fx | %10.1f |\n", name.c_str(), s.scene().prims.size(),
                  t.fps, t.cpu_ms, t1.fps, t.fps / t1.fps, write_fps);
    }
    std::printf("\nrender fps: wall-clock frames per second of Simulator::frame (ray casting, lag, blur, sensor);\n"
                "cpu ms/frame: process CPU time per frame (all threads; independent of other load on the machine);\n"
                "speedup: render fps over the 1-thread baseline; write fps: `tptio simulate` end to end (16-bit PNG\n"
                "encoding on the writer thread, IMU and ground truth files) over the same frames.\n");
    return 0;
  }});
}

}  // namespace tptio::app
