#pragma once
// The peers' frontend, for side-by-side comparison (VINS-Mono's feature_tracker, which OpenVINS
// follows closely): every 16-bit frame is stretched to an explicit 8-bit view (per-frame
// min-max or 1-99 percentile, logged once), features are cv::goodFeaturesToTrack corners,
// tracked by cv::calcOpticalFlowPyrLK (21x21 window, 3 levels), outliers removed by a
// fundamental-matrix RANSAC on undistorted points mapped to a virtual 460 px camera, and
// new corners are masked around the longest tracks. No IMU prior, no frozen-frame handling
// (a NUC freeze produces zero-motion tracks, as in those systems).
#include <opencv2/core.hpp>
#include <string>
#include <vector>

#include "tptio/frontend/frontend.h"

namespace tptio {

/// The 8-bit view used by the baseline (explicit and documented, never used by tptio's tracker).
void stretchTo8Bit(const cv::Mat& image16, cv::Mat& out8, EightBitStretch mode);

class OpenCvLkFrontend : public Frontend {
 public:
  OpenCvLkFrontend(const CameraModel& camera, const SE3& T_c_i, const FrontendConfig& config);
  std::string name() const override { return "opencv-lk"; }

 protected:
  FrameFeatures processFrame(Timestamp t, const cv::Mat& image, bool have_imu) override;

 private:
  FeatureManager manager_;
  cv::Mat prev8_, cur8_;
  std::vector<cv::Mat> prev_pyr_, cur_pyr_;
  bool have_prev_ = false;
};

}  // namespace tptio
