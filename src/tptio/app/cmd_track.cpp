// `tptio track DATASET --out tracks.csv [--viz DIR] [--frontend NAME]`: runs the frontend
// (detection + tracking) over a recorded sequence and writes the tracks.
//
// tracks.csv: header exactly `timestamp_ns,feature_id,u,v,track_length`, one row per feature
// and frame; timestamp_ns is the image's own timestamp (as in cam0/data.csv), u, v are pixels of
// the raw (distorted) image, track_length counts the frames the id has been seen in. Frozen
// (repeated, NUC) frames have no rows. The file is flushed after every frame, so a killed run
// leaves a valid prefix.
// --viz DIR: one PNG per frame, DIR/<timestamp_ns>.png, an 8-bit display view (1-99 percentile
// stretch, for display only; tracking never sees it) with every feature drawn as a dot and its
// motion since the previous frame as a line: red when tracked more than 10 times, else blue.
// --video FILE: the same drawing as an MP4 through ffmpeg (odometry/track_video.h; PNG frames in
// FILE-without-extension_frames/ when ffmpeg is absent), frozen frames included.
// Calibration: the dataset's Kalibr camchain.yaml (or mav0/cam0/sensor.yaml); the IMU stream
// feeds the gyro prior.
#include <algorithm>
#include <filesystem>
#include <fstream>
#include <iomanip>
#include <iostream>
#include <map>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>
#include <sstream>

#include "tptio/app/command.h"
#include "tptio/core/error.h"
#include "tptio/core/log.h"
#include "tptio/data/dataset.h"
#include "tptio/data/sequence.h"
#include "tptio/frontend/detector_factory.h"
#include "tptio/frontend/frontend.h"
#include "tptio/frontend/opencv_lk_frontend.h"
#include "tptio/odometry/track_video.h"

