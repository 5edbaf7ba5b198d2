#pragma once
// A camera (= IMU frame) rotating in front of a wide synthetic texture at infinity: the views are
// exact homographies of the texture, the gyro samples exact for a constant rate between frames.
#include <opencv2/imgproc.hpp>
#include <vector>

#include "synthetic_images.h"
#include "tptio/camera/camera.h"
#include "tptio/core/lie.h"
#include "tptio/core/time.h"
#include "tptio/core/types.h"

namespace tptio::test {

class RotatingRig {
 public:
  RotatingRig(unsigned seed, int width = 640, int height = 512, double focal = 400.0, double contrast = 400.0,
              double fine_sigma = 2.0)
      : camera_(width, height, focal, focal, width / 2.0 - 0.5, height / 2.0 - 0.5, Distortion::None, {}) {
    world_ = makeTexture(3 * width, 3 * height, seed, contrast, fine_sigma);
  }
  const CameraModel& camera() const { return camera_; }
  /// The noise-free float view with orientation R_ref_c (camera -> reference).
  cv::Mat view(const Mat3& R_ref_c) const {
    const int w = camera_.width(), h = camera_.height();
    Eigen::Matrix3d K = camera_.K();
    Eigen::Matrix3d Kbig = K;
    Kbig(0, 2) = 1.5 * w - 0.5;
    Kbig(1, 2) = 1.5 * h - 0.5;
    const Eigen::Matrix3d M = Kbig * R_ref_c * K.inverse();  // view pixel -> world texture pixel
    cv::Matx33d m;
    for (int r = 0; r < 3; ++r)
      for (int c = 0; c < 3; ++c) m(r, c) = M(r, c);
    cv::Mat v;
    cv::warpPerspective(world_, v, cv::Mat(m), cv::Size(w, h), cv::INTER_CUBIC | cv::WARP_INVERSE_MAP,
                        cv::BORDER_REFLECT_101);
    return v;
  }
  /// The view with gain/offset applied, noise of 8 counts added when noise_seed != 0, 16-bit.
  cv::Mat render(const Mat3& R_ref_c, double gain = 1.0, double offset = 0.0, unsigned noise_seed = 0) const {
    return to16(view(R_ref_c) * gain + offset, noise_seed ? 8.0 : 0.0, noise_seed);
  }
  /// Gyro samples (IMU = camera) for a constant rate turning R_ref_c0 into R_ref_c1 over [t0, t1].
  static std::vector<ImuSample> gyro(const Mat3& R_ref_c0, const Mat3& R_ref_c1, Timestamp t0, Timestamp t1) {
    const Vec3 w = so3::log(R_ref_c0.transpose() * R_ref_c1) / toSeconds(t1 - t0);
    std::vector<ImuSample> s;
    for (Timestamp t = t0 + 5'000'000; t <= t1 + 5'000'000; t += 5'000'000) {
      ImuSample x;
      x.t = t;
      x.gyro = w;
      s.push_back(x);
    }
    return s;
  }

 private:
  CameraModel camera_;
  cv::Mat world_;
};

}  // namespace tptio::test
