#include "tptio/odometry/pipeline.h"

#include <chrono>
#include <condition_variable>
#include <deque>
#include <exception>
#include <future>
#include <mutex>
#include <optional>
#include <stdexcept>
#include <thread>

#include "tptio/core/error.h"
#include "tptio/core/log.h"
#include "tptio/core/stopwatch.h"

namespace tptio::odometry {
namespace {
using Clock = std::chrono::steady_clock;
backend::EstimatorConfig withNoise(backend::EstimatorConfig e, const ImuCalibration& imu) {
  e.imu_noise = toImuNoise(imu);
  return e;
}
}  // namespace

Odometry::Odometry(const OdometryConfig& config, const CameraCalibration& camera, const ImuCalibration& imu)
    : cfg_(config) {
  try {
    frontend_ = makeFrontend(config.frontend_name, camera.camera, camera.T_c_i, config.frontend);
  } catch (const std::invalid_argument& e) {
    throw InputError(std::string("frontend: ") + e.what());
  }
  estimator_ = std::make_unique<backend::Estimator>(withNoise(config.estimator, imu), camera.camera, camera.T_c_i);
}

std::string imageTypeProblem(const cv::Mat& image) {
  const int t = image.type();
  if (t == CV_8UC1 || t == CV_16UC1 || t == CV_32FC1) return "";
  static const char* const kDepth[] = {"unsigned 8-bit", "signed 8-bit", "unsigned 16-bit", "signed 16-bit",
                                       "signed 32-bit", "32-bit float", "64-bit float", "16-bit float"};
  const int d = image.depth();
  return std::to_string(image.channels()) + "-channel " + (d >= 0 && d < 8 ? kDepth[d] : "unknown") +
         " pixels (expected one channel of unsigned 8/16-bit or 32-bit float)";
}

FrameRecord recordOf(Timestamp t, const FrameFeatures& ff, const backend::FrameResult& r,
                     const backend::Estimator& estimator) {
  FrameRecord rec;
  rec.t = t;
  rec.valid = r.valid;
  rec.state = r.state;
  if (!r.valid) rec.state.t = t;  // valid: the state's own time (the image time + the time offset)
  rec.frozen = ff.frozen;
  rec.imu_only = r.imu_only;
  rec.keyframe = r.keyframe;
  rec.reset = r.reset;
  rec.features = static_cast<int>(ff.features.size());
  rec.features_used = r.features_used;
  rec.status = estimator.status();
  rec.time_offset_s = estimator.timeOffset();
  return rec;
}

FrameRecord Odometry::process(Timestamp t, const cv::Mat& image, const std::vector<ImuSample>& imu_since_last) {
  const auto t0 = Clock::now();
  last_features_ = track(t, image, imu_since_last, estimator_->gyroBias());
  const auto t1 = Clock::now();
  FrameRecord rec = estimate(last_features_, imu_since_last);
  rec.frontend_ms = msBetween(t0, t1);
  rec.frontend_stages = frontend_->lastStats().timings;
  rec.frame_features = &last_features_;
  return rec;
}

FrameFeatures Odometry::track(Timestamp t, const cv::Mat& image, const std::vector<ImuSample>& imu_since_last,
                              const Vec3& gyro_bias) {
  FrameFeatures ff = frontend_->process(t, image, imu_since_last, gyro_bias);
  ff.t = t;
  return ff;
}

FrameRecord Odometry::estimate(const FrameFeatures& features, const std::vector<ImuSample>& imu_since_last) {
  const auto t0 = Clock::now();
  for (const auto& s : imu_since_last) estimator_->addImu(s);
  const backend::FrameResult r = estimator_->addFrame(features);
  FrameRecord rec = recordOf(features.t, features, r, *estimator_);
  rec.backend_ms = msSince(t0);
  rec.frame_features = &features;
  return rec;
}

namespace {

struct Packet {
  Timestamp t = 0, t_file = 0;
  cv::Mat image;
  std::vector<ImuSample> imu;
  Clock::time_point available;
  double load_ms = 0;
};

// Loads frame i; a frame that does not load, has another size than the calibration or another
// bit depth than the run's first frame (*depth, set by it) is skipped with a warning naming it.
bool loadChecked(const Sequence& seq, std::size_t i, LoadedImage li, const CameraCalibration& cam, int* depth,
                 cv::Mat* image, RunStats* st) {
  std::string problem;
  if (!li.ok()) {
    problem = li.error;
  } else if (!(problem = imageTypeProblem(li.image)).empty()) {
    problem = seq.frames()[i].path + ": " + problem;
  } else {
    problem = checkImage(li.image, cam.camera.width(), cam.camera.height(), *depth);
    if (!problem.empty()) problem = seq.frames()[i].path + ": " + problem + " (expected: the calibration's size, the first frame's bit depth)";
  }
  if (!problem.empty()) {
    TPTIO_LOG(Warn) << problem << " (frame skipped)";
    ++st->skipped;
    return false;
  }
  if (*depth == 0) *depth = li.bit_depth;
  *image = li.image;
  return true;
}

// Replay: the next frame's image is read and decoded on a second thread while the current one is
// processed (PNG decoding is ~15 % of a frame at 640x512). Frames are still processed one by one
// in order on the calling thread, so the replay stays deterministic.
class FramePrefetcher {
 public:
  explicit FramePrefetcher(const Sequence& seq) : seq_(seq) {
    for (const Measurement& m : seq.stream())
      if (m.kind == Measurement::Kind::Image) order_.push_back(m.index);
  }
  /// Frame `index` (from the prefetch when it was the expected one); starts loading the next.
  LoadedImage load(std::size_t index) {
    LoadedImage li;
    if (pending_.valid() && pending_index_ == index) {
      li = pending_.get();  // rethrows what loadFrame threw
    } else {
      if (pending_.valid()) pending_.wait();
      li = seq_.loadFrame(index);
    }
    while (cursor_ < order_.size() && order_[cursor_] <= index) ++cursor_;
    if (cursor_ < order_.size()) {
      pending_index_ = order_[cursor_];
      pending_ = std::async(std::launch::async, [this, k = pending_index_] { return seq_.loadFrame(k); });
    }
    return li;
  }

