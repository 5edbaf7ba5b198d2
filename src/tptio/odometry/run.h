#pragma once
// `tptio run` as a library call: opens a sequence, loads calibration (explicit files or the ones
// found next to the dataset), runs the pipeline, streams OUT/trajectory_tum.txt (T_w_b of the IMU
// frame in the gravity-aligned world), OUT/timing.csv (per frame, per stage), OUT/frontend.csv
// (per frame: features, mean track length, frozen), OUT/events.csv and OUT/run.log (formats:
// results/report.h), optionally the track video, and evaluates against ground truth when the
// dataset has it (posyaw alignment). Every csv/trajectory line is flushed when written, so a run
// that stops early (signal, error) leaves complete lines for the frames before it.
#include <functional>
#include <optional>
#include <string>

#include "tptio/odometry/pipeline.h"
#include "tptio/odometry/track_video.h"
#include "tptio/results/eval.h"

namespace tptio::odometry {

struct RunRequest {
  std::string dataset;
  std::string camchain;  ///< Kalibr camchain.yaml (empty: found next to the dataset)
  std::string imu_yaml;  ///< Kalibr imu.yaml (empty: found next to the dataset)
  std::string image_topic, imu_topic;  ///< ROS1 bag topics (empty: the only one of its type)
  std::string out = "tptio_out";
  OdometryConfig config;
  bool write_log = true;  ///< OUT/run.log (all levels)
  std::string inject;     ///< faults to inject into the sequence (spec: data/fault_injection.h); empty: none
  std::string track_video;  ///< MP4 of the tracked features (empty: none); PNG frames without ffmpeg
  TrackVideoOptions track_video_options;  ///< fps <= 0: the sequence's frame rate
};

struct RunReport {
  RunStats stats;
  std::string trajectory_path, timing_path, frontend_path, log_path;
  std::string video_path;  ///< the MP4 or the PNG frame folder (empty: no video)
  std::optional<results::EvalResult> eval;  ///< when the dataset has ground truth and enough poses
  std::string eval_error;          ///< why there is no evaluation
  // Per-frame time statistics, ms (valid frames processed).
  double mean_total_ms = 0, p95_total_ms = 0;
  double mean_frontend_ms = 0, p95_frontend_ms = 0;
  double mean_backend_ms = 0, p95_backend_ms = 0;
  double mean_load_ms = 0;
  FrontendTimings mean_frontend_stages;  ///< means of the frontend's own stage times
  double p95_latency_ms = 0;
  double sequence_s = 0;  ///< recorded duration of the processed frames
};

/// progress(done, total) is called per frame. Throws InputError for bad input.
RunReport runDataset(const RunRequest& request, const std::function<void(std::size_t, std::size_t)>& progress = {},
                     const std::function<bool()>& stop = {});

/// Human-readable summary lines (what `tptio run` prints at the end).
std::string formatSummary(const RunReport& r);

}  // namespace tptio::odometry
