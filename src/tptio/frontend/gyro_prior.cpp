#include "tptio/frontend/gyro_prior.h"

#include <algorithm>
#include <cmath>

namespace tptio {

namespace {
Vec3 gyroAt(const std::vector<ImuSample>& s, Timestamp t) {
  if (t <= s.front().t) return s.front().gyro;
  if (t >= s.back().t) return s.back().gyro;
  auto it = std::lower_bound(s.begin(), s.end(), t,
                             [](const ImuSample& a, Timestamp tt) { return a.t < tt; });
  const ImuSample& b = *it;
  const ImuSample& a = *(it - 1);
  if (b.t == a.t) return b.gyro;
  const double f = static_cast<double>(t - a.t) / static_cast<double>(b.t - a.t);
  return a.gyro + f * (b.gyro - a.gyro);
}
}  // namespace

Mat3 integrateGyro(const std::vector<ImuSample>& samples, Timestamp t0, Timestamp t1,
                   const Vec3& gyro_bias) {
  if (samples.empty() || t1 == t0) return Mat3::Identity();
  if (t1 < t0) return integrateGyro(samples, t1, t0, gyro_bias).transpose();
  std::vector<Timestamp> knots{t0};
  for (const auto& s : samples)
    if (s.t > t0 && s.t < t1) knots.push_back(s.t);
  knots.push_back(t1);
  Quat q = Quat::Identity();
  Vec3 w_prev = gyroAt(samples, knots[0]);
  for (std::size_t k = 1; k < knots.size(); ++k) {
    const Vec3 w = gyroAt(samples, knots[k]);
    const double dt = toSeconds(knots[k] - knots[k - 1]);
    q = q * so3::expQuat((0.5 * (w_prev + w) - gyro_bias) * dt);
    q.normalize();
    w_prev = w;
  }
  return q.toRotationMatrix();
}

Mat3 cameraRotationFromGyro(const std::vector<ImuSample>& samples, Timestamp t0, Timestamp t1,
                            const Vec3& gyro_bias, const SE3& T_c_i) {
  const Mat3 R_i0_i1 = integrateGyro(samples, t0, t1, gyro_bias);
  const Mat3 R_c_i = T_c_i.R();
  return R_c_i * R_i0_i1.transpose() * R_c_i.transpose();
}

std::optional<Vec2> predictWithRotation(const CameraModel& camera, const Mat3& R_c1_c0, const Vec2& uv0,
                                        double* angle, Mat2* jacobian) {
  const auto f0 = camera.unproject(uv0);
  if (!f0) return std::nullopt;
  Vec2 uv1;
  if (!camera.project(R_c1_c0 * *f0, &uv1)) return std::nullopt;
  auto map = [&](const Vec2& uv, Vec2* out) {
    const auto f = camera.unproject(uv);
    return f && camera.project(R_c1_c0 * *f, out);
  };
  bool have_jacobian = false;
  if (jacobian) {
    constexpr double kStep = 2.0;
    Vec2 xp, xm, yp, ym;
    have_jacobian = map(uv0 + Vec2(kStep, 0), &xp) && map(uv0 - Vec2(kStep, 0), &xm) &&
                    map(uv0 + Vec2(0, kStep), &yp) && map(uv0 - Vec2(0, kStep), &ym);
    if (have_jacobian) {
      jacobian->col(0) = (xp - xm) / (2 * kStep);
      jacobian->col(1) = (yp - ym) / (2 * kStep);
    } else {
      jacobian->setIdentity();
    }
  }
  if (angle) {
    // Direction of the image x axis at the feature, mapped through the rotation.
    constexpr double kStep = 4.0;
    Vec2 uv1b;
    if (have_jacobian)
      *angle = std::atan2((*jacobian)(1, 0), (*jacobian)(0, 0));
    else if (map(uv0 + Vec2(kStep, 0.0), &uv1b))
      *angle = std::atan2(uv1b.y() - uv1.y(), uv1b.x() - uv1.x());
    else
      *angle = 0.0;
  }
  return uv1;
}

}  // namespace tptio
