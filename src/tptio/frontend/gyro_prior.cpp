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
                                        double* angle) {
  const auto f0 = camera.unproject(uv0);
  if (!f0) return std::nullopt;
  Vec2 uv1;
  if (!camera.project(R_c1_c0 * *f0, &uv1)) return std::nullopt;
  if (angle) {
    // Direction of the image x axis at the feature, mapped through the rotation.
    constexpr double kStep = 4.0;
    const auto g0 = camera.unproject(uv0 + Vec2(kStep, 0.0));
    Vec2 uv1b;
    if (g0 && camera.project(R_c1_c0 * *g0, &uv1b)) {
      const Vec2 d = uv1b - uv1;
      *angle = std::atan2(d.y(), d.x());
    } else {
      *angle = 0.0;
    }
  }
  return uv1;
}

}  // namespace tptio
