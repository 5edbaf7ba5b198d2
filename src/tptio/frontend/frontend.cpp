#include "tptio/frontend/frontend.h"

#include <algorithm>
#include <stdexcept>

#include "tptio/frontend/gyro_prior.h"
#include "tptio/frontend/opencv_lk_frontend.h"
#include "tptio/frontend/radiometric_frontend.h"

namespace tptio {

GeometricCheck parseGeometricCheck(const std::string& name) {
  if (name == "auto") return GeometricCheck::Auto;
  if (name == "none") return GeometricCheck::None;
  if (name == "two-point" || name == "2pt") return GeometricCheck::TwoPoint;
  if (name == "essential") return GeometricCheck::Essential;
  throw std::invalid_argument("unknown geometric check '" + name + "' (auto, none, two-point, essential)");
}

const char* toString(LossReason r) {
  switch (r) {
    case LossReason::OutOfImage: return "out_of_image";
    case LossReason::NotConverged: return "not_converged";
    case LossReason::LowZncc: return "low_zncc";
    case LossReason::BadTemplate: return "bad_template";
    case LossReason::ForwardBackward: return "forward_backward";
    case LossReason::Geometric: return "geometric";
    case LossReason::Crowded: return "crowded";
    case LossReason::LkFailed: return "lk_failed";
    case LossReason::SensorPinned: return "sensor_pinned";
  }
  return "?";
}

void TrackLossCounts::add(LossReason r) {
  switch (r) {
    case LossReason::OutOfImage: ++out_of_image; break;
    case LossReason::NotConverged: ++not_converged; break;
    case LossReason::LowZncc: ++low_zncc; break;
    case LossReason::BadTemplate: ++bad_template; break;
    case LossReason::ForwardBackward: ++forward_backward; break;
    case LossReason::Geometric: ++geometric; break;
    case LossReason::Crowded: ++crowded; break;
    case LossReason::LkFailed: ++lk_failed; break;
    case LossReason::SensorPinned: ++sensor_pinned; break;
  }
}

TrackLossCounts& TrackLossCounts::operator+=(const TrackLossCounts& o) {
  out_of_image += o.out_of_image;
  not_converged += o.not_converged;
  low_zncc += o.low_zncc;
  bad_template += o.bad_template;
  forward_backward += o.forward_backward;
  geometric += o.geometric;
  crowded += o.crowded;
  lk_failed += o.lk_failed;
  sensor_pinned += o.sensor_pinned;
  return *this;
}

FrameFeatures Frontend::process(Timestamp t, const cv::Mat& image, const std::vector<ImuSample>& imu_since_last) {
  for (const auto& s : imu_since_last)
    if (imu_.empty() || s.t > imu_.back().t) imu_.push_back(s);
  const bool have_imu = !imu_.empty();
  last_ = FrontendStats{};
  FrameFeatures out = processFrame(t, image, have_imu);
  out.t = t;
  out.frozen = last_.frozen;
  total_lost_ += last_.lost;
  ++frames_;
  if (last_.frozen) ++frozen_frames_;
  return out;
}

Mat3 Frontend::cameraRotation(Timestamp t0, Timestamp t1) const {
  if (imu_.empty()) return Mat3::Identity();
  return cameraRotationFromGyro(imu_, t0, t1, gyro_bias_, T_c_i_);
}

void Frontend::pruneImu(Timestamp t) {
  // Keep the last sample at or before t, so that the next interval [t, t'] is interpolated.
  auto it = std::upper_bound(imu_.begin(), imu_.end(), t, [](Timestamp tt, const ImuSample& s) { return tt < s.t; });
  if (it != imu_.begin()) --it;
  imu_.erase(imu_.begin(), it);
}

std::vector<std::string> frontendNames() {
  return {"radiometric", "radiometric-se2", "radiometric-meannorm", "radiometric-translation", "radiometric-noimu", "opencv-lk"};
}

std::unique_ptr<Frontend> makeFrontend(const std::string& name, const CameraModel& camera, const SE3& T_c_i,
                                       const FrontendConfig& config) {
  FrontendConfig c = config;
  if (name == "opencv-lk") return std::make_unique<OpenCvLkFrontend>(camera, T_c_i, c);
  if (name == "radiometric") {
    // the configuration's warp and photometric model (KltConfig defaults)
  } else if (name == "radiometric-se2") {
    c.klt.warp = WarpModel::SE2;
    c.klt.photometric = PhotometricModel::Affine;
  } else if (name == "radiometric-meannorm") {
    c.klt.warp = WarpModel::SE2;
    c.klt.photometric = PhotometricModel::MeanNormalized;
  } else if (name == "radiometric-translation") {
    c.klt.warp = WarpModel::Translation;
    c.klt.photometric = PhotometricModel::Affine;
  } else if (name == "radiometric-noimu") {
    c.use_imu_prior = false;
  } else {
    std::string known;
    for (const auto& n : frontendNames()) known += (known.empty() ? "" : ", ") + n;
    throw std::invalid_argument("unknown frontend '" + name + "' (known: " + known + ")");
  }
  return std::make_unique<RadiometricFrontend>(name, camera, T_c_i, c);
}

}  // namespace tptio
