#pragma once
// Injected faults in a recorded sequence: a Sequence that wraps another one and drops frames,
// freezes bursts of frames, blacks out the camera, removes IMU samples, jitters or offsets the
// camera timestamps, so that the odometry can be tested against the ways a field recording goes
// wrong on any dataset (a folder, a bag, the simulator).
//
//   FaultSpec spec = parseFaultSpec("drop=0.05,blackout=5:2,imu_dropout=12:0.5,seed=3");
//   auto faulty = injectFaults(openSequence(path), spec);   // owns the base sequence
//   FaultInjectedSequence view(base, spec);                  // or: borrows it (base outlives view)
//
// Spec (`tptio run --inject SPEC`): comma-separated key=value; times are seconds from the start
// of the sequence (the earlier of the first IMU sample and the first frame); keys that take a
// span can be repeated.
//   drop=P                  each frame is removed with probability P (seeded)
//   frozen=START:DUR        for DUR seconds every frame repeats the image of the last frame before
//                           START (a NUC/FFC-like freeze; the image is byte-identical)
//   frozen_bursts=N:DUR     N such bursts at seeded random starts in [10 %, 90 %] of the sequence
//   blackout=START:DUR[:MODE]  visual blackout; MODE uniform (default: every pixel the frame's
//                           mean, e.g. a lens cap / shutter), black (every pixel 0) or none (the
//                           frames are removed)
//   imu_dropout=START:DUR   the IMU samples in [START, START + DUR) are removed
//   accel_bias_jump=START:AX:AY:AZ  from START on the accelerometer reads (AX, AY, AZ) m/s^2 more
//                           (IMU frame): a bias jump, as a shock or a temperature step makes
//   jitter_ms=SIGMA         camera stamps get Gaussian noise (std SIGMA ms, clipped at 3 SIGMA);
//                           the order of frames is kept (a stamp never passes its predecessor)
//   offset_ms=D             every camera stamp is D ms later than the true one (an unknown
//                           camera-IMU time offset: the calibration still says the old one)
//   seed=N                  random draws (drop, bursts, jitter); default 1
// Ground truth is passed through untouched (it is in the IMU clock, which the faults keep).
#include <cstdint>
#include <memory>
#include <string>
#include <vector>

#include "tptio/data/sequence.h"

namespace tptio {

struct FaultSpan {
  double start_s = 0, duration_s = 0;  ///< from the start of the sequence
};

enum class BlackoutMode : std::uint8_t { Uniform, Black, None };

struct FaultSpec {
  std::uint64_t seed = 1;
  double drop_rate = 0.0;
  std::vector<FaultSpan> frozen;
  int frozen_bursts = 0;               ///< random bursts of frozen_burst_s each
  double frozen_burst_s = 0.0;
  std::vector<FaultSpan> blackout;
  BlackoutMode blackout_mode = BlackoutMode::Uniform;
  std::vector<FaultSpan> imu_dropout;
  struct AccelJump {
    double start_s = 0;
    Vec3 delta = Vec3::Zero();  ///< m/s^2, IMU frame
  };
  std::vector<AccelJump> accel_bias_jumps;
  double jitter_ms = 0.0;
  double offset_ms = 0.0;

  bool empty() const;
  /// The spec as text in the parseFaultSpec format (round-trips).
  std::string toString() const;
};

/// Parses the spec above. Throws InputError naming the bad item ("--inject: 'drop=x': ...").
FaultSpec parseFaultSpec(const std::string& text);

/// What the injection did (counts over the whole sequence).
struct FaultStats {
  std::size_t frames_in = 0, frames_out = 0;
  std::size_t dropped = 0;           ///< by drop=
  std::size_t frozen = 0;            ///< frames showing an older image
  std::size_t blackout = 0;          ///< frames replaced (uniform/black) or removed (none)
  std::size_t imu_in = 0, imu_removed = 0;
  std::size_t imu_biased = 0;        ///< samples changed by accel_bias_jump=
  double max_jitter_ms = 0.0;        ///< largest |stamp change| from jitter
  std::string summary() const;
};

class FaultInjectedSequence final : public Sequence {
 public:
  /// Borrows `base` (it must outlive this object).
  FaultInjectedSequence(const Sequence& base, const FaultSpec& spec);
  /// Owns `base`.
  FaultInjectedSequence(std::unique_ptr<Sequence> base, const FaultSpec& spec);

  std::string kind() const override { return base_->kind(); }
  const std::string& source() const override { return base_->source(); }
  std::string describe() const override;
  const std::vector<ImuSample>& imu() const override { return imu_; }
  const std::vector<FrameRef>& frames() const override { return frames_; }
  const std::vector<NavState>& groundTruth() const override { return base_->groundTruth(); }
  const std::vector<Measurement>& stream() const override { return stream_; }
  /// Frame i of the faulty stream: the base frame's image, an older one (frozen), or a
  /// uniform/black image of the same size and type (blackout).
  LoadedImage loadFrame(std::size_t i) const override;
  CalibrationFiles calibrationFiles() const override { return base_->calibrationFiles(); }

  const FaultSpec& spec() const { return spec_; }
  const FaultStats& stats() const { return stats_; }
  /// Base index of the frame whose image frame i shows (itself unless frozen).
  std::size_t sourceIndex(std::size_t i) const { return plan_.at(i).source; }
  bool isBlackout(std::size_t i) const { return plan_.at(i).blackout; }
  bool isFrozen(std::size_t i) const { return plan_.at(i).source != plan_.at(i).base; }

 private:
  struct Planned {
    std::size_t base = 0;    ///< index in the base sequence
    std::size_t source = 0;  ///< base index whose image is shown
    bool blackout = false;
  };
  void build();

  std::unique_ptr<Sequence> owned_;
  const Sequence* base_ = nullptr;
  FaultSpec spec_;
  FaultStats stats_;
  std::vector<Planned> plan_;
  std::vector<FrameRef> frames_;
  std::vector<ImuSample> imu_;
  std::vector<Measurement> stream_;
};

/// Wraps `base` when `spec` injects anything (logs what it injects), else returns it unchanged.
std::unique_ptr<Sequence> injectFaults(std::unique_ptr<Sequence> base, const FaultSpec& spec);

}  // namespace tptio
