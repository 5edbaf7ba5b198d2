#pragma once
// Synthetic ground truth for the backend tests: an analytic smooth trajectory with exact IMU
// readings from its derivatives (no simulator needed).
#include <cmath>
#include <random>
#include <vector>

#include "tptio/backend/imu_noise.h"
#include "tptio/core/types.h"

namespace tptio::testing {

/// p(t) and ZYX Euler angles as sums of sinusoids; world z up, gravity (0, 0, -g).
struct AnalyticTrajectory {
  double g = 9.81;
  double speed = 1.0;   ///< scales all motion (0: static)
  double rot = 1.0;     ///< scales rotation
  Vec3 p0 = Vec3(0, 0, 1);

  Vec3 pos(double t) const { return p0 + speed * Vec3(2.0 * std::sin(0.5 * t), 1.5 * (1.0 - std::cos(0.4 * t)), 0.3 * std::sin(0.9 * t)); }
  Vec3 vel(double t) const { return speed * Vec3(1.0 * std::cos(0.5 * t), 0.6 * std::sin(0.4 * t), 0.27 * std::cos(0.9 * t)); }
  Vec3 acc(double t) const { return speed * Vec3(-0.5 * std::sin(0.5 * t), 0.24 * std::cos(0.4 * t), -0.243 * std::sin(0.9 * t)); }
  // Euler angles (roll, pitch, yaw) and their rates.
  Vec3 euler(double t) const { return rot * Vec3(0.15 * std::sin(1.1 * t), 0.1 * std::sin(0.7 * t + 0.3), 0.6 * std::sin(0.3 * t)); }
  Vec3 eulerRate(double t) const { return rot * Vec3(0.165 * std::cos(1.1 * t), 0.07 * std::cos(0.7 * t + 0.3), 0.18 * std::cos(0.3 * t)); }

  Quat q(double t) const {
    const Vec3 e = euler(t);
    return Quat(Eigen::AngleAxisd(e.z(), Vec3::UnitZ()) * Eigen::AngleAxisd(e.y(), Vec3::UnitY()) *
                Eigen::AngleAxisd(e.x(), Vec3::UnitX()));
  }
  /// Body angular rate for R = Rz(yaw) Ry(pitch) Rx(roll).
  Vec3 omega(double t) const {
    const Vec3 e = euler(t), d = eulerRate(t);
    const double r = e.x(), p = e.y();
    return Vec3(d.x() - d.z() * std::sin(p), d.y() * std::cos(r) + d.z() * std::sin(r) * std::cos(p),
                -d.y() * std::sin(r) + d.z() * std::cos(r) * std::cos(p));
  }
  ImuSample imu(double t) const {
    ImuSample s;
    s.t = fromSeconds(t);
    s.gyro = omega(t);
    s.accel = q(t).conjugate() * (acc(t) + Vec3(0, 0, g));
    return s;
  }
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

}  // namespace tptio::testing
