#pragma once
// Synthetic ground truth for the backend tests: an analytic smooth trajectory with exact IMU
// readings from its derivatives (no simulator needed).
#include <algorithm>
#include <cmath>
#include <random>
#include <vector>

#include "tptio/backend/imu_noise.h"
#include "tptio/backend/initialization.h"
#include "tptio/camera/camera.h"
#include "tptio/core/types.h"

namespace tptio::testing {

/// R = Rz(yaw) Ry(pitch) Rx(roll) of ZYX Euler angles e = (roll, pitch, yaw).
/// The yaw + translation that map the estimated pose T_w_b onto the true one (the 4 DoF a VIO
/// cannot observe), for aligning a run on its first valid frame.
inline SE3 alignYawTranslation(const SE3& T_gt, const SE3& T_est) {
  const double dyaw = backend::yawOf(T_gt.R()) - backend::yawOf(T_est.R());
  const Quat Rz(Eigen::AngleAxisd(dyaw, Vec3::UnitZ()));
  return SE3(Rz, T_gt.t - Rz * T_est.t);
}

inline Quat quatFromEulerZYX(const Vec3& e) {
  return Quat(Eigen::AngleAxisd(e.z(), Vec3::UnitZ()) * Eigen::AngleAxisd(e.y(), Vec3::UnitY()) *
              Eigen::AngleAxisd(e.x(), Vec3::UnitX()));
}
/// Body angular rate of R = Rz(yaw) Ry(pitch) Rx(roll) for Euler angles e and their rates d.
inline Vec3 bodyRateZYX(const Vec3& e, const Vec3& d) {
  const double r = e.x(), p = e.y();
  return Vec3(d.x() - d.z() * std::sin(p), d.y() * std::cos(r) + d.z() * std::sin(r) * std::cos(p),
              -d.y() * std::sin(r) + d.z() * std::cos(r) * std::cos(p));
}
/// Exact IMU reading at t of a body with orientation q_w_b, body rate omega and world
/// acceleration a_w (world z up, gravity magnitude g).
inline ImuSample imuSample(double t, const Quat& q_w_b, const Vec3& omega, const Vec3& a_w, double g) {
  ImuSample s;
  s.t = fromSeconds(t);
  s.gyro = omega;
  s.accel = q_w_b.conjugate() * (a_w + Vec3(0, 0, g));
  return s;
}

/// p(t) and ZYX Euler angles as sums of sinusoids; world z up, gravity (0, 0, -g).
struct AnalyticTrajectory {
  double g = 9.81;
  double speed = 1.0;   ///< scales all motion (0: static)
  double rot = 1.0;     ///< scales rotation
  Vec3 p0 = Vec3(0, 0, 1);

  /// Static until `static_until` (s), then a smooth ramp of `ramp` s into the motion; the
  /// default (no static part) moves from the start.
  double static_until = -1e300;
  double ramp = 1.0;

