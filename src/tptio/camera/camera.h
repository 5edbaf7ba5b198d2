#pragma once
// Pinhole camera with Kalibr's distortion models.
//
//  * radtan (Kalibr "radtan", EuRoC "radial-tangential"): k1 k2 p1 p2 on the normalized point
//    (x, y) = (X/Z, Y/Z): x_d = x (1 + k1 r^2 + k2 r^4) + 2 p1 x y + p2 (r^2 + 2 x^2), and the
//    mirrored expression for y_d.
//  * equidistant (Kalibr "equidistant", Kannala-Brandt): k1..k4 on theta = atan(r):
//    theta_d = theta (1 + k1 theta^2 + k2 theta^4 + k3 theta^6 + k4 theta^8),
//    x_d = (theta_d / r) x.
//  * none: plain pinhole.
// Pixel: u = fx x_d + cx, v = fy y_d + cy. Pixel centers are at integer coordinates (OpenCV).
#include <array>
#include <optional>
#include <string>
#include <vector>

#include "tptio/core/lie.h"

namespace tptio {

enum class Distortion { None, RadTan, Equidistant };

/// Parses Kalibr / EuRoC names: "radtan", "radial-tangential", "equidistant", "equi", "none".
/// Throws InputError for other names.
Distortion parseDistortion(const std::string& name);
/// Kalibr's name for the model ("radtan", "equidistant", "none").
std::string distortionName(Distortion d);

class CameraModel {
 public:
  using Mat23 = Eigen::Matrix<double, 2, 3>;

  CameraModel() = default;
  /// coeffs: 4 numbers for RadTan and Equidistant, none for None. Throws InputError otherwise.
  CameraModel(int width, int height, double fx, double fy, double cx, double cy,
              Distortion distortion, const std::vector<double>& coeffs);

  int width() const { return width_; }
  int height() const { return height_; }
  double fx() const { return fx_; }
  double fy() const { return fy_; }
  double cx() const { return cx_; }
  double cy() const { return cy_; }
  Distortion distortion() const { return distortion_; }
  const std::array<double, 4>& coeffs() const { return k_; }
  /// K of the pinhole part.
  Mat3 K() const;

  /// Point in the camera frame -> distorted pixel. Returns false when the point is behind the
  /// camera (Z <= 1e-6) -- *uv is then not set. J (optional) is d(uv)/d(p_c).
  bool project(const Vec3& p_c, Vec2* uv, Mat23* J = nullptr) const;
  /// Undistorted normalized point (x, y) -> distorted pixel, with J = d(uv)/d(xy).
  Vec2 normalizedToPixel(const Vec2& xy, Eigen::Matrix2d* J = nullptr) const;
  /// Distorted pixel -> undistorted normalized point (iterative inverse, ~1e-10 px).
  /// Returns nullopt when the inversion does not converge (far outside the valid field of view).
  std::optional<Vec2> pixelToNormalized(const Vec2& uv) const;
  /// Distorted pixel -> unit bearing vector in the camera frame.
  std::optional<Vec3> unproject(const Vec2& uv) const;

  /// Distortion of a normalized point and its 2x2 Jacobian d(xy_d)/d(xy).
  Vec2 distort(const Vec2& xy, Eigen::Matrix2d* J = nullptr) const;

  bool inImage(const Vec2& uv, double border = 0.0) const {
    return uv.x() >= border && uv.y() >= border && uv.x() <= width_ - 1 - border &&
           uv.y() <= height_ - 1 - border;
  }
  /// The same camera for an image scaled by `s` (pyramid level: s = 0.5^level).
  CameraModel scaled(double s) const;

 private:
  int width_ = 0, height_ = 0;
  double fx_ = 1, fy_ = 1, cx_ = 0, cy_ = 0;
  Distortion distortion_ = Distortion::None;
  std::array<double, 4> k_{0, 0, 0, 0};
};

}  // namespace tptio
