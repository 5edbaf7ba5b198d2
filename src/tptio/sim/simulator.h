#pragma once
// The thermal-inertial simulator: a world, a trajectory, a thermal camera, an IMU.
//
//   tptio::sim::Simulator sim(tptio::sim::scenarioConfig("demo"));
//   for (int k = 0; k < sim.frameCount(); ++k) {
//     tptio::sim::SimFrame f = sim.frame(k);       // raw 14-bit counts, CV_16UC1
//     ...                                         // f.T_w_c: ground-truth camera pose
//   }
//   const auto& imu = sim.imu();                   // samples + ground truth (IMU frame)
//   tptio::sim::writeDataset(sim, "out/demo");     // EuRoC/ASL folder + Kalibr yaml
//
// Clocks: frame timestamps are camera time, IMU samples and ground truth IMU time, with
// t_imu = t_cam + timeshift_cam_imu (Kalibr). Sequence time 0 is config.epoch_ns.
// Frames: T_w_b is the IMU (body) frame in a gravity-aligned world (z up); T_w_c the camera
// (x right, y down, z forward) in the world, T_w_c = T_w_b * T_c_i^-1.
#include <memory>
#include <optional>
#include <string>

#include <opencv2/core.hpp>

#include "tptio/data/calibration.h"
#include "tptio/sim/render.h"
#include "tptio/sim/scenario.h"

namespace tptio::sim {

struct SimFrame {
  int index = 0;
  Timestamp t_ns = 0;        ///< camera clock
  cv::Mat image;             ///< CV_16UC1 raw counts (14-bit)
  cv::Mat depth;             ///< CV_32FC1 z-depth (m) of what the image shows, 0 = none (empty unless enabled)
  cv::Mat visible;           ///< CV_8UC1 co-registered visible image (empty unless config.cam1)
  bool frozen = false;       ///< NUC freeze: the image repeats frame `source_index`
  int source_index = 0;      ///< the frame whose exposure this image shows
  Timestamp source_t_ns = 0;
  SE3 T_w_c;                 ///< camera pose of the exposure shown (= this frame's unless frozen)
  SE3 T_w_c_now;             ///< camera pose at this frame's timestamp
  /// Camera pose whose view the image shows once the microbolometer lag is accounted for, to
  /// first order: the exposure's pose meanLagDelay() earlier (= T_w_c without lag). Exact for
  /// uniform motion; Simulator::seenCorrespondence() gives image correspondences that hold for
  /// any motion. T_w_c / T_w_c_now are the poses at the timestamps.
  SE3 T_w_c_seen;
  int nuc_epoch = 0;         ///< NUCs completed before this frame
  double gain = 1.0;         ///< global gain factor of the sensor
  double offset_counts = 0;  ///< global offset O(t)
  double smoke_density = 0;  ///< 0..1 at the camera
};

struct ImuData {
  std::vector<ImuSample> samples;
  std::vector<NavState> truth;  ///< at the sample times (IMU clock)
  bool simulated = true;        ///< false: copied from config.imu_file (biases unknown -> 0)
};

class Simulator {
 public:
  /// Builds world, trajectory and sensors. Throws InputError for bad configuration / files.
  explicit Simulator(const SimConfig& config);
  ~Simulator();

  const SimConfig& config() const { return cfg_; }
  const Scene& scene() const { return scene_; }
  const BodyTrajectory& trajectory() const { return traj_; }
  const CameraModel& camera() const { return camera_; }
  ThermalSensor& sensor() { return *sensor_; }

  int frameCount() const { return frame_count_; }
  Timestamp frameTime(int k) const;  ///< camera clock, ns
  /// Renders frame k (any order; sequential access reuses the last frame for NUC freezes).
  /// Not thread-safe: one Simulator per thread.
  SimFrame frame(int k);
  /// The scene irradiance (K, after the lag and the optics) of the last exposure rendered; what
  /// the sensor's gain non-uniformity multiplies (ThermalSensor::fixedPattern).
  const std::vector<float>& lastIrradiance() const { return irradiance_; }
  /// IMU samples and ground truth (computed on first use).
  const ImuData& imu();

  /// Body state at an IMU-clock timestamp, and camera pose at a camera-clock timestamp.
  MotionState motion(Timestamp t_imu_ns) const;
  SE3 cameraPose(Timestamp t_cam_ns) const;
  SE3 T_c_i() const { return cfg_.camera.T_c_i; }

