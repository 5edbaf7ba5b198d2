#include "tptio/sim/trajectory.h"

#include <algorithm>
#include <cmath>

#include "tptio/core/error.h"

namespace tptio::sim {

namespace {
constexpr double kPi = 3.14159265358979323846;
double wrapPi(double a) {
  a = std::fmod(a + kPi, 2.0 * kPi);
  if (a < 0) a += 2.0 * kPi;
  return a - kPi;
}
}  // namespace

// ---------------------------------------------------------------------------------------------
UniformBSpline::UniformBSpline(double t0, double dt, std::vector<double> control)
    : t0_(t0), dt_(dt), control_(std::move(control)) {
  if (control_.size() < 4) control_.resize(4, control_.empty() ? 0.0 : control_.back());
}

UniformBSpline UniformBSpline::approximating(double t_first, double dt, const std::vector<double>& s) {
  std::vector<double> c;
  c.reserve(s.size() + 2);
  c.push_back(s.front());
  c.insert(c.end(), s.begin(), s.end());
  c.push_back(s.back());
  return UniformBSpline(t_first, dt, std::move(c));
}

UniformBSpline UniformBSpline::interpolating(double t_first, double dt, const std::vector<double>& s) {
  // Value at knot j (u = 0 of segment j) is (c_j + 4 c_{j+1} + c_{j+2}) / 6; ends extrapolated
  // linearly. The system is diagonally dominant: Jacobi iterations converge geometrically (1/2).
  const size_t m = s.size();
  std::vector<double> c(m + 2);
  for (size_t j = 0; j < m; ++j) c[j + 1] = s[j];
  auto ends = [&] {
    if (m >= 2) {
      c[0] = 2.0 * c[1] - c[2];
      c[m + 1] = 2.0 * c[m] - c[m - 1];
    } else {
      c[0] = c[1];
      c[m + 1] = c[m];
    }
  };
  ends();
  for (int it = 0; it < 60; ++it) {
    double worst = 0.0;
    std::vector<double> next = c;
    for (size_t j = 0; j < m; ++j) {
      const double v = (c[j] + 4.0 * c[j + 1] + c[j + 2]) / 6.0;
      next[j + 1] += (s[j] - v) * 1.5;  // 1.5 = 1 / (4/6): exact diagonal scaling
      worst = std::max(worst, std::abs(s[j] - v));
    }
    c.swap(next);
    ends();
    if (worst < 1e-13) break;
  }
  return UniformBSpline(t_first, dt, std::move(c));
}

void UniformBSpline::eval(double t, double* f, double* df, double* ddf) const {
  const int nseg = static_cast<int>(control_.size()) - 3;
  double x = (t - t0_) / dt_;
  bool outside = false;
  if (x < 0.0) {
    x = 0.0;
    outside = true;
  }
  if (x > nseg) {
    x = nseg;
    outside = true;
  }
  int i = static_cast<int>(std::floor(x));
  if (i >= nseg) i = nseg - 1;
  const double u = x - i;
  const double* c = control_.data() + i;
  const double u2 = u * u, u3 = u2 * u, w = 1.0 - u;
  if (f) *f = (w * w * w * c[0] + (3 * u3 - 6 * u2 + 4) * c[1] + (-3 * u3 + 3 * u2 + 3 * u + 1) * c[2] + u3 * c[3]) / 6.0;
  if (df) *df = outside ? 0.0 : (-0.5 * w * w * c[0] + (1.5 * u2 - 2 * u) * c[1] + (-1.5 * u2 + u + 0.5) * c[2] + 0.5 * u2 * c[3]) / dt_;
  if (ddf) *ddf = outside ? 0.0 : (w * c[0] + (3 * u - 2) * c[1] + (1 - 3 * u) * c[2] + u * c[3]) / (dt_ * dt_);
}

// ---------------------------------------------------------------------------------------------
Mat3 eulerToRotation(double yaw, double pitch, double roll) {
  return (Eigen::AngleAxisd(yaw, Vec3::UnitZ()) * Eigen::AngleAxisd(pitch, Vec3::UnitY()) *
          Eigen::AngleAxisd(roll, Vec3::UnitX()))
      .toRotationMatrix();
}

Vec3 rotationToEuler(const Mat3& R) {
  const double pitch = std::asin(std::clamp(-R(2, 0), -1.0, 1.0));
  const double yaw = std::atan2(R(1, 0), R(0, 0));
  const double roll = std::atan2(R(2, 1), R(2, 2));
  return Vec3(yaw, pitch, roll);
}

BodyTrajectory::BodyTrajectory(std::array<UniformBSpline, 6> channels, UniformBSpline envelope,
                               std::vector<Oscillation> oscillations)
    : ch_(std::move(channels)), env_(std::move(envelope)), osc_(std::move(oscillations)) {}

double BodyTrajectory::tBegin() const { return ch_[0].tBegin() - offset_; }
double BodyTrajectory::tEnd() const { return ch_[0].tEnd() - offset_; }

BodyTrajectory BodyTrajectory::shifted(double offset) const {
  BodyTrajectory b = *this;
  b.offset_ += offset;
  return b;
}

void BodyTrajectory::channel(int c, double t_in, double* f, double* df, double* ddf) const {
  const double t = t_in + offset_;
  ch_[c].eval(t, f, df, ddf);
  bool have_env = false;
  double e = 0, de = 0, dde = 0;
  for (const auto& o : osc_) {
    if (o.channel != c) continue;
    const double w = 2.0 * kPi * o.frequency_hz;
    const double s = std::sin(w * t + o.phase), co = std::cos(w * t + o.phase);
    const double g = o.amplitude * s, dg = o.amplitude * w * co, ddg = -o.amplitude * w * w * s;
    if (!o.gated) {
      *f += g;
      *df += dg;
      *ddf += ddg;
      continue;
    }
    if (!have_env) {
      env_.eval(t, &e, &de, &dde);
      have_env = true;
    }
    *f += e * g;
    *df += de * g + e * dg;
    *ddf += dde * g + 2.0 * de * dg + e * ddg;
  }
}

MotionState BodyTrajectory::at(double t) const {
  double f[6], d[6], dd[6];
  for (int c = 0; c < 6; ++c) channel(c, t, &f[c], &d[c], &dd[c]);
  MotionState s;
  s.t = t;
  const Mat3 Rz = Eigen::AngleAxisd(f[kYaw], Vec3::UnitZ()).toRotationMatrix();
  const Mat3 Ry = Eigen::AngleAxisd(f[kPitch], Vec3::UnitY()).toRotationMatrix();
  const Mat3 Rx = Eigen::AngleAxisd(f[kRoll], Vec3::UnitX()).toRotationMatrix();
  s.T_w_b = SE3(Mat3(Rz * Ry * Rx * mount_), Vec3(f[kX], f[kY], f[kZ]));
  s.v_w = Vec3(d[kX], d[kY], d[kZ]);
  s.a_w = Vec3(dd[kX], dd[kY], dd[kZ]);
  // R = Rz Ry Rx: R^T dR = Rx^T Ry^T hat(z) Ry Rx yaw' + Rx^T hat(y) Rx pitch' + hat(x) roll'.
  const Vec3 omega_e = Rx.transpose() * Ry.transpose() * Vec3::UnitZ() * d[kYaw] +
                       Rx.transpose() * Vec3::UnitY() * d[kPitch] + Vec3::UnitX() * d[kRoll];
  s.omega_b = mount_.transpose() * omega_e;
  return s;
}

// ---------------------------------------------------------------------------------------------
PathBuilder::PathBuilder(const Vec3& start, double yaw, double pitch, double knot_dt) : dt_(knot_dt) {
  keys_.push_back({0.0, start, yaw, pitch, 0.0, 0.0});
}

PathBuilder& PathBuilder::hold(double seconds) {
  // The walking envelope ramps down within the first half second, not over the previous segment.
  Key k = keys_.back();
  k.walking = 0.0;
  const double ramp = std::min(0.5, seconds);
  k.t += ramp;
  keys_.push_back(k);
  if (seconds > ramp) {
    k.t += seconds - ramp;
    keys_.push_back(k);
  }
  return *this;
}

PathBuilder& PathBuilder::walkTo(double x, double y, double speed, double turn_s) {
  const Key a = keys_.back();
  const Vec3 target(x, y, a.p.z());
  const Vec3 delta = target - a.p;
  const double dist = delta.norm();
  if (dist < 1e-9) return *this;
  const double heading = a.yaw + wrapPi(std::atan2(delta.y(), delta.x()) - a.yaw);
  const double total = dist / speed;
  const double tt = std::min(turn_s, 0.5 * total);
  Key k1 = a;
  k1.t = a.t + tt;
  k1.p = a.p + delta * (tt / total);
  k1.yaw = heading;
  k1.walking = 1.0;
  Key k2 = k1;
  k2.t = a.t + total;
  k2.p = target;
  keys_.push_back(k1);
  keys_.push_back(k2);
  return *this;
}

PathBuilder& PathBuilder::moveTo(double x, double y, double speed, double yaw, double turn_s) {
  const Key a = keys_.back();
  const Vec3 target(x, y, a.p.z());
  const Vec3 delta = target - a.p;
  const double dist = delta.norm();
  if (dist < 1e-9) return *this;
  const double total = dist / speed;
  const double tt = std::min(turn_s, 0.5 * total);
  Key k1 = a;
  k1.t = a.t + tt;
  k1.p = a.p + delta * (tt / total);
  k1.yaw = a.yaw + wrapPi(yaw - a.yaw);
  k1.walking = 1.0;
  Key k2 = k1;
  k2.t = a.t + total;
  k2.p = target;
  keys_.push_back(k1);
  keys_.push_back(k2);
  return *this;
}

PathBuilder& PathBuilder::turnBy(double dyaw, double seconds) {
  Key k = keys_.back();
  k.t += seconds;
  k.yaw += dyaw;
  k.walking = 0.3;  // a person turning on the spot still steps a little
  keys_.push_back(k);
  return *this;
}

PathBuilder& PathBuilder::tilt(double pitch, double roll, double seconds) {
  Key k = keys_.back();
  k.t += seconds;
  k.pitch = pitch;
  k.roll = roll;
  keys_.push_back(k);
  return *this;
}

PathBuilder& PathBuilder::flyTo(const Vec3& p, double speed, double yaw) {
  Key k = keys_.back();
  const double dist = (p - k.p).norm();
  k.t += std::max(dist / speed, 0.2);
  k.p = p;
  k.yaw = k.yaw + wrapPi(yaw - k.yaw);
  k.walking = 1.0;
  keys_.push_back(k);
  return *this;
}

PathBuilder::Key PathBuilder::sample(double t) const {
  if (t <= keys_.front().t) return keys_.front();
  if (t >= keys_.back().t) return keys_.back();
  auto it = std::upper_bound(keys_.begin(), keys_.end(), t, [](double v, const Key& k) { return v < k.t; });
  const Key& b = *it;
  const Key& a = *(it - 1);
  const double s = (b.t - a.t) > 1e-12 ? (t - a.t) / (b.t - a.t) : 1.0;
  Key k;
  k.t = t;
  k.p = a.p + s * (b.p - a.p);
  k.yaw = a.yaw + s * (b.yaw - a.yaw);
  k.pitch = a.pitch + s * (b.pitch - a.pitch);
  k.roll = a.roll + s * (b.roll - a.roll);
  k.walking = a.walking + s * (b.walking - a.walking);
  return k;
}

void PathBuilder::sampleChannels(std::array<std::vector<double>, 6>* ch, std::vector<double>* env,
                                 double* t_first) const {
  *t_first = keys_.front().t;
  // Three extra knots past the end so that the spline domain covers the whole program.
  const int m = static_cast<int>(std::ceil((keys_.back().t - keys_.front().t) / dt_)) + 4;
  for (int j = 0; j < m; ++j) {
    const Key k = sample(*t_first + j * dt_);
    (*ch)[0].push_back(k.p.x());
    (*ch)[1].push_back(k.p.y());
    (*ch)[2].push_back(k.p.z());
    (*ch)[3].push_back(k.yaw);
    (*ch)[4].push_back(k.pitch);
    (*ch)[5].push_back(k.roll);
    env->push_back(k.walking);
  }
}

BodyTrajectory PathBuilder::buildHandheld(double step_hz, double bob_m) const {
  std::array<std::vector<double>, 6> s;
  std::vector<double> env;
  double t0;
  sampleChannels(&s, &env, &t0);
  std::array<UniformBSpline, 6> ch;
  for (int c = 0; c < 6; ++c) ch[c] = UniformBSpline::approximating(t0, dt_, s[c]);
  std::vector<Oscillation> osc = {
      {BodyTrajectory::kZ, bob_m, step_hz, 0.0, true},           // head bob, one per step
      {BodyTrajectory::kPitch, 0.006, step_hz, 1.1, true},       // nod with the steps
      {BodyTrajectory::kRoll, 0.012, 0.5 * step_hz, 0.4, true},  // sway, one per stride
      {BodyTrajectory::kYaw, 0.010, 0.5 * step_hz, 2.0, true},
      {BodyTrajectory::kYaw, 0.002, 4.3, 0.3, true},  // hand tremor
      {BodyTrajectory::kPitch, 0.002, 5.7, 1.7, true},
      {BodyTrajectory::kRoll, 0.0015, 3.1, 0.9, true},
  };
  return BodyTrajectory(ch, UniformBSpline::approximating(t0, dt_, env), osc);
}

BodyTrajectory PathBuilder::buildDrone(double gravity) const {
  std::array<std::vector<double>, 6> s;
  std::vector<double> env;
  double t0;
  sampleChannels(&s, &env, &t0);
  std::array<UniformBSpline, 6> ch;
  for (int c = 0; c < 4; ++c) ch[c] = UniformBSpline::approximating(t0, dt_, s[c]);
  // Coordinated flight: body z along the thrust a_w - g_w, expressed in the yaw frame.
  std::vector<double> pitch(s[0].size()), roll(s[0].size());
  for (size_t j = 0; j < s[0].size(); ++j) {
    const double t = t0 + j * dt_;
    Vec3 a;
    for (int c = 0; c < 3; ++c) ch[c].eval(t, nullptr, nullptr, &a[c]);
    const double yaw = ch[3](t);
    const Vec3 thrust = Eigen::AngleAxisd(-yaw, Vec3::UnitZ()) * (a + Vec3(0, 0, gravity));
    pitch[j] = std::atan2(thrust.x(), thrust.z());
    roll[j] = std::atan2(-thrust.y(), std::hypot(thrust.x(), thrust.z()));
  }
  ch[4] = UniformBSpline::approximating(t0, dt_, pitch);
  ch[5] = UniformBSpline::approximating(t0, dt_, roll);
  std::vector<Oscillation> osc = {
      {BodyTrajectory::kRoll, 0.002, 11.0, 0.0, true},  // frame vibration
      {BodyTrajectory::kPitch, 0.002, 13.5, 1.0, true},
      {BodyTrajectory::kZ, 0.002, 3.3, 0.5, true},  // altitude hold wobble
  };
  return BodyTrajectory(ch, UniformBSpline::approximating(t0, dt_, env), osc);
}

// ---------------------------------------------------------------------------------------------
BodyTrajectory interpolatePoses(const Trajectory& poses, double dt, Timestamp* t_first_ns) {
  if (poses.size() < 2) throw InputError("trajectory: need at least 2 poses to interpolate");
  struct Row {
    double t;
    Vec3 p;
    Quat q;
  };
  std::vector<Row> rows;
  *t_first_ns = poses.front().t;
  for (const auto& p : poses) {
    const double t = static_cast<double>(p.t - poses.front().t) * 1e-9;
    if (!rows.empty() && t <= rows.back().t) continue;  // readers already reject disorder
    rows.push_back({t, p.T_w_b.t, p.T_w_b.q});
  }
  if (rows.size() < 2 || rows.back().t < 3 * dt) throw InputError("trajectory: too short to interpolate");
  const Mat3 mount = rows.front().q.toRotationMatrix();
  std::array<std::vector<double>, 6> s;
  size_t k = 0;
  Vec3 prev(0, 0, 0);
  for (double t = rows.front().t; t <= rows.back().t + 1e-9; t += dt) {
    while (k + 2 < rows.size() && rows[k + 1].t < t) ++k;
    const Row& a = rows[k];
    const Row& b = rows[k + 1];
    const double u = std::clamp((t - a.t) / (b.t - a.t), 0.0, 1.0);
    const Vec3 p = a.p + u * (b.p - a.p);
    const Quat q = a.q.slerp(u, b.q);
    Vec3 e = rotationToEuler(q.toRotationMatrix() * mount.transpose());
    if (!s[3].empty()) {  // unwrap yaw and roll
      e.x() = prev.x() + wrapPi(e.x() - prev.x());
      e.z() = prev.z() + wrapPi(e.z() - prev.z());
    }
    prev = e;
    for (int c = 0; c < 3; ++c) s[c].push_back(p[c]);
    s[3].push_back(e.x());
    s[4].push_back(e.y());
    s[5].push_back(e.z());
  }
  std::array<UniformBSpline, 6> ch;
  for (int c = 0; c < 6; ++c) ch[c] = UniformBSpline::interpolating(0.0, dt, s[c]);
  BodyTrajectory traj(ch, UniformBSpline(0.0, dt, {0, 0, 0, 0}), {});
  traj.setMount(mount);
  return traj;
}

}  // namespace tptio::sim