  // Motion as functions of warped time tau(t); p, Euler angles analytic in tau.
  /// Head-bob amplitude (m) of a walking gait at `bob_hz` (0: smooth motion only).
  double bob = 0.0;
  double bob_hz = 1.8;
  /// Constant velocity added to the motion (m/s): walking down a hall at a steady pace.
  Vec3 cruise = Vec3::Zero();
  Vec3 P(double u) const {
    const double w = 2 * M_PI * bob_hz;
    return p0 + cruise * u + speed * Vec3(2.0 * std::sin(0.5 * u), 1.5 * (1.0 - std::cos(0.4 * u)), 0.3 * std::sin(0.9 * u)) +
           bob * Vec3(0.3 * std::sin(0.5 * w * u), 0.5 * std::sin(0.5 * w * u + 1.0), std::sin(w * u));
  }
  Vec3 dP(double u) const {
    const double w = 2 * M_PI * bob_hz;
    return cruise + speed * Vec3(1.0 * std::cos(0.5 * u), 0.6 * std::sin(0.4 * u), 0.27 * std::cos(0.9 * u)) +
           bob * Vec3(0.15 * w * std::cos(0.5 * w * u), 0.25 * w * std::cos(0.5 * w * u + 1.0), w * std::cos(w * u));
  }
  Vec3 ddP(double u) const {
    const double w = 2 * M_PI * bob_hz;
    return speed * Vec3(-0.5 * std::sin(0.5 * u), 0.24 * std::cos(0.4 * u), -0.243 * std::sin(0.9 * u)) -
           bob * Vec3(0.075 * w * w * std::sin(0.5 * w * u), 0.125 * w * w * std::sin(0.5 * w * u + 1.0), w * w * std::sin(w * u));
  }
  /// Per-axis factor on top of `rot` (roll, pitch, yaw of the ZYX Euler angles).
  Vec3 rot_axes = Vec3::Ones();
  Vec3 E(double u) const { return rot * rot_axes.cwiseProduct(Vec3(0.15 * std::sin(1.1 * u), 0.1 * std::sin(0.7 * u + 0.3), 0.6 * std::sin(0.3 * u))); }
  Vec3 dE(double u) const { return rot * rot_axes.cwiseProduct(Vec3(0.165 * std::cos(1.1 * u), 0.07 * std::cos(0.7 * u + 0.3), 0.18 * std::cos(0.3 * u))); }
  /// tau, dtau/dt, d2tau/dt2.
  void warp(double t, double* tau, double* d1, double* d2) const {
    if (static_until < -1e299) {
      *tau = t; *d1 = 1; *d2 = 0;
    } else if (t < static_until) {
      *tau = 0; *d1 = 0; *d2 = 0;
    } else if (t < static_until + ramp) {
      const double u = (t - static_until) / ramp;
      *tau = ramp * (u * u * u - 0.5 * u * u * u * u);
      *d1 = 3 * u * u - 2 * u * u * u;
      *d2 = (6 * u - 6 * u * u) / ramp;
    } else {
      *tau = 0.5 * ramp + (t - static_until - ramp); *d1 = 1; *d2 = 0;
    }
  }
  Vec3 pos(double t) const { double a, b, c; warp(t, &a, &b, &c); return P(a); }
  Vec3 vel(double t) const { double a, b, c; warp(t, &a, &b, &c); return dP(a) * b; }
  Vec3 acc(double t) const { double a, b, c; warp(t, &a, &b, &c); return ddP(a) * b * b + dP(a) * c; }
  Vec3 euler(double t) const { double a, b, c; warp(t, &a, &b, &c); return E(a); }
  Vec3 eulerRate(double t) const { double a, b, c; warp(t, &a, &b, &c); return dE(a) * b; }