  CameraCalibration cam0Calibration() const;
  ImuCalibration imuCalibration() const;

  // ---- ground-truth geometry (for tracking benchmarks) ------------------------------------
  /// z-depth map (CV_32FC1, m, 0 = no surface) for any camera pose.
  cv::Mat renderDepth(const SE3& T_w_c);
  /// World point seen at a (distorted) pixel, by ray casting.
  std::optional<Vec3> pointAt(const SE3& T_w_c, const Vec2& uv) const;
  /// Pixel of a world point if in front of the camera and inside the image (no occlusion test).
  std::optional<Vec2> project(const SE3& T_w_c, const Vec3& p_w) const;
  /// Where the surface point seen at uv_a from pose a appears from pose b; nullopt when it
  /// leaves the image or is occluded (the surface seen there is farther than rel_tol * range
  /// from the point).
  std::optional<Vec2> correspondence(const SE3& T_w_ca, const Vec2& uv_a, const SE3& T_w_cb,
                                     double rel_tol = 0.01) const;
  /// Pixel where the image exposed at camera time t_cam_ns shows the world point p_w. With the
  /// microbolometer lag: the centre of the point's smear as the sensor draws it, the mean of its
  /// projections at t and lagReference() (2 tau) before (ThermalSensor::optics smears along the
  /// straight line between them, the kernel's mean at its middle). The projection from
  /// SimFrame::T_w_c_seen (the pose at t - tau) equals it only for uniform image motion:
  /// accelerating and oscillating motion (a walk's bounce) differ by a second-order term,
  /// which shortened lab_loop's frame-to-frame flow by 2.3 % against the rendered images.
  /// Without lag: the projection at t. nullopt when the point is behind the camera at either time.
  std::optional<Vec2> seenPixel(const Vec3& p_w, Timestamp t_cam_ns) const;
  /// correspondence() between the images exposed at t_a and t_b (seen from T_w_ca_seen and
  /// T_w_cb_seen, their SimFrame::T_w_c_seen) by seenPixel(): the surface point at uv_a moves by
  /// seenPixel(t_b) - seenPixel(t_a). nullopt as correspondence() (out of the image, occluded).
  std::optional<Vec2> seenCorrespondence(const SE3& T_w_ca_seen, Timestamp t_a, const Vec2& uv_a,
                                         const SE3& T_w_cb_seen, Timestamp t_b, double rel_tol = 0.01) const;

 private:
  /// project() of p_w from T_w_c when nothing nearer than (1 - rel_tol) of its range is seen there.
  std::optional<Vec2> visibleAt(const Vec3& p_w, const SE3& T_w_c, double rel_tol) const;
  void renderExposure(int k, SimFrame* f);
  SimConfig cfg_;
  CameraModel camera_;
  BodyTrajectory traj_;
  Scene scene_;
  std::unique_ptr<Renderer> renderer_;
  std::unique_ptr<ThermalSensor> sensor_;
  RenderBuffers buffers_;
  std::vector<float> irradiance_;
  int k0_ = 0, frame_count_ = 0;
  std::optional<SimFrame> last_;
  std::unique_ptr<ImuData> imu_;
};

struct WriteOptions {
  bool progress = false;  ///< progress bar on stderr
  int queue_frames = 6;   ///< frames buffered for the writer thread (memory bound)
};

/// Writes the dataset (layout in docs/simulator.md):
///   DIR/mav0/cam0/data/<t_ns>.png (16-bit), DIR/mav0/cam0/data.csv, DIR/mav0/cam0/frames.csv,
///   DIR/mav0/imu0/data.csv, DIR/mav0/state_groundtruth_estimate0/data.csv,
///   [DIR/mav0/depth0/data/<t_ns>.png (uint16 mm)], [DIR/mav0/cam1/...],
///   DIR/camchain.yaml, DIR/imu.yaml, DIR/scenario.yaml.
/// Returns the number of frames written.
int writeDataset(Simulator& sim, const std::string& out_dir, const WriteOptions& options = {});

/// Reads an EuRoC/ASL IMU csv (t_ns, w xyz, a xyz). Throws InputError naming file and line.
std::vector<ImuSample> readImuCsv(const std::string& path);

}  // namespace tptio::sim
