// `tptio bench soak [--minutes M] [--scenario NAME] [--width W --height H] [--rate HZ] [--every N]
//  [--seed N] [--config tptio.yaml] [--realtime] [--csv FILE]`: memory on a long run. Streams the
// simulator straight into the pipeline (sim::SimSequence: frames rendered on demand, nothing on
// disk), samples the process's resident set (/proc/self/status VmRSS, and VmHWM = peak) every N
// frames and prints RSS over time, the peak, the growth after warm-up (least-squares slope over
// the last 90 % of the samples), the heap bytes in use (glibc mallinfo2: growth there is a leak or
// an unbounded container, RSS growth without it is fragmentation) and the ATE at the end. Target (issue 8): 30 minutes at 30 Hz
// with peak RSS <= 300 MB and no growth.
// The bench's own records (one estimated and one ground-truth pose per frame, 128 bytes) grow by
// design, ~7 MB for 30 minutes at 30 Hz; everything else should be flat.
#include <malloc.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <fstream>
#include <string>
#include <vector>

#include "tptio/app/command.h"
#include "tptio/core/error.h"
#include "tptio/core/log.h"
#include "tptio/odometry/pipeline.h"
#include "tptio/results/eval.h"
#include "tptio/sim/sim_sequence.h"

namespace tptio::app {
odometry::OdometryConfig resolveConfig(const std::string& config_path, const std::string& frontend, bool realtime,
                                       int max_frames);
sim::SimConfig benchScenario(const std::string& name, std::uint64_t seed, double duration_s, int width, int height,
                             double rate_hz);  // bench_faults.cpp
namespace {

struct SoakArgs {
  std::string scenario = "demo", config, csv;
  double minutes = 30, rate = 0;
  int width = 0, height = 0, every = 0;
  std::uint64_t seed = 1;
  bool realtime = false;
};

struct Memory {
  double rss_mb = 0, hwm_mb = 0;
  double heap_mb = 0;  ///< bytes malloc has handed out and not got back (glibc mallinfo2, all arenas)
};

/// VmRSS and VmHWM of this process (MB = 2^20 bytes); zeros where /proc is not available.
Memory readMemory() {
  Memory m;
  std::ifstream in("/proc/self/status");
  std::string key;
  double kb = 0;
  std::string line;
  while (std::getline(in, line)) {
    char name[32];
    if (std::sscanf(line.c_str(), "%31[^:]: %lf", name, &kb) != 2) continue;
    key = name;
    if (key == "VmRSS") m.rss_mb = kb / 1024.0;
    if (key == "VmHWM") m.hwm_mb = kb / 1024.0;
  }
  const struct mallinfo2 mi = mallinfo2();
  m.heap_mb = static_cast<double>(mi.uordblks + mi.hblkhd) / 1048576.0;
  return m;
}

struct Sample {
  long frames = 0;
  double seq_min = 0, wall_s = 0;
  Memory mem;
  long posed = 0;
  int resets = 0;
};

/// Least-squares slope (MB per sequence minute) of one memory figure.
double slopeMbPerMin(const std::vector<Sample>& s, double Memory::*field) {
  if (s.size() < 2) return 0.0;
  double mx = 0, my = 0;
  for (const auto& x : s) mx += x.seq_min, my += x.mem.*field;
  mx /= s.size();
  my /= s.size();
  double sxy = 0, sxx = 0;
  for (const auto& x : s) sxy += (x.seq_min - mx) * (x.mem.*field - my), sxx += (x.seq_min - mx) * (x.seq_min - mx);
  return sxx > 0 ? sxy / sxx : 0.0;
}

}  // namespace

void addBenchSoak(CLI::App& app, Registry& reg) {
  auto a = std::make_shared<SoakArgs>();
  auto* sub = app.add_subcommand("soak", "memory (RSS) over a long simulated run streamed into the pipeline");
  sub->add_option("--minutes", a->minutes, "sequence length, minutes")->capture_default_str();
  sub->add_option("--scenario", a->scenario, "simulator scenario (its motion loops)")->capture_default_str();
  sub->add_option("--width", a->width, "image width (default: the scenario's, 640)");
  sub->add_option("--height", a->height, "image height (default: the scenario's, 512)");
  sub->add_option("--rate", a->rate, "camera rate, Hz (default: the scenario's, 30)");
  sub->add_option("--every", a->every, "frames between RSS samples (default: 30 s of frames)");
  sub->add_option("--seed", a->seed, "simulator seed")->capture_default_str();
  sub->add_option("--config", a->config, "tptio.yaml");
  sub->add_flag("--realtime", a->realtime, "real-time mode (two threads, bounded queue) instead of replay");
  sub->add_option("--csv", a->csv, "also write the samples as csv");
  reg.push_back({sub, [a] {
    if (!(a->minutes > 0)) throw InputError("--minutes: must be > 0");
    const sim::SimConfig sc = benchScenario(a->scenario, a->seed, 60.0 * a->minutes, a->width, a->height, a->rate);
    const odometry::OdometryConfig cfg = resolveConfig(a->config, "", a->realtime, 0);

    const Memory m0 = readMemory();
    const auto start = std::chrono::steady_clock::now();
    const sim::SimSequence seq(sc);
    const Memory m1 = readMemory();
    const long every = a->every > 0 ? a->every : std::max(1L, std::lround(30.0 * sc.camera.rate_hz));
    std::printf("soak: %s, %dx%d @ %g Hz, %g min (%zu frames, %zu IMU samples), %s mode, RSS sampled every %ld frames\n",
                a->scenario.c_str(), sc.camera.width, sc.camera.height, sc.camera.rate_hz, a->minutes,
                seq.frames().size(), seq.imu().size(), a->realtime ? "real-time" : "replay", every);
    std::printf("RSS %.1f MB at start, %.1f MB with the sequence built (IMU + ground truth + frame list in memory)\n",
                m0.rss_mb, m1.rss_mb);
    std::printf("%9s %8s %9s %9s %9s %9s %7s %8s %6s\n", "frames", "seq_min", "wall_s", "RSS_MB", "peak_MB", "heap_MB",
                "fps", "posed_%", "resets");
    std::fflush(stdout);

    std::vector<Sample> samples;
    Trajectory est, gt;
    est.reserve(seq.frames().size());
    gt.reserve(seq.frames().size());
    const auto& truth = seq.groundTruth();
    long frames = 0, posed = 0;
    int resets = 0;
    Timestamp t_first = -1;
    auto on_frame = [&](const odometry::FrameRecord& r) {
      ++frames;
      resets += r.reset;
      if (t_first < 0) t_first = r.t;
      if (r.valid) {
        ++posed;
        est.push_back({r.state.t, r.state.T_w_b});
        // Ground truth at the frame time (nearest IMU-rate state; the IMU clock is shared).
        auto it = std::lower_bound(truth.begin(), truth.end(), r.t, [](const NavState& s, Timestamp t) { return s.t < t; });
        if (it == truth.end() || (it != truth.begin() && r.t - std::prev(it)->t < it->t - r.t)) --it;
        gt.push_back({it->t, it->T_w_b});
      }
      if (frames % every == 0) {
        Sample s;
        s.frames = frames;
        s.seq_min = toSeconds(r.t - t_first) / 60.0;
        s.wall_s = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
        s.mem = readMemory();
        s.posed = posed;
        s.resets = resets;
        samples.push_back(s);
        std::printf("%9ld %8.2f %9.1f %9.1f %9.1f %9.1f %7.1f %7.1f%% %6d\n", s.frames, s.seq_min, s.wall_s, s.mem.rss_mb,
                    s.mem.hwm_mb, s.mem.heap_mb, s.frames / std::max(1e-9, s.wall_s), 100.0 * posed / frames, resets);
        std::fflush(stdout);
      }
    };
    const odometry::RunStats st = odometry::runSequence(seq, cfg, seq.cameraCalibration(), seq.imuCalibration(), on_frame);
    const Memory end = readMemory();

    if (!a->csv.empty()) {
      std::ofstream out(a->csv);
      if (!out) throw InputError(a->csv + ": cannot open for writing");
      out << "frames,seq_min,wall_s,rss_mb,peak_mb,heap_mb,posed,resets\n";
      for (const auto& s : samples)
        out << s.frames << "," << s.seq_min << "," << s.wall_s << "," << s.mem.rss_mb << "," << s.mem.hwm_mb << ","
            << s.mem.heap_mb << "," << s.posed << "," << s.resets << "\n";
    }
    // Growth after warm-up: the first 10 % of the samples are the window filling and caches.
    const std::size_t skip = samples.size() / 10;
    const std::vector<Sample> steady(samples.begin() + static_cast<std::ptrdiff_t>(skip), samples.end());
    double lo = 1e300, hi = 0;
    for (const auto& s : steady) lo = std::min(lo, s.mem.rss_mb), hi = std::max(hi, s.mem.rss_mb);
    std::printf("frames %ld (%ld posed, %ld dropped, %ld skipped), resets %d, initializations %d, wall %.0f s (%.1f fps)\n",
                st.frames, st.valid, st.dropped, st.skipped, st.resets, st.initializations, st.wall_s,
                st.frames / std::max(1e-9, st.wall_s));
    std::printf("RSS: peak (VmHWM) %.1f MB (target <= 300 MB: %s), at the end %.1f MB; after warm-up %.1f..%.1f MB, "
                "slope %+.3f MB/min\n",
                end.hwm_mb, end.hwm_mb <= 300 ? "met" : "MISSED", end.rss_mb, steady.empty() ? 0.0 : lo,
                steady.empty() ? 0.0 : hi, slopeMbPerMin(steady, &Memory::rss_mb));
    // est/gt were reserved up front; their pages become resident as they fill.
    const double records_mb_per_min = 2.0 * sizeof(StampedPose) * 60.0 * sc.camera.rate_hz * posed / std::max(1L, frames) / 1048576.0;
    std::printf("  of which this bench's own pose records (estimate + ground truth per posed frame): %+.3f MB/min\n",
                records_mb_per_min);
    std::printf("heap in use (mallinfo2): %.1f MB at the end, slope after warm-up %+.3f MB/min (RSS growth without heap "
                "growth is allocator fragmentation, not a leak)\n",
                end.heap_mb, slopeMbPerMin(steady, &Memory::heap_mb));
    try {
      results::EvalOptions eo;
      eo.alignment = results::Alignment::PosYaw;
      const results::EvalResult e = results::evaluate(gt, est, eo);
      std::printf("ATE (posyaw) RMSE %.3f m (%.2f %% of %.0f m), %.2f deg over %.1f min\n", e.ate_trans_m.rmse,
                  e.ate_percent_of_length, e.path_length_m, e.ate_rot_deg.rmse, e.duration_s / 60.0);
    } catch (const InputError& e) {
      std::printf("no ATE: %s\n", e.what());
    }
    return 0;
  }});
}

}  // namespace tptio::app
