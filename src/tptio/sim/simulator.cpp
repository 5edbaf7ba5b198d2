#include "tptio/sim/simulator.h"

#include <unistd.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <condition_variable>
#include <cstdio>
#include <deque>
#include <filesystem>
#include <fstream>
#include <mutex>
#include <sstream>
#include <thread>

#include <opencv2/imgcodecs.hpp>

#include "tptio/core/error.h"
#include "tptio/core/log.h"
#include "tptio/results/trajectory_io.h"
#include "tptio/sim/rng.h"

namespace tptio::sim {

namespace fs = std::filesystem;

std::vector<ImuSample> readImuCsv(const std::string& path) {
  std::ifstream in(path);
  if (!in) throw InputError(where(path, 0, "cannot open IMU file"));
  std::vector<ImuSample> out;
  std::string line;
  long lineno = 0;
  while (std::getline(in, line)) {
    ++lineno;
    const auto first = line.find_first_not_of(" \t\r");
    if (first == std::string::npos || line[first] == '#') continue;
    std::replace(line.begin(), line.end(), ',', ' ');
    std::istringstream ss(line);
    long long t;
    double v[6];
    if (!(ss >> t)) throw InputError(where(path, lineno, "expected 't_ns wx wy wz ax ay az'"));
    for (double& x : v)
      if (!(ss >> x) || !std::isfinite(x)) throw InputError(where(path, lineno, "expected 7 finite numbers"));
    if (!out.empty() && t <= out.back().t) throw InputError(where(path, lineno, "timestamps must increase"));
    ImuSample s;
    s.t = t;
    s.gyro = Vec3(v[0], v[1], v[2]);
    s.accel = Vec3(v[3], v[4], v[5]);
    out.push_back(s);
  }
  if (out.empty()) throw InputError(where(path, 0, "no IMU samples"));
  return out;
}

Simulator::Simulator(const SimConfig& config) : cfg_(config), camera_(buildCamera(config.camera)) {
  if (!(cfg_.duration_s >= 0.5)) throw InputError("--duration: must be at least 0.5 s");
  Eigen::AlignedBox3d bounds;
  if (!cfg_.trajectory_file.empty()) {
    const Trajectory poses = results::readTrajectory(cfg_.trajectory_file);
    if (poses.size() < 4) throw InputError(where(cfg_.trajectory_file, 0, "need at least 4 poses"));
    std::vector<double> gaps;
    for (size_t i = 1; i < poses.size(); ++i) gaps.push_back(toSeconds(poses[i].t - poses[i - 1].t));
    std::nth_element(gaps.begin(), gaps.begin() + gaps.size() / 2, gaps.end());
    const double dt = std::max(0.05, gaps[gaps.size() / 2]);
    Timestamp t_first = 0;
    traj_ = interpolatePoses(poses, dt, &t_first);
    cfg_.epoch_ns = t_first;
    const double span = toSeconds(poses.back().t - poses.front().t);
    cfg_.duration_s = std::min(cfg_.duration_s, span);
    for (const auto& p : poses)
      if (p.t - t_first <= fromSeconds(cfg_.duration_s)) bounds.extend(p.T_w_b.t);
    if (cfg_.start_offset_s != 0) TPTIO_LOG(Warn) << "start_offset_s is ignored with a trajectory file";
  } else {
    traj_ = buildMotion(cfg_);
  }
  scene_ = buildWorld(cfg_, cfg_.trajectory_file.empty() ? nullptr : &bounds);
  const int threads = cfg_.threads > 0 ? cfg_.threads : std::max(1u, std::thread::hardware_concurrency());
  renderer_ = std::make_unique<Renderer>(&scene_, camera_, threads);
  sensor_ = std::make_unique<ThermalSensor>(cfg_.sensor, camera_.width(), camera_.height(), cfg_.seed, cfg_.duration_s + 1.0);
  sensor_->setThreads(threads);
  // Frames k with trajectory time k / rate + timeshift inside [0, duration].
  const double td = cfg_.camera.timeshift_cam_imu, rate = cfg_.camera.rate_hz;
  k0_ = static_cast<int>(std::ceil(-td * rate - 1e-9));
  const int k1 = static_cast<int>(std::floor((cfg_.duration_s - td) * rate + 1e-9));
  frame_count_ = std::max(0, k1 - k0_ + 1);
}

Simulator::~Simulator() = default;

Timestamp Simulator::frameTime(int k) const {
  return cfg_.epoch_ns + static_cast<Timestamp>(std::llround((k0_ + k) * 1e9 / cfg_.camera.rate_hz));
}

MotionState Simulator::motion(Timestamp t_imu_ns) const { return traj_.at(toSeconds(t_imu_ns - cfg_.epoch_ns)); }

SE3 Simulator::cameraPose(Timestamp t_cam_ns) const {
  const double s = toSeconds(t_cam_ns - cfg_.epoch_ns) + cfg_.camera.timeshift_cam_imu;
  return traj_.at(s).T_w_b * cfg_.camera.T_c_i.inverse();
}

void Simulator::renderExposure(int k, SimFrame* f) {
  const Timestamp t_ns = frameTime(k);
  const double t_cam = toSeconds(t_ns - cfg_.epoch_ns);
  const SE3 T_w_c = cameraPose(t_ns);
  const double lag = sensor_->lagReference();
  const SE3 T_w_c_lag = cameraPose(t_ns - fromSeconds(lag));
  RenderOptions opt;
  const float density = scene_.smokeDensity(T_w_c.t.cast<float>());
  opt.smoke_extinction_per_m = static_cast<float>(cfg_.smoke.lwir_extinction_per_m * density);
  opt.visible_extinction_per_m = static_cast<float>(cfg_.smoke.visible_extinction_per_m * density);
  opt.smoke_K = scene_.ambient_K + static_cast<float>(cfg_.smoke.smoke_dK);
  opt.smoke_plume_amp = static_cast<float>(cfg_.smoke.plume_amp);
  opt.vignetting = static_cast<float>(cfg_.vignetting);
  opt.housing_K = static_cast<float>(cfg_.housing_K);
  opt.visible = cfg_.cam1;
  opt.time_s = t_cam;
  renderer_->render(T_w_c, lag > 0 ? &T_w_c_lag : nullptr, opt, &buffers_);
  sensor_->optics(buffers_, &irradiance_);
  f->image.create(camera_.height(), camera_.width(), CV_16UC1);
  sensor_->detect(irradiance_, static_cast<std::uint64_t>(k0_ + k), t_cam, f->image.ptr<std::uint16_t>());
  f->T_w_c = T_w_c;
  f->T_w_c_seen = cameraPose(t_ns - fromSeconds(sensor_->meanLagDelay()));
  f->source_index = k;
  f->source_t_ns = t_ns;
  f->smoke_density = density;
  if (cfg_.depth) {
    f->depth.create(camera_.height(), camera_.width(), CV_32FC1);
    std::copy(buffers_.depth.begin(), buffers_.depth.end(), f->depth.ptr<float>());
  } else {
    f->depth.release();
  }
  if (cfg_.cam1) {
    f->visible.create(camera_.height(), camera_.width(), CV_8UC1);
    std::uint8_t* v = f->visible.ptr<std::uint8_t>();
    for (size_t i = 0; i < buffers_.visible.size(); ++i) {
      const float n = 2.0f * static_cast<float>(normal(hash64(cfg_.seed, kStreamVisibleNoise, k0_ + k, i)));
      v[i] = static_cast<std::uint8_t>(std::clamp(std::nearbyint(255.0f * buffers_.visible[i] + n), 0.0f, 255.0f));
    }
  } else {
    f->visible.release();
  }
}

SimFrame Simulator::frame(int k) {
  if (k < 0 || k >= frame_count_) throw std::out_of_range("Simulator::frame: index out of range");
  const Timestamp t_ns = frameTime(k);
  const double t_cam = toSeconds(t_ns - cfg_.epoch_ns);
  // A NUC freeze shows the last frame exposed before the NUC started.
  int source = k;
  const int nuc = sensor_->freezeAt(t_cam);
  if (nuc >= 0) {
    const double t0 = sensor_->nucEvents()[nuc].t_start;
    while (source > 0 && toSeconds(frameTime(source) - cfg_.epoch_ns) >= t0) --source;
    if (toSeconds(frameTime(source) - cfg_.epoch_ns) >= t0) source = k;  // froze before frame 0
  }
  SimFrame f;
  if (last_ && last_->source_index == source) {
    f = *last_;
    f.image = last_->image.clone();
    if (!last_->depth.empty()) f.depth = last_->depth.clone();
    if (!last_->visible.empty()) f.visible = last_->visible.clone();
  } else {
    renderExposure(source, &f);
    last_ = f;
    last_->image = f.image.clone();
    if (!f.depth.empty()) last_->depth = f.depth.clone();
    if (!f.visible.empty()) last_->visible = f.visible.clone();
  }
  f.index = k;
  f.t_ns = t_ns;
  f.frozen = source != k;
  f.T_w_c_now = cameraPose(t_ns);
  f.nuc_epoch = sensor_->epochAt(t_cam);
  f.gain = sensor_->gainAt(t_cam);
  f.offset_counts = sensor_->offsetCountsAt(t_cam);
  return f;
}

const ImuData& Simulator::imu() {
  if (imu_) return *imu_;
  imu_ = std::make_unique<ImuData>();
  if (!cfg_.imu_file.empty()) {
    const auto all = readImuCsv(cfg_.imu_file);
    const Timestamp t_end = cfg_.epoch_ns + fromSeconds(cfg_.duration_s);
    for (const auto& s : all)
      if (s.t >= cfg_.epoch_ns && s.t <= t_end) {
        imu_->samples.push_back(s);
        NavState gt;
        const MotionState m = motion(s.t);
        gt.t = s.t;
        gt.T_w_b = m.T_w_b;
        gt.v_w = m.v_w;
        imu_->truth.push_back(gt);
      }
    if (imu_->samples.empty())
      throw InputError(where(cfg_.imu_file, 0, "no IMU sample inside the sequence's time span"));
    imu_->simulated = false;
  } else {
    ImuStream s = simulateImu(traj_, cfg_.epoch_ns, 0.0, cfg_.duration_s, cfg_.imu, cfg_.seed);
    imu_->samples = std::move(s.samples);
    imu_->truth = std::move(s.truth);
  }
  return *imu_;
}

CameraCalibration Simulator::cam0Calibration() const {
  CameraCalibration c;
  c.camera = camera_;
  c.T_c_i = cfg_.camera.T_c_i;
  c.timeshift_cam_imu = cfg_.camera.timeshift_cam_imu;
  c.rostopic = "/thermal/image_raw";
  c.rate_hz = cfg_.camera.rate_hz;
  return c;
}

ImuCalibration Simulator::imuCalibration() const {
  ImuCalibration c;
  c.accelerometer_noise_density = cfg_.imu.accel_noise_density;
  c.accelerometer_random_walk = cfg_.imu.accel_random_walk;
  c.gyroscope_noise_density = cfg_.imu.gyro_noise_density;
  c.gyroscope_random_walk = cfg_.imu.gyro_random_walk;
  c.update_rate = cfg_.imu.rate_hz;
  c.rostopic = "/imu0";
  return c;
}

cv::Mat Simulator::renderDepth(const SE3& T_w_c) {
  std::vector<float> d;
  renderer_->renderDepth(T_w_c, &d);
  cv::Mat m(camera_.height(), camera_.width(), CV_32FC1);
  std::copy(d.begin(), d.end(), m.ptr<float>());
  return m;
}

std::optional<Vec3> Simulator::pointAt(const SE3& T_w_c, const Vec2& uv) const { return renderer_->raycast(T_w_c, uv); }

std::optional<Vec2> Simulator::project(const SE3& T_w_c, const Vec3& p_w) const {
  Vec2 uv;
  if (!camera_.project(T_w_c.inverse() * p_w, &uv) || !camera_.inImage(uv)) return std::nullopt;
  return uv;
}

std::optional<Vec2> Simulator::correspondence(const SE3& T_w_ca, const Vec2& uv_a, const SE3& T_w_cb, double rel_tol) const {
  const auto p = pointAt(T_w_ca, uv_a);
  if (!p) return std::nullopt;
  return visibleAt(*p, T_w_cb, rel_tol);
}

std::optional<Vec2> Simulator::visibleAt(const Vec3& p_w, const SE3& T_w_c, double rel_tol) const {
  const auto uv = project(T_w_c, p_w);
  if (!uv) return std::nullopt;
  const auto q = pointAt(T_w_c, *uv);
  if (!q) return std::nullopt;
  const double range = (p_w - T_w_c.t).norm();
  if ((*q - T_w_c.t).norm() < range * (1.0 - rel_tol)) return std::nullopt;  // something in front
  return uv;
}

std::optional<Vec2> Simulator::seenPixel(const Vec3& p_w, Timestamp t_cam_ns) const {
  Vec2 now, past;
  if (!camera_.project(cameraPose(t_cam_ns).inverse() * p_w, &now)) return std::nullopt;
  if (!(sensor_->meanLagDelay() > 0)) return now;  // no lag rendered
  if (!camera_.project(cameraPose(t_cam_ns - fromSeconds(sensor_->lagReference())).inverse() * p_w, &past))
    return std::nullopt;
  return 0.5 * (now + past);
}

std::optional<Vec2> Simulator::seenCorrespondence(const SE3& T_w_ca_seen, Timestamp t_a, const Vec2& uv_a,
                                                  const SE3& T_w_cb_seen, Timestamp t_b, double rel_tol) const {
  const auto p = pointAt(T_w_ca_seen, uv_a);
  if (!p || !visibleAt(*p, T_w_cb_seen, rel_tol)) return std::nullopt;  // out of view, occluded
  const auto a = seenPixel(*p, t_a), b = seenPixel(*p, t_b);
  if (!a || !b) return std::nullopt;
  return uv_a + (*b - *a);
}

// ---------------------------------------------------------------------------------------------
namespace {

class ProgressBar {
 public:
  ProgressBar(bool enabled, int total) : on_(enabled && isatty(STDERR_FILENO)), total_(total) {
    start_ = std::chrono::steady_clock::now();
  }
  void update(int done) {
    if (!on_) return;
    const double el = std::chrono::duration<double>(std::chrono::steady_clock::now() - start_).count();
    if (done < total_ && el - last_ < 0.2) return;
    last_ = el;
    const int width = 30, fill = total_ > 0 ? width * done / total_ : width;
    const double fps = el > 0 ? done / el : 0;
    std::fprintf(stderr, "\r[%-*s] %3d%% %d/%d frames %.1f fps ETA %.0f s ", width,
                 std::string(fill, '#').c_str(), total_ > 0 ? 100 * done / total_ : 100, done, total_, fps,
                 fps > 0 ? (total_ - done) / fps : 0.0);
    if (done >= total_) std::fprintf(stderr, "\n");
    std::fflush(stderr);
  }

