#include "tptio/sim/imu.h"

#include <cmath>

#include "tptio/sim/rng.h"

namespace tptio::sim {

ImuSample idealImu(const BodyTrajectory& trajectory, double t, double gravity) {
  const MotionState s = trajectory.at(t);
  ImuSample m;
  m.gyro = s.omega_b;
  m.accel = s.T_w_b.q.conjugate() * (s.a_w - Vec3(0.0, 0.0, -gravity));
  return m;
}

ImuStream simulateImu(const BodyTrajectory& trajectory, Timestamp epoch_ns, double t_begin_s,
                      double t_end_s, const ImuConfig& cfg, std::uint64_t seed) {
  ImuStream out;
  const double period = 1.0 / cfg.rate_hz;
  const long k0 = static_cast<long>(std::ceil(t_begin_s * cfg.rate_hz - 1e-9));
  const long k1 = static_cast<long>(std::floor(t_end_s * cfg.rate_hz + 1e-9));
  Vec3 bg = Vec3::Zero(), ba = Vec3::Zero();
  if (cfg.noise)
    for (int a = 0; a < 3; ++a) {
      bg[a] = cfg.gyro_bias_sigma * normal(hash64(seed, kStreamImuBias, 0, a));
      ba[a] = cfg.accel_bias_sigma * normal(hash64(seed, kStreamImuBias, 1, a));
    }
  const double wg = cfg.gyro_noise_density / std::sqrt(period);
  const double wa = cfg.accel_noise_density / std::sqrt(period);
  const double rg = cfg.gyro_random_walk * std::sqrt(period);
  const double ra = cfg.accel_random_walk * std::sqrt(period);
  out.samples.reserve(k1 - k0 + 1);
  out.truth.reserve(k1 - k0 + 1);
  for (long k = k0; k <= k1; ++k) {
    const Timestamp t_ns = epoch_ns + static_cast<Timestamp>(std::llround(static_cast<double>(k) * 1e9 / cfg.rate_hz));
    const double t = static_cast<double>(t_ns - epoch_ns) * 1e-9;
    const MotionState s = trajectory.at(t);
    ImuSample m;
    m.t = t_ns;
    m.gyro = s.omega_b;
    m.accel = s.T_w_b.q.conjugate() * (s.a_w - Vec3(0.0, 0.0, -cfg.gravity));
    NavState gt;
    gt.t = t_ns;
    gt.T_w_b = s.T_w_b;
    gt.v_w = s.v_w;
    gt.bias_gyro = bg;
    gt.bias_accel = ba;
    if (cfg.noise) {
      const std::uint64_t kk = static_cast<std::uint64_t>(k);
      for (int a = 0; a < 3; ++a) {
        m.gyro[a] += bg[a] + wg * normal(hash64(seed, kStreamImuGyro, kk, a));
        m.accel[a] += ba[a] + wa * normal(hash64(seed, kStreamImuAccel, kk, a));
      }
      // Bias random walk to the next sample.
      for (int a = 0; a < 3; ++a) {
        bg[a] += rg * normal(hash64(seed, kStreamImuGyro, kk, 3 + a));
        ba[a] += ra * normal(hash64(seed, kStreamImuAccel, kk, 3 + a));
      }
    }
    out.samples.push_back(m);
    out.truth.push_back(gt);
  }
  return out;
}

}  // namespace tptio::sim
