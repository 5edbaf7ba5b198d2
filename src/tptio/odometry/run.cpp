#include "tptio/odometry/run.h"

#include <algorithm>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <iomanip>
#include <memory>
#include <numeric>
#include <sstream>

#include "tptio/core/error.h"
#include "tptio/core/log.h"
#include "tptio/data/calibration.h"
#include "tptio/data/fault_injection.h"
#include "tptio/data/sequence.h"
#include "tptio/results/report.h"
#include "tptio/results/trajectory_io.h"

namespace tptio::odometry {
namespace fs = std::filesystem;
namespace {

// sum += w * t, stage by stage.
void addStages(FrontendTimings* sum, const FrontendTimings& t, double w) {
  sum->frozen_check += w * t.frozen_check;
  sum->pyramid += w * t.pyramid;
  sum->prediction += w * t.prediction;
  sum->tracking += w * t.tracking;
  sum->rejection += w * t.rejection;
  sum->detection += w * t.detection;
}
double mean(const std::vector<double>& v) { return v.empty() ? 0.0 : std::accumulate(v.begin(), v.end(), 0.0) / v.size(); }
double p95(std::vector<double> v) {
  if (v.empty()) return 0.0;
  const std::size_t k = std::min(v.size() - 1, static_cast<std::size_t>(0.95 * (v.size() - 1) + 0.5));
  std::nth_element(v.begin(), v.begin() + k, v.end());
  return v[k];
}

struct LogFileGuard {
  explicit LogFileGuard(const std::string& p) { if (!p.empty()) log::setFile(p); active = !p.empty(); }
  ~LogFileGuard() { if (active) log::setFile(""); }
  bool active = false;
};

std::string describeSpan(const TimeSpan& s) {
  return s.empty ? std::string("empty") : results::formatSeconds(s.begin) + " .. " + results::formatSeconds(s.end) + " s";
}

// Checks before the run, so that a dataset that cannot work fails at once with a message naming
// the file, and one that works badly says why: camera and IMU must overlap in time, the images
// must have the calibrated size; IMU gaps and a bit depth the frontend is not made for are warned about.
void checkInputs(const Sequence& seq, const CameraCalibration& cam, const std::string& cam_src,
                 const std::string& frontend_name) {
  const TimeSpan frames = seq.frameSpan(), imu = seq.imuSpan();
  if (frames.overlap(imu).empty)
    throw InputError(seq.source() + ": camera frames (" + describeSpan(frames) + ", IMU clock) and IMU samples (" +
                     describeSpan(imu) + ") do not overlap in time: check the timestamps (units, clock) and "
                     "timeshift_cam_imu in " + cam_src);
  const long before = std::count_if(seq.frames().begin(), seq.frames().end(), [&](const FrameRef& f) { return f.t < imu.begin; });
  const long after = std::count_if(seq.frames().begin(), seq.frames().end(), [&](const FrameRef& f) { return f.t > imu.end; });
  if (before + after > 0)
    TPTIO_LOG(Warn) << seq.source() << ": " << before << " frames before the first IMU sample and " << after
                    << " after the last one (IMU " << describeSpan(imu) << "): no inertial data for them";

  constexpr Timestamp kMaxImuGap = 100'000'000;  // 0.1 s: preintegration across it is unreliable
  const auto& s = seq.imu();
  int gaps = 0;
  for (std::size_t i = 1; i < s.size(); ++i)
    if (s[i].t - s[i - 1].t > kMaxImuGap && ++gaps <= 10)
      TPTIO_LOG(Warn) << seq.source() << ": IMU gap of " << std::fixed << std::setprecision(3) << toSeconds(s[i].t - s[i - 1].t)
                      << " s after t = " << results::formatSeconds(s[i - 1].t) << " s (samples " << i - 1 << ", " << i
                      << "); frames in it are propagated with less inertial information";
  if (gaps > 10) TPTIO_LOG(Warn) << seq.source() << ": " << gaps << " IMU gaps over 0.1 s in all";

  // The first frame that loads fixes the run's image format (the pipeline skips frames that differ).
  for (std::size_t i = 0; i < seq.frames().size() && i < 10; ++i) {
    const LoadedImage li = seq.loadFrame(i);
    if (!li.ok()) continue;
    const std::string type_problem = imageTypeProblem(li.image);
    if (!type_problem.empty()) throw InputError(seq.frames()[i].path + ": " + type_problem);
    const std::string problem = checkImage(li.image, cam.camera.width(), cam.camera.height(), 0);
    if (!problem.empty())
      throw InputError(seq.frames()[i].path + ": " + problem + " by the camera calibration " + cam_src +
                       " (resolution)");
    if (li.bit_depth != 16 && frontend_name != "opencv-lk")
      TPTIO_LOG(Warn) << seq.frames()[i].path << ": " << li.bit_depth << "-bit images; the " << frontend_name
                      << " frontend is made for 16-bit radiometric data"
                      << (li.bit_depth == 8 ? " (it runs, with less dynamic range)" : "");
    if (li.bit_depth == 16 && frontend_name == "opencv-lk")
      TPTIO_LOG(Info) << seq.frames()[i].path << ": 16-bit images; the opencv-lk frontend tracks an 8-bit stretch of them";
    return;
  }
  TPTIO_LOG(Warn) << seq.source() << ": none of the first 10 frames loads (see the warnings above)";
}

}  // namespace

RunReport runDataset(const RunRequest& req, const std::function<void(std::size_t, std::size_t)>& progress,
                     const std::function<bool()>& stop) {
  RunReport rep;
  std::error_code ec;
  fs::create_directories(req.out, ec);
  if (ec) throw InputError(req.out + ": cannot create the output folder: " + ec.message());
  rep.log_path = req.write_log ? (fs::path(req.out) / "run.log").string() : "";
  LogFileGuard log_guard(rep.log_path);

  SequenceOptions so;
  so.image_topic = req.image_topic;
  so.imu_topic = req.imu_topic;
  auto seq = openSequence(req.dataset, so);
  const CalibrationFiles found = seq->calibrationFiles();
  std::optional<CameraCalibration> cam;
  std::optional<ImuCalibration> imu;
  std::string cam_src, imu_src;
  if (!req.camchain.empty()) {
    cam = loadCamchain(req.camchain);
    cam_src = req.camchain;
  }
  if (!req.imu_yaml.empty()) {
    imu = loadImuYaml(req.imu_yaml);
    imu_src = req.imu_yaml;
  }
  if (!cam || !imu) {
    const DatasetCalibration dc = loadDatasetCalibration(found);
    if (!cam && dc.camera) {
      cam = dc.camera;
      cam_src = dc.camera_source;
    }
    if (!imu && dc.imu) {
      imu = dc.imu;
      imu_src = dc.imu_source;
    }
  }
  if (!cam)
    throw InputError(req.dataset + ": no camera calibration (give --calib camchain.yaml, or put camchain.yaml next to mav0/)");
  if (!imu) {
    TPTIO_LOG(Warn) << req.dataset << ": no IMU noise file (imu.yaml); using the default tactical-grade noise";
    imu = ImuCalibration{};
    imu_src = "(defaults)";
  }
  if (cam->timeshift_cam_imu != 0.0) {
    so.dataset.timeshift_cam_imu = cam->timeshift_cam_imu;
    seq = openSequence(req.dataset, so);
  }
  if (!req.inject.empty()) seq = injectFaults(std::move(seq), parseFaultSpec(req.inject));
  TPTIO_LOG(Info) << "run: " << seq->describe() << ", " << seq->frames().size() << " frames, " << seq->imu().size()
                  << " IMU samples; camera " << cam_src << ", IMU " << imu_src << ", frontend "
                  << req.config.frontend_name << (req.config.pipeline.realtime ? ", real-time mode" : ", replay mode");
  if (seq->frames().empty()) throw InputError(req.dataset + ": no camera frames");
  checkInputs(*seq, *cam, cam_src, req.config.frontend_name);

  rep.trajectory_path = (fs::path(req.out) / "trajectory_tum.txt").string();
  rep.timing_path = (fs::path(req.out) / "timing.csv").string();
  results::TumWriter tum(rep.trajectory_path, "T_w_b: pose of the IMU frame in a gravity-aligned world frame (z up)");
  std::FILE* timing = std::fopen(rep.timing_path.c_str(), "w");
  if (!timing) throw InputError(rep.timing_path + ": cannot open for writing");
  std::fprintf(timing, "timestamp_ns,status,valid,frozen,keyframe,reset,features,features_used,load_ms,frontend_ms,"
                       "backend_ms,total_ms,latency_ms,fe_frozen_check_ms,fe_pyramid_ms,fe_prediction_ms,fe_tracking_ms,"
                       "fe_rejection_ms,fe_detection_ms\n");
  // states.csv: the rest of the estimated state per valid frame, for bias and calibration plots.
  const std::string states_path = (fs::path(req.out) / "states.csv").string();
  std::FILE* states = std::fopen(states_path.c_str(), "w");
  if (!states) {
    std::fclose(timing);
    throw InputError(states_path + ": cannot open for writing");
  }
  std::fprintf(states, "# v_w: IMU velocity in the world (m/s); bg, ba: gyro (rad/s) and accelerometer (m/s^2) biases "
                       "in the IMU frame; td: camera-IMU time offset (ms)\n"
                       "timestamp_ns,vx,vy,vz,bgx,bgy,bgz,bax,bay,baz,td_ms\n");
  // events.csv (results/report.h): initialization, resets and NUC freezes, for the report.
  results::EventsCsvWriter events;
  events.open((fs::path(req.out) / "events.csv").string());
  rep.frontend_path = (fs::path(req.out) / "frontend.csv").string();
  results::FrontendCsvWriter frontend_csv;
  frontend_csv.open(rep.frontend_path);
  std::unique_ptr<TrackVideoWriter> video;
  if (!req.track_video.empty()) {
    TrackVideoOptions vo = req.track_video_options;
    if (vo.fps <= 0) vo.fps = seq->frameRateHz() > 0 ? seq->frameRateHz() : 20.0;
    video = std::make_unique<TrackVideoWriter>(req.track_video, vo);
    rep.video_path = video->output();
  }
  bool was_valid = false, was_frozen = false;

  std::vector<double> tot, fe, be, ld, lat;
  FrontendTimings stage_sum;
  Trajectory est;
  const std::size_t total = req.config.pipeline.max_frames > 0
                                ? std::min<std::size_t>(req.config.pipeline.max_frames, seq->frames().size())
                                : seq->frames().size();
  std::size_t done = 0;
  Timestamp t_begin = -1, t_end = -1;
  auto on_frame = [&](const FrameRecord& r) {
    const FrontendTimings& fst = r.frontend_stages;
    std::fprintf(timing, "%lld,%s,%d,%d,%d,%d,%d,%d,%.3f,%.3f,%.3f,%.3f,%.3f,%.3f,%.3f,%.3f,%.3f,%.3f,%.3f\n",
                 static_cast<long long>(r.t), backend::toString(r.status), r.valid, r.frozen, r.keyframe, r.reset,
                 r.features, r.features_used, r.load_ms, r.frontend_ms, r.backend_ms, r.total_ms, r.latency_ms,
                 fst.frozen_check, fst.pyramid, fst.prediction, fst.tracking, fst.rejection, fst.detection);
    std::fflush(timing);  // a killed run keeps every finished row
    if (r.frame_features) {
      frontend_csv.write(results::frontendRowOf(*r.frame_features));
      if (video && r.image) video->write(*r.image, *r.frame_features);
    }
    if (r.valid && !was_valid) events.write(r.t, "init", "estimator initialized");
    if (r.reset) events.write(r.t, "reset", "failure detected: estimator reset and re-initializes");
    if (r.frozen && !was_frozen) events.write(r.t, "nuc", "frozen frames (NUC/FFC): IMU-only propagation");
    was_valid = r.valid;
    was_frozen = r.frozen;
    if (r.reset) TPTIO_LOG(Warn) << "run: estimator reset at t=" << results::formatSeconds(r.t) << " s; trajectory gap until re-initialized";
    if (r.valid) {
      const NavState& s = r.state;
      std::fprintf(states, "%lld,%.5f,%.5f,%.5f,%.6f,%.6f,%.6f,%.5f,%.5f,%.5f,%.3f\n", static_cast<long long>(s.t),
                   s.v_w.x(), s.v_w.y(), s.v_w.z(), s.bias_gyro.x(), s.bias_gyro.y(), s.bias_gyro.z(),
                   s.bias_accel.x(), s.bias_accel.y(), s.bias_accel.z(), 1e3 * r.time_offset_s);
      std::fflush(states);
      tum.write(r.state.t, r.state.T_w_b);
      est.push_back({r.state.t, r.state.T_w_b});
    }
    tot.push_back(r.total_ms);
    fe.push_back(r.frontend_ms);
    addStages(&stage_sum, r.frontend_stages, 1.0);
    be.push_back(r.backend_ms);
    ld.push_back(r.load_ms);
    lat.push_back(r.latency_ms);
    if (t_begin < 0) t_begin = r.t;
    t_end = r.t;
    ++done;
    if (progress) progress(done, total);
  };
  try {
    rep.stats = runSequence(*seq, req.config, *cam, *imu, on_frame, stop);
  } catch (...) {
    std::fclose(timing);
    std::fclose(states);
    throw;
  }
  std::fclose(timing);
  std::fclose(states);
  tum.close();
  frontend_csv.close();
  if (video) {
    video->close();
    TPTIO_LOG(Info) << "run: track video " << video->output() << " (" << video->framesWritten() << " frames)";
  }
  if (rep.stats.frames == 0 && rep.stats.skipped > 0)
    throw InputError(req.dataset + ": none of the " + std::to_string(rep.stats.skipped) +
                     " frames read could be used (see the warnings above)");
  rep.mean_total_ms = mean(tot);
  rep.p95_total_ms = p95(tot);
  rep.mean_frontend_ms = mean(fe);
  rep.p95_frontend_ms = p95(fe);
  rep.mean_backend_ms = mean(be);
  rep.p95_backend_ms = p95(be);
  rep.mean_load_ms = mean(ld);
  if (!fe.empty()) addStages(&rep.mean_frontend_stages, stage_sum, 1.0 / static_cast<double>(fe.size()));
  rep.p95_latency_ms = p95(lat);
  rep.sequence_s = t_begin >= 0 ? toSeconds(t_end - t_begin) : 0.0;

  if (seq->hasGroundTruth()) {
    Trajectory gt;
    for (const auto& s : seq->groundTruth()) gt.push_back({s.t, s.T_w_b});
    try {
      results::EvalOptions eo;
      eo.alignment = results::Alignment::PosYaw;
      rep.eval = results::evaluate(gt, est, eo);
    } catch (const InputError& e) {
      rep.eval_error = e.what();
    }
  } else {
    rep.eval_error = "no ground truth in the dataset";
  }
  TPTIO_LOG(Debug) << "run: finished";
  return rep;
}

std::string formatSummary(const RunReport& r) {
  std::ostringstream os;
  os << std::fixed << std::setprecision(2);
  const auto& s = r.stats;
  os << "frames " << s.frames << " (" << s.valid << " with a pose, " << s.frozen << " frozen, " << s.skipped
     << " skipped, " << s.dropped << " dropped), initializations " << s.initializations << ", resets " << s.resets
     << "\n";
  os << "time per frame, ms: mean " << r.mean_total_ms << ", p95 " << r.p95_total_ms << " (frontend " << r.mean_frontend_ms
     << " = tracking " << r.mean_frontend_stages.trackingTotal() << " + detection " << r.mean_frontend_stages.detection
     << ", backend " << r.mean_backend_ms << ", load " << r.mean_load_ms << "); wall time per frame "
     << (s.frames > 0 ? 1e3 * s.wall_s / static_cast<double>(s.frames) : 0.0) << ", real-time factor "
     << (s.wall_s > 0 ? r.sequence_s / s.wall_s : 0.0) << "x\n";
  if (r.eval) {
    const auto& e = *r.eval;
    os << std::setprecision(3) << "ATE (posyaw) RMSE " << e.ate_trans_m.rmse << " m (" << std::setprecision(2)
       << e.ate_percent_of_length << " % of " << e.path_length_m << " m), " << e.ate_rot_deg.rmse << " deg; RPE per frame "
       << std::setprecision(4) << e.rpe_frame_trans_m.rmse << " m, " << e.rpe_frame_rot_deg.rmse << " deg\n";
  } else {
    os << "no evaluation: " << r.eval_error << "\n";
  }
  os << "wrote " << r.trajectory_path << ", " << r.timing_path << ", " << r.frontend_path
     << (r.video_path.empty() ? "" : ", " + r.video_path) << (r.log_path.empty() ? "" : ", " + r.log_path) << "\n";
  return os.str();
}

}  // namespace tptio::odometry