 private:
  const Sequence& seq_;
  std::vector<std::size_t> order_;  ///< camera frame indices in stream order
  std::size_t cursor_ = 0;
  std::future<LoadedImage> pending_;  ///< std::async: its destructor waits for the load
  std::size_t pending_index_ = 0;
};

RunStats runReplay(const Sequence& seq, const OdometryConfig& config, const CameraCalibration& camera,
                   const ImuCalibration& imu, const std::function<void(const FrameRecord&)>& on_frame,
                   const std::function<bool()>& stop) {
  RunStats st;
  const auto start = Clock::now();
  Odometry odo(config, camera, imu);
  // A frame between the stages: loaded and tracked, waiting for the estimator.
  struct Tracked {
    Timestamp t = 0, t_file = 0;
    cv::Mat image;
    std::vector<ImuSample> imu;
    FrameFeatures ff;
    double load_ms = 0, frontend_ms = 0;
    FrontendTimings stages;
    Clock::time_point begin;
  };
  const auto trackOne = [&odo](Tracked* f, const Vec3& bias) {
    const auto t0 = Clock::now();
    f->ff = odo.track(f->t, f->image, f->imu, bias);
    f->frontend_ms = msSince(t0);
    f->stages = odo.frontend().lastStats().timings;
  };
  const auto estimateOne = [&](Tracked& f) {
    FrameRecord rec = odo.estimate(f.ff, f.imu);
    rec.t_file = f.t_file;
    rec.load_ms = f.load_ms;
    rec.frontend_ms = f.frontend_ms;
    rec.frontend_stages = f.stages;
    // Overlapped: the frame's own stages (its tracking ran beside the previous frame's solve).
    rec.total_ms = config.pipeline.replay_overlap ? rec.load_ms + rec.frontend_ms + rec.backend_ms
                                                  : msSince(f.begin);
    rec.latency_ms = msSince(f.begin);
    rec.image = &f.image;
    ++st.frames;
    st.valid += rec.valid;
    st.frozen += rec.frozen;
    if (on_frame) on_frame(rec);
  };
  std::vector<ImuSample> batch;
  int depth = 0;
  FramePrefetcher prefetch(seq);
  std::optional<Tracked> waiting;  // overlapped mode: tracked, not yet estimated
  for (const Measurement& m : seq.stream()) {
    if (stop && stop()) break;
    if (m.kind == Measurement::Kind::Imu) {
      batch.push_back(seq.imu()[m.index]);
      continue;
    }
    if (config.pipeline.max_frames > 0 && st.frames + (waiting ? 1 : 0) >= config.pipeline.max_frames) break;
    Tracked f;
    f.begin = Clock::now();
    if (!loadChecked(seq, m.index, prefetch.load(m.index), camera, &depth, &f.image, &st)) continue;
    f.load_ms = msSince(f.begin);
    f.t = seq.frames()[m.index].t;
    f.t_file = seq.frames()[m.index].t_file;
    f.imu = std::move(batch);
    batch.clear();
    if (!config.pipeline.replay_overlap) {
      trackOne(&f, odo.estimator().gyroBias());
      estimateOne(f);
      continue;
    }
    // Track this frame on a second thread (with the bias as it is before the waiting frame's
    // update: always the bias after frame k-1, so the run is deterministic) while the estimator
    // takes the waiting frame. The two touch disjoint objects (frontend / estimator).
    const Vec3 bias = odo.estimator().gyroBias();
    auto tracking = std::async(std::launch::async, trackOne, &f, bias);
    if (waiting) {
      try {
        estimateOne(*waiting);
      } catch (...) {
        tracking.wait();
        throw;
      }
    }
    tracking.get();
    waiting = std::move(f);
  }
  if (waiting) estimateOne(*waiting);
  st.resets = odo.estimator().resetCount();
  st.initializations = odo.estimator().initCount();
  st.wall_s = std::chrono::duration<double>(Clock::now() - start).count();
  return st;
}

RunStats runRealtime(const Sequence& seq, const OdometryConfig& config, const CameraCalibration& camera,
                     const ImuCalibration& imu, const std::function<void(const FrameRecord&)>& on_frame,
                     const std::function<bool()>& stop) {
  RunStats st;
  const auto start = Clock::now();
  Odometry odo(config, camera, imu);
  // The frontend runs in the reader thread; the estimator in the backend thread. The gyro bias
  // travels back under a mutex.
  struct Tracked {
    Packet p;
    FrameFeatures ff;
    double frontend_ms = 0;
    FrontendTimings stages;
  };
  std::mutex mu;
  std::condition_variable cv;
  std::deque<Tracked> queue;
  bool done = false;
  Vec3 gyro_bias = Vec3::Zero();
  long dropped = 0;
  std::exception_ptr backend_error;
  const std::size_t cap = static_cast<std::size_t>(std::max(1, config.pipeline.queue_size));

  std::thread backend([&] {
    for (;;) {
      Tracked item;
      {
        std::unique_lock<std::mutex> lock(mu);
        cv.wait(lock, [&] { return done || !queue.empty(); });
        if (queue.empty()) return;
        item = std::move(queue.front());
        queue.pop_front();
      }
      try {
        const auto t0 = Clock::now();
        for (const auto& s : item.p.imu) odo.estimator().addImu(s);
        const backend::FrameResult r = odo.estimator().addFrame(item.ff);
        const auto t1 = Clock::now();
        FrameRecord rec = recordOf(item.p.t, item.ff, r, odo.estimator());
        rec.t_file = item.p.t_file;
        rec.load_ms = item.p.load_ms;
        rec.frontend_ms = item.frontend_ms;
        rec.frontend_stages = item.stages;
        rec.backend_ms = msBetween(t0, t1);
        rec.total_ms = rec.load_ms + rec.frontend_ms + rec.backend_ms;
        rec.latency_ms = msBetween(item.p.available, t1);
        rec.image = &item.p.image;
        rec.frame_features = &item.ff;
        {
          std::lock_guard<std::mutex> lock(mu);
          gyro_bias = odo.estimator().gyroBias();
          ++st.frames;
          st.valid += rec.valid;
          st.frozen += rec.frozen;
        }
        if (on_frame) on_frame(rec);
      } catch (...) {
        // An exception must not escape the thread (std::terminate): the reader stops and
        // rethrows it after the join.
        std::lock_guard<std::mutex> lock(mu);
        backend_error = std::current_exception();
        return;
      }
    }
  });

  std::vector<ImuSample> batch;
  Timestamp t_first = -1;
  long handed = 0;
  int depth = 0;
  try {
    for (const Measurement& m : seq.stream()) {
      if (stop && stop()) break;
      if (m.kind == Measurement::Kind::Imu) {
        batch.push_back(seq.imu()[m.index]);
        continue;
      }
      if (config.pipeline.max_frames > 0 && handed >= config.pipeline.max_frames) break;
      {
        std::lock_guard<std::mutex> lock(mu);
        if (backend_error) break;
      }
      const FrameRef& ref = seq.frames()[m.index];
      if (t_first < 0) t_first = ref.t;
      if (config.pipeline.realtime_speed > 0) {  // the frame "arrives" at its recorded time
        const auto due = start + std::chrono::nanoseconds(static_cast<long long>(
                                     static_cast<double>(ref.t - t_first) / config.pipeline.realtime_speed));
        std::this_thread::sleep_until(due);
      }
      Packet p;
      p.available = Clock::now();
      p.t = ref.t;
      p.t_file = ref.t_file;
      RunStats load_stats;
      if (!loadChecked(seq, m.index, seq.loadFrame(m.index), camera, &depth, &p.image, &load_stats)) {
        st.skipped += load_stats.skipped;
        continue;
      }
      p.load_ms = msBetween(p.available, Clock::now());
      p.imu = std::move(batch);
      batch.clear();
      Vec3 bg;
      {
        std::lock_guard<std::mutex> lock(mu);
        bg = gyro_bias;
      }
      const auto t0 = Clock::now();
      Tracked item;
      item.ff = odo.frontend().process(p.t, p.image, p.imu, bg);
      item.ff.t = p.t;
      item.frontend_ms = msBetween(t0, Clock::now());
      item.stages = odo.frontend().lastStats().timings;
      // The image travels with its features (for on_frame, e.g. the track video); the queue
      // bounds how many are held.
      item.p = std::move(p);
      ++handed;
      {
        std::lock_guard<std::mutex> lock(mu);
        if (queue.size() >= cap) {
          // Drop the oldest waiting frame; its IMU samples go in front of the next one's.
          Tracked old = std::move(queue.front());
          queue.pop_front();
          auto& next_imu = queue.empty() ? item.p.imu : queue.front().p.imu;
          next_imu.insert(next_imu.begin(), old.p.imu.begin(), old.p.imu.end());
          ++dropped;
        }
        queue.push_back(std::move(item));
      }
      cv.notify_one();
    }
  } catch (...) {
    {
      std::lock_guard<std::mutex> lock(mu);
      done = true;
    }
    cv.notify_one();
    backend.join();
    throw;
  }
  {
    std::lock_guard<std::mutex> lock(mu);
    done = true;
  }
  cv.notify_one();
  backend.join();
  if (backend_error) std::rethrow_exception(backend_error);
  st.dropped = dropped;
  st.resets = odo.estimator().resetCount();
  st.initializations = odo.estimator().initCount();
  st.wall_s = std::chrono::duration<double>(Clock::now() - start).count();
  return st;
}

}  // namespace

RunStats runSequence(const Sequence& seq, const OdometryConfig& config, const CameraCalibration& camera,
                     const ImuCalibration& imu, const std::function<void(const FrameRecord&)>& on_frame,
                     const std::function<bool()>& stop) {
  return config.pipeline.realtime ? runRealtime(seq, config, camera, imu, on_frame, stop)
                                  : runReplay(seq, config, camera, imu, on_frame, stop);
}

}  // namespace tptio::odometry
