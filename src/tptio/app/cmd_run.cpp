// `tptio run DATASET [--calib camchain.yaml] [--imu imu.yaml] [--config tptio.yaml] [--out DIR]
//  [--frontend NAME] [--realtime] [--print-config] [--video [FILE]] [--report]`: the odometry
// over a recorded sequence. Writes OUT/trajectory_tum.txt (T_w_b of the IMU frame in the
// gravity-aligned world, one line per frame with a pose, streamed), OUT/timing.csv (per frame and
// stage), OUT/frontend.csv, OUT/events.csv and OUT/run.log, with --video the track video
// (default OUT/tracks.mp4; PNG frames in OUT/tracks_frames/ without ffmpeg), shows progress, and
// prints ATE/RPE (posyaw) at the end when the dataset has ground truth.
// SIGINT (Ctrl-C) and SIGTERM stop cleanly: the outputs written so far stay valid (exit code 130).
#include <atomic>
#include <csignal>
#include <filesystem>
#include <iostream>

#include "tptio/app/command.h"
#include "tptio/app/progress.h"
#include "tptio/core/error.h"
#include "tptio/core/log.h"
#include "tptio/odometry/config.h"
#include "tptio/odometry/report_png.h"
#include "tptio/odometry/run.h"

namespace tptio::app {
namespace {
std::atomic<bool> g_interrupted{false};
// The first SIGINT/SIGTERM asks the run to stop after the current frame (outputs flushed); the
// handler then steps aside, so a second one ends the process at once.
extern "C" void onSignal(int sig) {
  g_interrupted = true;
  std::signal(sig, SIG_DFL);
}

struct RunArgs {
  std::string dataset, calib, imu, config, out = "tptio_out", frontend;
  bool realtime = false, print_config = false;
  int max_frames = 0;
  bool report = false;  // OUT/report.html + OUT/plots/*.png after the run
  std::string gt;       // ground truth for the report (default: the EuRoC folder's)
  std::string image_topic, imu_topic;  // ROS1 bag topics
  std::string inject;                  // --inject SPEC (data/fault_injection.h)
  std::string video;                   // --video [FILE]
};

// The EuRoC ground-truth csv of a dataset folder (DIR/mav0/... or DIR being mav0), or "".
std::string eurocGroundTruth(const std::string& dataset) {
  namespace fs = std::filesystem;
  std::error_code ec;
  for (const fs::path& p : {fs::path(dataset) / "mav0" / "state_groundtruth_estimate0" / "data.csv",
                           fs::path(dataset) / "state_groundtruth_estimate0" / "data.csv"})
    if (fs::is_regular_file(p, ec)) return p.string();
  return "";
}
}  // namespace

/// Shared by run, demo and bench: the configuration with the command-line overrides.
odometry::OdometryConfig resolveConfig(const std::string& config_path, const std::string& frontend, bool realtime,
                                       int max_frames) {
  odometry::OdometryConfig cfg = config_path.empty() ? odometry::OdometryConfig{} : odometry::loadOdometryConfig(config_path);
  if (!frontend.empty()) cfg.frontend_name = frontend;
  if (realtime) cfg.pipeline.realtime = true;
  if (max_frames > 0) cfg.pipeline.max_frames = max_frames;
  return cfg;
}

void addRun(CLI::App& app, Registry& reg) {
  auto a = std::make_shared<RunArgs>();
  auto* sub = app.add_subcommand("run", "run the odometry on an EuRoC/ASL folder or a ROS1 bag");
  sub->add_option("dataset", a->dataset, "EuRoC/ASL folder or ROS1 bag");
  sub->add_option("--calib", a->calib, "Kalibr camchain.yaml (default: the one next to the dataset)");
  sub->add_option("--imu", a->imu, "Kalibr imu.yaml (default: the one next to the dataset)");
  sub->add_option("--config", a->config, "tptio.yaml (see --print-config for every field)");
  sub->add_option("--out", a->out, "output folder")->capture_default_str();
  sub->add_option("--frontend", a->frontend, "frontend name (overrides the config)");
  sub->add_flag("--realtime", a->realtime, "frontend and backend threads, frames paced at their timestamps");
  sub->add_option("--max-frames", a->max_frames, "stop after this many frames");
  sub->add_flag("--print-config", a->print_config, "print the resolved configuration (tptio.yaml) and exit");
  sub->add_option("--image-topic", a->image_topic, "bag: camera topic (default: the only image topic)");
  sub->add_option("--imu-topic", a->imu_topic, "bag: IMU topic (default: the only sensor_msgs/Imu topic)");
  sub->add_flag("--report", a->report, "also write OUT/report.html and OUT/plots/*.png (see `tptio report`)");
  sub->add_option("--gt", a->gt, "ground truth for --report (EuRoC csv or TUM; default: the dataset's)");
  sub->add_option("--inject", a->inject,
                  "inject faults (seeded; times in s from the start): drop=P,frozen=START:DUR,frozen_bursts=N:DUR,"
                  "blackout=START:DUR[:uniform|black|none],imu_dropout=START:DUR,accel_bias_jump=START:AX:AY:AZ,jitter_ms=SIGMA,offset_ms=D,seed=N");
  CLI::Option* video = sub->add_option("--video", a->video,
                                       "track video: tracked features drawn (tracked > 10 frames red, others blue) as "
                                       "MP4 through ffmpeg (default OUT/tracks.mp4), PNG frames without ffmpeg")
                           ->expected(0, 1);
  reg.push_back({sub, [a, video] {
    const odometry::OdometryConfig cfg = resolveConfig(a->config, a->frontend, a->realtime, a->max_frames);
    if (a->print_config) {
      std::cout << odometry::toYaml(cfg);
      return 0;
    }
    if (a->dataset.empty()) throw InputError("run: DATASET is required (an EuRoC/ASL folder or a ROS1 bag)");
    odometry::RunRequest req;
    req.dataset = a->dataset;
    req.camchain = a->calib;
    req.imu_yaml = a->imu;
    req.image_topic = a->image_topic;
    req.imu_topic = a->imu_topic;
    req.out = a->out;
    req.config = cfg;
    req.inject = a->inject;
    if (video->count() > 0)
      req.track_video = a->video.empty() ? (std::filesystem::path(a->out) / "tracks.mp4").string() : a->video;
    req.track_video_options.fps = 0;  // the sequence's frame rate
    g_interrupted = false;
    std::signal(SIGINT, onSignal);
    std::signal(SIGTERM, onSignal);
    Progress progress("run", 0);
    const odometry::RunReport rep = odometry::runDataset(
        req, [&](std::size_t done, std::size_t total) {
          progress.setTotal(total);
          progress.update(done);
        },
        [] { return g_interrupted.load(); });
    progress.finish();
    std::signal(SIGINT, SIG_DFL);
    std::signal(SIGTERM, SIG_DFL);
    std::cout << odometry::formatSummary(rep);
    if (a->report) {
      results::ReportInputs in;
      in.run_dir = a->out;
      in.ground_truth = a->gt.empty() ? eurocGroundTruth(a->dataset) : a->gt;
      const results::ReportResult r = odometry::writeRunReport(in, a->out);
      for (const auto& w : r.warnings) TPTIO_LOG(Warn) << "report: " << w;
      TPTIO_LOG(Info) << "report: " << r.html_path;
    }
    if (g_interrupted) {
      TPTIO_LOG(Warn) << "run: interrupted; outputs flushed";
      return static_cast<int>(kExitInterrupted);
    }
    return 0;
  }});
}

}  // namespace tptio::app
