#pragma once
// Smooth, analytically differentiable body (IMU) trajectories for the simulator.
//
// A trajectory is six scalar channels of time: world position x, y, z (m) and Z-Y-X Euler angles
// yaw, pitch, roll (rad) of the body frame, R_w_b = Rz(yaw) * Ry(pitch) * Rx(roll). Each channel
// is a uniform cubic B-spline (C2: continuous acceleration) plus sinusoids (head bob, sway, hand
// tremor, vibration) that an envelope spline gates on while walking. Position, velocity,
// acceleration and the body angular rate follow in closed form, which is what makes the
// simulated IMU exact: a_b = R_w_b^T (a_w - g_w), omega_b from the Euler rates.
// Body frame convention: x forward, y left, z up (pitch > 0 is nose down). World: z up.
#include <array>
#include <string>
#include <vector>

#include "tptio/core/lie.h"
#include "tptio/core/types.h"

namespace tptio::sim {

/// Uniform cubic B-spline on [t_begin, t_end]. Segment i covers [t0 + i dt, t0 + (i+1) dt) and
/// uses control points c_i .. c_{i+3}. Outside the domain the value is held (zero derivatives).
class UniformBSpline {
 public:
  UniformBSpline() = default;
  UniformBSpline(double t0, double dt, std::vector<double> control);
  /// Smoothing spline whose control point j+1 is sample j (sample j at time t_first + j dt);
  /// the curve follows the samples with a small corner-cutting (a 3-tap [1 4 1]/6 smoothing).
  static UniformBSpline approximating(double t_first, double dt, const std::vector<double>& samples);
  /// Spline that passes through the samples (solved iteratively, ~1e-12).
  static UniformBSpline interpolating(double t_first, double dt, const std::vector<double>& samples);

  /// f, f', f'' at t (any pointer may be null).
  void eval(double t, double* f, double* df = nullptr, double* ddf = nullptr) const;
  double operator()(double t) const {
    double f;
    eval(t, &f);
    return f;
  }
  double tBegin() const { return t0_; }
  double tEnd() const { return t0_ + dt_ * static_cast<double>(control_.size() >= 3 ? control_.size() - 3 : 0); }
  const std::vector<double>& control() const { return control_; }

 private:
  double t0_ = 0.0, dt_ = 1.0;
  std::vector<double> control_{0.0, 0.0, 0.0, 0.0};
};

/// The kinematic state of the body (IMU) frame at one time. Frames: T_w_b maps body into world;
/// v_w, a_w are the body origin's velocity and acceleration in the world; omega_b is the body
/// angular rate in the body frame (R_w_b^T dR_w_b/dt = hat(omega_b)).
struct MotionState {
  double t = 0.0;  ///< seconds since the start of the sequence (IMU clock)
  SE3 T_w_b;
  Vec3 v_w = Vec3::Zero();
  Vec3 a_w = Vec3::Zero();
  Vec3 omega_b = Vec3::Zero();
};

/// A sinusoid added to one channel: amplitude * sin(omega t + phase), optionally gated.
struct Oscillation {
  int channel = 2;        ///< 0..5 = x, y, z, yaw, pitch, roll
  double amplitude = 0.0;  ///< m or rad
  double frequency_hz = 1.0;
  double phase = 0.0;
  bool gated = true;  ///< multiplied by the envelope (walking) spline
};

class BodyTrajectory {
 public:
  enum Channel { kX = 0, kY, kZ, kYaw, kPitch, kRoll };
  BodyTrajectory() = default;
  BodyTrajectory(std::array<UniformBSpline, 6> channels, UniformBSpline envelope,
                 std::vector<Oscillation> oscillations);

  MotionState at(double t) const;
  /// Channel value and derivatives (including the oscillations).
  void channel(int c, double t, double* f, double* df, double* ddf) const;
  double tBegin() const;
  double tEnd() const;
  /// Shifts time: the new trajectory at t is this one at t + offset (for moving-start variants).
  BodyTrajectory shifted(double offset) const;
  /// R_w_b = R_euler * R_mount: a constant rotation after the Euler channels, so that any
  /// attitude can be represented away from pitch = +-90 deg (e.g. EuRoC's IMU, x axis up).
  void setMount(const Mat3& R_mount) { mount_ = R_mount; }

 private:
  std::array<UniformBSpline, 6> ch_;
  UniformBSpline env_;
  std::vector<Oscillation> osc_;
  double offset_ = 0.0;
  Mat3 mount_ = Mat3::Identity();
};

/// Z-Y-X Euler angles (yaw, pitch, roll) of R = Rz(yaw) Ry(pitch) Rx(roll), and back.
Mat3 eulerToRotation(double yaw, double pitch, double roll);
Vec3 rotationToEuler(const Mat3& R);  ///< (yaw, pitch, roll), pitch in [-pi/2, pi/2]

/// Builds a trajectory from a motion program: holds, walks, turns and looks for a handheld rig,
/// flights with coordinated-turn attitude for a drone. Key states are joined piecewise linearly,
/// sampled at the knot spacing and smoothed by the cubic B-spline.
class PathBuilder {
 public:
  PathBuilder(const Vec3& start, double yaw, double pitch = 0.0, double knot_dt = 0.4);

  /// Stand still for `seconds` at the current pose (walking envelope off).
  PathBuilder& hold(double seconds);
  /// Walk straight to (x, y) at `speed` m/s, turning to face the direction of travel over the
  /// first `turn_s` seconds. Height stays (head bob comes from the oscillations).
  PathBuilder& walkTo(double x, double y, double speed, double turn_s = 0.8);
  /// Walk straight to (x, y) at `speed` while facing `yaw` (sidestep / crab walk: parallax).
  PathBuilder& moveTo(double x, double y, double speed, double yaw, double turn_s = 0.8);
  /// Turn in place by `dyaw` radians in `seconds` (pure rotation).
  PathBuilder& turnBy(double dyaw, double seconds);
  /// Change pitch (nose down positive) and roll in place over `seconds`.
  PathBuilder& tilt(double pitch, double roll, double seconds);
  /// Fly straight to p at `speed` m/s with the yaw given (drone; attitude from acceleration).
  PathBuilder& flyTo(const Vec3& p, double speed, double yaw);
  /// Pose now (end of the program so far).
  Vec3 position() const { return keys_.back().p; }
  double yaw() const { return keys_.back().yaw; }
  double time() const { return keys_.back().t; }

  /// Handheld: pitch/roll as keyed, with head bob and sway on the envelope.
  BodyTrajectory buildHandheld(double step_hz = 1.8, double bob_m = 0.015) const;
  /// Drone: pitch/roll from the coordinated-turn condition (thrust along body z), plus a small
  /// vibration.
  BodyTrajectory buildDrone(double gravity = 9.81) const;

 private:
  struct Key {
    double t;
    Vec3 p;
    double yaw, pitch, roll, walking;
  };
  Key sample(double t) const;
  void sampleChannels(std::array<std::vector<double>, 6>* ch, std::vector<double>* env, double* t_first) const;
  std::vector<Key> keys_;
  double dt_;
};

/// Interpolates stamped poses of the body in the world (e.g. a TUM ground truth): resampled at
/// `dt` (linear / slerp) and passed through by the B-spline channels. Trajectory time 0 is the
/// first pose (*t_first_ns). Attitude: Euler angles relative to the first pose's attitude
/// (R_mount), so only a rig that tilts by 90 deg from its initial attitude is a problem.
BodyTrajectory interpolatePoses(const Trajectory& poses, double dt, Timestamp* t_first_ns);

}  // namespace tptio::sim