namespace tptio::app {
namespace {

namespace fs = std::filesystem;

struct TrackArgs {
  std::string dataset;
  std::string out = "tracks.csv";
  std::string viz;
  std::string video;
  std::string frontend = "radiometric";
  std::string detector = "shi-tomasi";
  std::string detector_model;
  int max_features = 160;
  int max_frames = 0;
  bool no_imu = false;
};

double median(std::vector<double> v) {
  if (v.empty()) return 0.0;
  std::nth_element(v.begin(), v.begin() + v.size() / 2, v.end());
  return v[v.size() / 2];
}

void drawTracks(const cv::Mat& image16, const FrameFeatures& ff, const std::map<std::int64_t, Vec2>& previous,
                cv::Mat& out) {
  cv::Mat gray;
  stretchTo8Bit(image16, gray, EightBitStretch::Percentile);
  cv::cvtColor(gray, out, cv::COLOR_GRAY2BGR);
  for (const auto& f : ff.features) {
    const cv::Scalar color = f.track_length > 10 ? cv::Scalar(0, 0, 255) : cv::Scalar(255, 0, 0);  // BGR
    const cv::Point2d p(f.uv.x(), f.uv.y());
    auto it = previous.find(f.id);
    if (it != previous.end()) cv::line(out, cv::Point2d(it->second.x(), it->second.y()), p, color, 1, cv::LINE_AA);
    cv::circle(out, p, 2, color, -1, cv::LINE_AA);
  }
}

int runTrack(const TrackArgs& a) {
  SequenceOptions so;
  auto seq = openSequence(a.dataset, so);
  const DatasetCalibration calib = loadDatasetCalibration(seq->calibrationFiles());
  if (!calib.camera)
    throw InputError(a.dataset + ": no camera calibration found (Kalibr camchain.yaml next to mav0/, or "
                                 "mav0/cam0/sensor.yaml)");
  const CameraCalibration& cam = *calib.camera;
  if (cam.timeshift_cam_imu != 0.0) {
    so.dataset.timeshift_cam_imu = cam.timeshift_cam_imu;
    seq = openSequence(a.dataset, so);
  }
  TPTIO_LOG(Info) << "track: " << seq->describe() << ", " << seq->frames().size() << " frames, camera from "
                  << calib.camera_source;
  if (seq->frames().empty()) throw InputError(a.dataset + ": no camera frames");

  FrontendConfig cfg;
  cfg.max_features = a.max_features;
  cfg.detector = a.detector;
  cfg.detector_model = a.detector_model;
  std::unique_ptr<Frontend> fe;
  try {
    fe = makeFrontend(a.frontend, cam.camera, cam.T_c_i, cfg);
  } catch (const std::invalid_argument& e) {
    throw InputError(std::string("--frontend/--detector: ") + e.what());
  }

  std::ofstream csv(a.out);
  if (!csv) throw InputError(a.out + ": cannot open for writing");
  csv << "timestamp_ns,feature_id,u,v,track_length\n";
  csv << std::fixed << std::setprecision(3);
  if (!a.viz.empty()) {
    std::error_code ec;
    fs::create_directories(a.viz, ec);
    if (ec) throw InputError(a.viz + ": cannot create folder: " + ec.message());
    TPTIO_LOG(Info) << "--viz: writing 8-bit display views (1-99 percentile stretch) to " << a.viz;
  }

  std::unique_ptr<odometry::TrackVideoWriter> video;
  if (!a.video.empty()) {
    odometry::TrackVideoOptions vo;
    if (seq->frameRateHz() > 0) vo.fps = seq->frameRateHz();
    video = std::make_unique<odometry::TrackVideoWriter>(a.video, vo);
  }

  std::vector<ImuSample> imu_batch;
  std::map<std::int64_t, Vec2> previous;
  std::map<std::int64_t, int> final_length;
  std::vector<double> t_pyr, t_pred, t_track, t_rej, t_det, t_total;
  long frames = 0, frozen = 0, skipped = 0, feature_sum = 0;
  bool size_checked = false;
  for (const Measurement& m : seq->stream()) {
    if (m.kind == Measurement::Kind::Imu) {
      if (!a.no_imu) imu_batch.push_back(seq->imu()[m.index]);
      continue;
    }
    if (a.max_frames > 0 && frames >= a.max_frames) break;
    const FrameRef& ref = seq->frames()[m.index];
    LoadedImage li = seq->loadFrame(m.index);
    if (!li.ok()) {
      TPTIO_LOG(Warn) << li.error << " (frame skipped)";
      ++skipped;
      continue;
    }
    if (!size_checked) {
      const std::string problem = checkImage(li.image, cam.camera.width(), cam.camera.height(), 0);
      if (!problem.empty()) throw InputError(ref.path + ": " + problem + " (calibration " + calib.camera_source + ")");
      if (li.image.depth() != CV_16U)
        TPTIO_LOG(Warn) << ref.path << ": " << li.bit_depth << "-bit images; the radiometric tracker is meant for 16-bit data";
      size_checked = true;
    }
    if (li.image.size() != cv::Size(cam.camera.width(), cam.camera.height())) {
      TPTIO_LOG(Warn) << ref.path << ": image size changed (frame skipped)";
      ++skipped;
      continue;
    }
    FrameFeatures ff = fe->process(ref.t, li.image, imu_batch);
    ff.t = ref.t;
    imu_batch.clear();
    ++frames;
    if (video) video->write(li.image, ff);
    const auto& st = fe->lastStats();
    if (ff.frozen) {
      ++frozen;
      continue;
    }
    t_pyr.push_back(st.timings.pyramid);
    t_pred.push_back(st.timings.prediction);
    t_track.push_back(st.timings.tracking);
    t_rej.push_back(st.timings.rejection);
    t_det.push_back(st.timings.detection);
    t_total.push_back(st.timings.total());
    feature_sum += static_cast<long>(ff.features.size());
    for (const auto& f : ff.features) {
      csv << ref.t_file << ',' << f.id << ',' << f.uv.x() << ',' << f.uv.y() << ',' << f.track_length << '\n';
      final_length[f.id] = f.track_length;
    }
    csv.flush();
    if (!a.viz.empty()) {
      cv::Mat vis;
      drawTracks(li.image, ff, previous, vis);
      const std::string p = (fs::path(a.viz) / (std::to_string(ref.t_file) + ".png")).string();
      if (!cv::imwrite(p, vis)) throw InputError(p + ": cannot write");
    }
    previous.clear();
    for (const auto& f : ff.features) previous[f.id] = f.uv;
  }
  if (!csv) throw InputError(a.out + ": write failed");
  if (video) video->close();

  double len_sum = 0;
  for (const auto& kv : final_length) len_sum += kv.second;
  const long tracked_frames = frames - frozen;
  const auto& lost = fe->totalLost();
  std::cout << std::fixed << std::setprecision(2);
  std::cout << "frontend " << fe->name() << ": " << frames << " frames (" << frozen << " frozen, " << skipped
            << " skipped), " << (tracked_frames ? double(feature_sum) / tracked_frames : 0.0)
            << " features per frame, " << final_length.size() << " tracks, mean track length "
            << (final_length.empty() ? 0.0 : len_sum / final_length.size()) << " frames\n";
  std::cout << "tracks lost: out_of_image " << lost.out_of_image << ", not_converged " << lost.not_converged
            << ", low_zncc " << lost.low_zncc << ", bad_template " << lost.bad_template << ", forward_backward "
            << lost.forward_backward << ", geometric " << lost.geometric << ", crowded " << lost.crowded
            << ", lk_failed " << lost.lk_failed << ", sensor_pinned " << lost.sensor_pinned << "\n";
  std::cout << "median ms per frame: pyramid " << median(t_pyr) << ", prediction " << median(t_pred)
            << ", tracking " << median(t_track) << ", rejection " << median(t_rej) << ", detection "
            << median(t_det) << ", total " << median(t_total) << "\n";
  std::cout << "wrote " << a.out << (a.viz.empty() ? "" : ", " + a.viz + "/*.png")
            << (video ? ", " + video->output() : std::string()) << "\n";
  return kExitOk;
}

}  // namespace

void addTrack(CLI::App& app, Registry& reg) {
  auto args = std::make_shared<TrackArgs>();
  auto* sub = app.add_subcommand("track", "run the frontend (detection + tracking) on a dataset");
  sub->add_option("dataset", args->dataset, "EuRoC/ASL folder (or ROS1 bag) with calibration alongside")->required();
  sub->add_option("--out", args->out, "tracks csv: timestamp_ns,feature_id,u,v,track_length")->capture_default_str();
  sub->add_option("--viz", args->viz, "write PNG frames with the tracks drawn into this folder");
  sub->add_option("--video", args->video,
                  "track video MP4 (through ffmpeg; PNG frames in FILE-without-extension_frames/ without it)");
  std::string names;
  for (const auto& n : frontendNames()) names += (names.empty() ? "" : ", ") + n;
  sub->add_option("--frontend", args->frontend, "frontend: " + names)->capture_default_str();
  std::string dnames;
  for (const auto& n : detectorNames()) dnames += (dnames.empty() ? "" : ", ") + n;
  sub->add_option("--detector", args->detector, "detector of the radiometric frontends: " + dnames)
      ->capture_default_str();
  sub->add_option("--detector-model", args->detector_model, "model file for learned detectors (ThermalPoint .onnx)");
  sub->add_option("--max-features", args->max_features, "features tracked at most")
      ->capture_default_str()
      ->check(CLI::Range(1, 5000));
  sub->add_option("--max-frames", args->max_frames, "stop after this many frames (0: all)")->capture_default_str();
  sub->add_flag("--no-imu", args->no_imu, "ignore the IMU (no gyro prior)");
  reg.push_back({sub, [args] { return runTrack(*args); }});
}

}  // namespace tptio::app
