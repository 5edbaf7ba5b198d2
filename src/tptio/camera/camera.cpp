#include "tptio/camera/camera.h"

#include <cmath>

#include "tptio/core/error.h"

namespace tptio {

Distortion parseDistortion(const std::string& name) {
  if (name == "radtan" || name == "radial-tangential" || name == "plumb_bob") return Distortion::RadTan;
  if (name == "equidistant" || name == "equi" || name == "fisheye") return Distortion::Equidistant;
  if (name == "none" || name.empty()) return Distortion::None;
  throw InputError("unknown distortion model '" + name +
                   "' (expected radtan, radial-tangential, equidistant or none)");
}

std::string distortionName(Distortion d) {
  switch (d) {
    case Distortion::RadTan: return "radtan";
    case Distortion::Equidistant: return "equidistant";
    default: return "none";
  }
}

CameraModel::CameraModel(int width, int height, double fx, double fy, double cx, double cy,
                         Distortion distortion, const std::vector<double>& coeffs)
    : width_(width), height_(height), fx_(fx), fy_(fy), cx_(cx), cy_(cy), distortion_(distortion) {
  if (width <= 0 || height <= 0)
    throw InputError("camera resolution must be positive, got " + std::to_string(width) + "x" +
                     std::to_string(height));
  if (!(fx > 0) || !(fy > 0) || !std::isfinite(cx) || !std::isfinite(cy))
    throw InputError("camera intrinsics must be finite with fx, fy > 0");
  const size_t expected = distortion == Distortion::None ? 0 : 4;
  if (coeffs.size() != expected && !(distortion == Distortion::None && coeffs.size() == 4))
    throw InputError(distortionName(distortion) + " distortion needs " + std::to_string(expected) +
                     " coefficients, got " + std::to_string(coeffs.size()));
  for (size_t i = 0; i < coeffs.size() && i < 4; ++i) {
    if (!std::isfinite(coeffs[i])) throw InputError("distortion coefficient is not finite");
    k_[i] = distortion == Distortion::None ? 0.0 : coeffs[i];
  }
}

Mat3 CameraModel::K() const {
  Mat3 K;
  K << fx_, 0, cx_, 0, fy_, cy_, 0, 0, 1;
  return K;
}

Vec2 CameraModel::distort(const Vec2& xy, Eigen::Matrix2d* J) const {
  const double x = xy.x(), y = xy.y();
  switch (distortion_) {
    case Distortion::None:
      if (J) J->setIdentity();
      return xy;
    case Distortion::RadTan: {
      const double k1 = k_[0], k2 = k_[1], p1 = k_[2], p2 = k_[3];
      const double r2 = x * x + y * y;
      const double radial = 1.0 + k1 * r2 + k2 * r2 * r2;
      const double xd = x * radial + 2.0 * p1 * x * y + p2 * (r2 + 2.0 * x * x);
      const double yd = y * radial + p1 * (r2 + 2.0 * y * y) + 2.0 * p2 * x * y;
      if (J) {
        const double dradial_dr2 = k1 + 2.0 * k2 * r2;
        (*J)(0, 0) = radial + 2.0 * x * x * dradial_dr2 + 2.0 * p1 * y + 6.0 * p2 * x;
        (*J)(0, 1) = 2.0 * x * y * dradial_dr2 + 2.0 * p1 * x + 2.0 * p2 * y;
        (*J)(1, 0) = 2.0 * x * y * dradial_dr2 + 2.0 * p1 * x + 2.0 * p2 * y;
        (*J)(1, 1) = radial + 2.0 * y * y * dradial_dr2 + 6.0 * p1 * y + 2.0 * p2 * x;
      }
      return Vec2(xd, yd);
    }
    case Distortion::Equidistant: {
      const double r2 = x * x + y * y;
      const double r = std::sqrt(r2);
      if (r < 1e-9) {
        if (J) J->setIdentity();
        return xy;
      }
      const double th = std::atan(r);
      const double th2 = th * th;
      const double poly = 1.0 + th2 * (k_[0] + th2 * (k_[1] + th2 * (k_[2] + th2 * k_[3])));
      const double thd = th * poly;
      const double s = thd / r;
      if (J) {
        // d(thd)/d(th) = 1 + 3k1 th^2 + 5k2 th^4 + 7k3 th^6 + 9k4 th^8; d(th)/dr = 1/(1+r^2).
        const double dthd_dth =
            1.0 + th2 * (3.0 * k_[0] + th2 * (5.0 * k_[1] + th2 * (7.0 * k_[2] + th2 * 9.0 * k_[3])));
        const double dthd_dr = dthd_dth / (1.0 + r2);
        const double ds_dr = (dthd_dr * r - thd) / r2;
        // d(s x)/dx = s + x ds/dr * x/r
        (*J)(0, 0) = s + x * ds_dr * x / r;
        (*J)(0, 1) = x * ds_dr * y / r;
        (*J)(1, 0) = y * ds_dr * x / r;
        (*J)(1, 1) = s + y * ds_dr * y / r;
      }
      return Vec2(s * x, s * y);
    }
  }
  return xy;
}

Vec2 CameraModel::normalizedToPixel(const Vec2& xy, Eigen::Matrix2d* J) const {
  Eigen::Matrix2d Jd;
  const Vec2 d = distort(xy, J ? &Jd : nullptr);
  if (J) {
    J->row(0) = fx_ * Jd.row(0);
    J->row(1) = fy_ * Jd.row(1);
  }
  return Vec2(fx_ * d.x() + cx_, fy_ * d.y() + cy_);
}

bool CameraModel::project(const Vec3& p_c, Vec2* uv, Mat23* J) const {
  if (!(p_c.z() > 1e-6)) return false;
  const double iz = 1.0 / p_c.z();
  const Vec2 xy(p_c.x() * iz, p_c.y() * iz);
  Eigen::Matrix2d Jxy;
  *uv = normalizedToPixel(xy, J ? &Jxy : nullptr);
  if (J) {
    Mat23 Jp;
    Jp << iz, 0, -p_c.x() * iz * iz, 0, iz, -p_c.y() * iz * iz;
    *J = Jxy * Jp;
  }
  return true;
}

std::optional<Vec2> CameraModel::pixelToNormalized(const Vec2& uv) const {
  const Vec2 xd((uv.x() - cx_) / fx_, (uv.y() - cy_) / fy_);
  if (distortion_ == Distortion::None) return xd;
  if (distortion_ == Distortion::Equidistant) {
    // Invert theta_d(theta) by Newton, then x = tan(theta) * xd / |xd|.
    const double thd = xd.norm();
    if (thd < 1e-12) return xd;
    double th = thd;
    for (int i = 0; i < 30; ++i) {
      const double th2 = th * th;
      const double f = th * (1.0 + th2 * (k_[0] + th2 * (k_[1] + th2 * (k_[2] + th2 * k_[3])))) - thd;
      const double df =
          1.0 + th2 * (3.0 * k_[0] + th2 * (5.0 * k_[1] + th2 * (7.0 * k_[2] + th2 * 9.0 * k_[3])));
      if (std::abs(df) < 1e-12) return std::nullopt;
      const double step = f / df;
      th -= step;
      if (std::abs(step) < 1e-14) break;
    }
    if (!(th >= 0.0) || th >= M_PI / 2.0 - 1e-6) return std::nullopt;
    const double r = std::tan(th);
    const Vec2 xy = xd * (r / thd);
    if ((distort(xy) - xd).norm() > 1e-8) return std::nullopt;
    return xy;
  }
  // radtan: Gauss-Newton on distort(xy) = xd, starting from xd.
  Vec2 xy = xd;
  for (int i = 0; i < 50; ++i) {
    Eigen::Matrix2d J = Eigen::Matrix2d::Identity();
    const Vec2 e = distort(xy, &J) - xd;
    if (e.squaredNorm() < 1e-26) break;
    const double det = J.determinant();
    if (std::abs(det) < 1e-12) return std::nullopt;
    xy -= J.inverse() * e;
    if (!xy.allFinite()) return std::nullopt;
  }
  if ((distort(xy) - xd).norm() > 1e-9) return std::nullopt;
  return xy;
}

std::optional<Vec3> CameraModel::unproject(const Vec2& uv) const {
  const auto xy = pixelToNormalized(uv);
  if (!xy) return std::nullopt;
  return Vec3(xy->x(), xy->y(), 1.0).normalized();
}

CameraModel CameraModel::scaled(double s) const {
  CameraModel c = *this;
  // Pixel centers at integers: u' + 0.5 = s (u + 0.5).
  c.fx_ = fx_ * s;
  c.fy_ = fy_ * s;
  c.cx_ = (cx_ + 0.5) * s - 0.5;
  c.cy_ = (cy_ + 0.5) * s - 0.5;
  c.width_ = std::max(1, static_cast<int>(std::lround(width_ * s)));
  c.height_ = std::max(1, static_cast<int>(std::lround(height_ * s)));
  return c;
}

}  // namespace tptio