  Quat q(double t) const { return quatFromEulerZYX(euler(t)); }
  Vec3 omega(double t) const { return bodyRateZYX(euler(t), eulerRate(t)); }
  ImuSample imu(double t) const { return imuSample(t, q(t), omega(t), acc(t), g); }
  NavState state(double t) const {
    NavState n;
    n.t = fromSeconds(t);
    n.T_w_b = SE3(q(t), pos(t));
    n.v_w = vel(t);
    return n;
  }
};

/// IMU samples at `rate` Hz over [t0, t1], with Kalibr-unit noise (discretized with dt) and
/// bias random walks when `rng` is given. `bias_a`/`bias_g` hold the initial bias and receive
/// the per-sample biases.
inline std::vector<ImuSample> makeImu(const AnalyticTrajectory& traj, double t0, double t1,
                                      double rate, const backend::ImuNoise* noise = nullptr,
                                      std::mt19937* rng = nullptr, Vec3 ba = Vec3::Zero(),
                                      Vec3 bg = Vec3::Zero(), std::vector<Vec3>* bas = nullptr,
                                      std::vector<Vec3>* bgs = nullptr) {
  std::vector<ImuSample> out;
  const int n = static_cast<int>(std::llround((t1 - t0) * rate));
  const double dt = 1.0 / rate;
  std::normal_distribution<double> N(0.0, 1.0);
  auto randn = [&] { return Vec3(N(*rng), N(*rng), N(*rng)); };
  for (int k = 0; k <= n; ++k) {
    ImuSample s = traj.imu(t0 + k * dt);
    if (noise && rng) {
      if (k > 0) {
        ba += noise->accel_random_walk * std::sqrt(dt) * randn();
        bg += noise->gyro_random_walk * std::sqrt(dt) * randn();
      }
      s.accel += ba + noise->accel_noise_density / std::sqrt(dt) * randn();
      s.gyro += bg + noise->gyro_noise_density / std::sqrt(dt) * randn();
    } else {
      s.accel += ba;
      s.gyro += bg;
    }
    if (bas) bas->push_back(ba);
    if (bgs) bgs->push_back(bg);
    out.push_back(s);
  }
  return out;
}

/// Random landmarks on the walls of a box room and an emulated tracker: tracks persist while
/// visible, new ones fill up to `max_features` per frame; normalized observations with noise.
struct SyntheticCamera {
  double focal = 230.0;
  int width = 320, height = 256;
  SE3 T_c_i;  ///< IMU -> camera
  SyntheticCamera() {
    // Camera looks along body +x; camera x = body -y, camera y = body -z.
    Mat3 R_i_c;
    R_i_c << 0, 0, 1, -1, 0, 0, 0, -1, 0;
    T_c_i = SE3(R_i_c, Vec3(0.05, 0.02, -0.01)).inverse();
  }
  /// Pinhole model, principal point at the image centre, no distortion.
  CameraModel model() const {
    return CameraModel(width, height, focal, focal, width / 2.0, height / 2.0, Distortion::None, {});
  }
};

class SyntheticScene {
 public:
  SyntheticScene(int num_points, std::uint32_t seed) : rng_(seed) {
    std::uniform_real_distribution<double> U(0.0, 1.0);
    const Vec3 lo(-9, -8, -2), hi(11, 11, 5);
    for (int i = 0; i < num_points; ++i) {
      Vec3 p(lo.x() + U(rng_) * (hi.x() - lo.x()), lo.y() + U(rng_) * (hi.y() - lo.y()), lo.z() + U(rng_) * (hi.z() - lo.z()));
      const int wall = static_cast<int>(U(rng_) * 6) % 6;  // snap to one of the six walls
      const int axis = wall / 2;
      p[axis] = (wall % 2) ? hi[axis] : lo[axis];
      points_.push_back(p);
    }
  }
  /// Features of the frame at time t for IMU pose T_w_b.
  FrameFeatures frame(Timestamp t, const SE3& T_w_b, const SyntheticCamera& cam, double pixel_noise,
                      int max_features = 120) {
    FrameFeatures f;
    f.t = t;
    const SE3 T_c_w = cam.T_c_i * T_w_b.inverse();
    std::normal_distribution<double> N(0.0, pixel_noise / cam.focal);
    auto visible = [&](int id, Vec2* xy) {
      const Vec3 p = T_c_w * points_[id];
      if (p.z() < 0.3) return false;
      *xy = p.head<2>() / p.z();
      return std::abs(xy->x()) < 0.5 * cam.width / cam.focal && std::abs(xy->y()) < 0.5 * cam.height / cam.focal;
    };
    std::vector<int> next;
    for (int id : tracked_) {
      Vec2 xy;
      if (!visible(id, &xy)) continue;
      next.push_back(id);
    }
    for (int id = 0; id < static_cast<int>(points_.size()) && static_cast<int>(next.size()) < max_features; ++id) {
      const int pid = (id * 7919 + t / 1000000) % static_cast<int>(points_.size());
      Vec2 xy;
      if (std::find(next.begin(), next.end(), pid) != next.end() || !visible(pid, &xy)) continue;
      next.push_back(pid);
    }
    tracked_ = next;
    for (int id : tracked_) {
      Vec2 xy;
      visible(id, &xy);
      FeatureObservation o;
      o.id = id;
      o.xy = xy + Vec2(N(rng_), N(rng_));
      o.uv = Vec2(cam.focal * o.xy.x() + 0.5 * cam.width, cam.focal * o.xy.y() + 0.5 * cam.height);
      f.features.push_back(o);
    }
    return f;
  }
  const std::vector<Vec3>& points() const { return points_; }

 private:
  std::mt19937 rng_;
  std::vector<Vec3> points_;
  std::vector<int> tracked_;
};

}  // namespace tptio::testing