 private:
  bool on_;
  int total_;
  double last_ = -1;
  std::chrono::steady_clock::time_point start_;
};

/// Encodes and writes frames on a background thread; push() blocks when `capacity` are queued.
class FrameWriter {
 public:
  struct Job {
    std::string path;
    cv::Mat image;
  };
  explicit FrameWriter(size_t capacity) : cap_(capacity), thread_([this] { loop(); }) {}
  ~FrameWriter() { finish(); }
  void push(Job j) {
    std::unique_lock<std::mutex> l(m_);
    cv_.wait(l, [&] { return q_.size() < cap_ || !error_.empty(); });
    if (!error_.empty()) throw std::runtime_error(error_);
    q_.push_back(std::move(j));
    cv_.notify_all();
  }
  void finish() {
    {
      std::lock_guard<std::mutex> l(m_);
      done_ = true;
      cv_.notify_all();
    }
    if (thread_.joinable()) thread_.join();
    if (!error_.empty()) throw std::runtime_error(error_);
  }

 private:
  void loop() {
    const std::vector<int> params = {cv::IMWRITE_PNG_COMPRESSION, 1};
    while (true) {
      Job j;
      {
        std::unique_lock<std::mutex> l(m_);
        cv_.wait(l, [&] { return !q_.empty() || done_; });
        if (q_.empty()) return;
        j = std::move(q_.front());
        q_.pop_front();
        cv_.notify_all();
      }
      if (!cv::imwrite(j.path, j.image, params)) {
        std::lock_guard<std::mutex> l(m_);
        error_ = "cannot write " + j.path;
        cv_.notify_all();
        return;
      }
    }
  }
  size_t cap_;
  std::mutex m_;
  std::condition_variable cv_;
  std::deque<Job> q_;
  bool done_ = false;
  std::string error_;
  std::thread thread_;
};

std::FILE* openOrThrow(const std::string& path) {
  std::FILE* f = std::fopen(path.c_str(), "w");
  if (!f) throw InputError(where(path, 0, "cannot create file"));
  return f;
}

}  // namespace

int writeDataset(Simulator& sim, const std::string& out_dir, const WriteOptions& options) {
  const SimConfig& cfg = sim.config();
  const fs::path root(out_dir), mav = root / "mav0";
  std::error_code ec;
  for (const char* d : {"cam0/data", "imu0", "state_groundtruth_estimate0"}) fs::create_directories(mav / d, ec);
  if (cfg.depth) fs::create_directories(mav / "depth0/data", ec);
  if (cfg.cam1) fs::create_directories(mav / "cam1/data", ec);
  if (ec || !fs::is_directory(mav / "cam0/data")) throw InputError(where(out_dir, 0, "cannot create the output folder"));

  // Calibration and parameters.
  writeCamchain((root / "camchain.yaml").string(), sim.cam0Calibration());
  if (cfg.cam1) {
    // cam1 is co-registered with cam0 (same optics and pose, as behind a beam splitter).
    std::ofstream app((root / "camchain.yaml").string(), std::ios::app);
    const CameraCalibration c = sim.cam0Calibration();
    const Eigen::Matrix4d T = c.T_c_i.matrix();
    char buf[512];
    app << "cam1:\n  camera_model: pinhole\n";
    std::snprintf(buf, sizeof buf, "  intrinsics: [%.12g, %.12g, %.12g, %.12g]\n", c.camera.fx(), c.camera.fy(),
                  c.camera.cx(), c.camera.cy());
    app << buf << "  distortion_model: " << distortionName(c.camera.distortion()) << "\n";
    const auto& k = c.camera.coeffs();
    std::snprintf(buf, sizeof buf, "  distortion_coeffs: [%.12g, %.12g, %.12g, %.12g]\n", k[0], k[1], k[2], k[3]);
    app << buf << "  resolution: [" << c.camera.width() << ", " << c.camera.height() << "]\n  T_cam_imu:\n";
    for (int r = 0; r < 4; ++r) {
      std::snprintf(buf, sizeof buf, "  - [%.15g, %.15g, %.15g, %.15g]\n", T(r, 0), T(r, 1), T(r, 2), T(r, 3));
      app << buf;
    }
    app << "  T_cn_cnm1:\n  - [1.0, 0.0, 0.0, 0.0]\n  - [0.0, 1.0, 0.0, 0.0]\n  - [0.0, 0.0, 1.0, 0.0]\n"
           "  - [0.0, 0.0, 0.0, 1.0]\n";
    std::snprintf(buf, sizeof buf, "  timeshift_cam_imu: %.12g\n", c.timeshift_cam_imu);
    app << buf << "  rostopic: /visible/image_raw\n";
  }
  writeImuYaml((root / "imu.yaml").string(), sim.imuCalibration());
  writeScenarioYaml((root / "scenario.yaml").string(), cfg);

  // IMU and ground truth.
  const ImuData& imu = sim.imu();
  {
    std::FILE* f = openOrThrow((mav / "imu0/data.csv").string());
    std::fprintf(f, "#timestamp [ns],w_RS_S_x [rad s^-1],w_RS_S_y [rad s^-1],w_RS_S_z [rad s^-1],"
                    "a_RS_S_x [m s^-2],a_RS_S_y [m s^-2],a_RS_S_z [m s^-2]\n");
    for (const auto& s : imu.samples)
      std::fprintf(f, "%lld,%.12f,%.12f,%.12f,%.12f,%.12f,%.12f\n", static_cast<long long>(s.t), s.gyro.x(),
                   s.gyro.y(), s.gyro.z(), s.accel.x(), s.accel.y(), s.accel.z());
    std::fclose(f);
  }
  results::writeEurocGroundTruth((mav / "state_groundtruth_estimate0/data.csv").string(), imu.truth);

  // Frames, streamed.
  std::FILE* cam_csv = openOrThrow((mav / "cam0/data.csv").string());
  std::fprintf(cam_csv, "#timestamp [ns],filename\n");
  std::FILE* meta = openOrThrow((mav / "cam0/frames.csv").string());
  std::fprintf(meta, "#timestamp [ns],frozen,source_timestamp [ns],nuc_epoch,gain,offset_counts,smoke_density,"
                     "p_WC_x [m],p_WC_y [m],p_WC_z [m],q_WC_w,q_WC_x,q_WC_y,q_WC_z\n");
  std::FILE* depth_csv = cfg.depth ? openOrThrow((mav / "depth0/data.csv").string()) : nullptr;
  if (depth_csv) std::fprintf(depth_csv, "#timestamp [ns],filename\n");
  std::FILE* cam1_csv = cfg.cam1 ? openOrThrow((mav / "cam1/data.csv").string()) : nullptr;
  if (cam1_csv) std::fprintf(cam1_csv, "#timestamp [ns],filename\n");
  ProgressBar bar(options.progress, sim.frameCount());
  int written = 0;
  {
    FrameWriter writer(static_cast<size_t>(std::max(1, options.queue_frames)));
    for (int k = 0; k < sim.frameCount(); ++k) {
      SimFrame f = sim.frame(k);
      const std::string name = std::to_string(f.t_ns) + ".png";
      writer.push({(mav / "cam0/data" / name).string(), f.image});
      std::fprintf(cam_csv, "%lld,%s\n", static_cast<long long>(f.t_ns), name.c_str());
      const Quat q = f.T_w_c.q.normalized();
      std::fprintf(meta, "%lld,%d,%lld,%d,%.9f,%.6f,%.4f,%.9f,%.9f,%.9f,%.9f,%.9f,%.9f,%.9f\n",
                   static_cast<long long>(f.t_ns), f.frozen ? 1 : 0, static_cast<long long>(f.source_t_ns),
                   f.nuc_epoch, f.gain, f.offset_counts, f.smoke_density, f.T_w_c.t.x(), f.T_w_c.t.y(),
                   f.T_w_c.t.z(), q.w(), q.x(), q.y(), q.z());
      if (depth_csv) {
        cv::Mat mm(f.depth.size(), CV_16UC1);
        f.depth.convertTo(mm, CV_16UC1, 1000.0);  // mm, saturating at 65.535 m, 0 = none
        writer.push({(mav / "depth0/data" / name).string(), mm});
        std::fprintf(depth_csv, "%lld,%s\n", static_cast<long long>(f.t_ns), name.c_str());
      }
      if (cam1_csv) {
        writer.push({(mav / "cam1/data" / name).string(), f.visible});
        std::fprintf(cam1_csv, "%lld,%s\n", static_cast<long long>(f.t_ns), name.c_str());
      }
      ++written;
      bar.update(written);
    }
    writer.finish();
  }
  for (std::FILE* f : {cam_csv, meta, depth_csv, cam1_csv})
    if (f) std::fclose(f);
  return written;
}

}  // namespace tptio::sim
