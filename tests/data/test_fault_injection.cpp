// FaultInjectedSequence does what its spec says: frames dropped at the rate, frozen bursts
// repeat an older image byte for byte, blackout frames are uniform (or removed), the IMU has a gap
// exactly where asked, stamps are jittered/offset, the stream stays ordered, seeds reproduce.
#include <gtest/gtest.h>

#include <cmath>

#include <opencv2/core.hpp>

#include "tptio/core/error.h"
#include "tptio/data/fault_injection.h"

using namespace tptio;

namespace {

constexpr Timestamp kT0 = 1600000000000000000LL;

// A recorded sequence held in memory: 30 Hz frames whose pixels encode the frame index (plus a
// texture, so that an image is never uniform by itself) and a 200 Hz IMU.
class MemorySequence final : public Sequence {
 public:
  explicit MemorySequence(double seconds) {
    for (Timestamp t = 0; t <= fromSeconds(seconds); t += 5000000) imu_.push_back({kT0 + t, Vec3(0, 0, 0.1), Vec3(0, 0, 9.81)});
    const int n = static_cast<int>(seconds * 30);
    for (int k = 0; k < n; ++k) {
      FrameRef r;
      r.t = r.t_file = kT0 + static_cast<Timestamp>(std::llround(k * 1e9 / 30));
      r.path = "mem#" + std::to_string(k);
      frames_.push_back(r);
    }
    stream_ = mergeStream(imu_, frames_);
  }
  std::string kind() const override { return "memory"; }
  const std::string& source() const override { return name_; }
  std::string describe() const override { return "memory"; }
  const std::vector<ImuSample>& imu() const override { return imu_; }
  const std::vector<FrameRef>& frames() const override { return frames_; }
  const std::vector<NavState>& groundTruth() const override { return gt_; }
  const std::vector<Measurement>& stream() const override { return stream_; }
  LoadedImage loadFrame(std::size_t i) const override {
    LoadedImage li;
    li.image = cv::Mat(12, 16, CV_16UC1);
    for (int y = 0; y < 12; ++y)
      for (int x = 0; x < 16; ++x) li.image.at<std::uint16_t>(y, x) = static_cast<std::uint16_t>(1000 + 3 * i + 7 * x + y);
    li.bit_depth = 16;
    return li;
  }
  CalibrationFiles calibrationFiles() const override { return {}; }
  static int indexOf(const cv::Mat& img) { return (img.at<std::uint16_t>(0, 0) - 1000) / 3; }

 private:
  std::string name_ = "memory";
  std::vector<ImuSample> imu_;
  std::vector<FrameRef> frames_;
  std::vector<NavState> gt_;
  std::vector<Measurement> stream_;
};

double rel(Timestamp t) { return toSeconds(t - kT0); }
bool uniform(const cv::Mat& m) {
  double lo, hi;
  cv::minMaxLoc(m, &lo, &hi);
  return lo == hi;
}
void expectOrderedStream(const Sequence& s) {
  for (std::size_t i = 1; i < s.frames().size(); ++i) ASSERT_GT(s.frames()[i].t, s.frames()[i - 1].t) << i;
  ASSERT_EQ(s.stream().size(), s.frames().size() + s.imu().size());
  for (std::size_t i = 1; i < s.stream().size(); ++i) ASSERT_GE(s.stream()[i].t, s.stream()[i - 1].t) << i;
}

}  // namespace

TEST(FaultInjection, DropsFramesAtTheRate) {
  const MemorySequence base(100.0);  // 3000 frames
  const FaultInjectedSequence f(base, parseFaultSpec("drop=0.1,seed=5"));
  const double n = static_cast<double>(base.frames().size());
  const double dropped = n - static_cast<double>(f.frames().size());
  EXPECT_EQ(f.stats().dropped, static_cast<std::size_t>(dropped));
  EXPECT_NEAR(dropped, 0.1 * n, 4.0 * std::sqrt(n * 0.1 * 0.9));  // binomial, 4 sigma
  // The frames kept are base frames, in order, with their own image and stamps.
  for (std::size_t i = 0; i < f.frames().size(); i += 97) {
    const std::size_t b = f.sourceIndex(i);
    EXPECT_EQ(f.frames()[i].t, base.frames()[b].t);
    EXPECT_EQ(MemorySequence::indexOf(f.loadFrame(i).image), static_cast<int>(b));
  }
  EXPECT_EQ(f.imu().size(), base.imu().size());
  expectOrderedStream(f);
  // Seeded: the same seed drops the same frames, another seed others.
  const FaultInjectedSequence same(base, parseFaultSpec("drop=0.1,seed=5"));
  const FaultInjectedSequence other(base, parseFaultSpec("drop=0.1,seed=6"));
  ASSERT_EQ(same.frames().size(), f.frames().size());
  for (std::size_t i = 0; i < f.frames().size(); ++i) ASSERT_EQ(same.frames()[i].t, f.frames()[i].t);
  bool differs = other.frames().size() != f.frames().size();
  for (std::size_t i = 0; !differs && i < f.frames().size(); ++i) differs = other.frames()[i].t != f.frames()[i].t;
  EXPECT_TRUE(differs);
}

TEST(FaultInjection, BlackoutFramesAreUniformBlackOrRemoved) {
  const MemorySequence base(10.0);
  const FaultInjectedSequence f(base, parseFaultSpec("blackout=4.99:2.0"));
  std::size_t black = 0;
  for (std::size_t i = 0; i < f.frames().size(); ++i) {
    const double t = rel(f.frames()[i].t);
    const bool inside = t >= 5.0 && t < 7.0;
    const cv::Mat img = f.loadFrame(i).image;
    ASSERT_EQ(img.type(), CV_16UC1);
    ASSERT_EQ(img.size(), cv::Size(16, 12));
    EXPECT_EQ(uniform(img), inside) << "t=" << t;
    EXPECT_EQ(f.isBlackout(i), inside);
    black += inside;
  }
  EXPECT_EQ(black, 60u);  // 2 s at 30 Hz
  EXPECT_EQ(f.stats().blackout, 60u);
  EXPECT_EQ(f.frames().size(), base.frames().size());

  const FaultInjectedSequence zero(base, parseFaultSpec("blackout=4.99:2:black"));
  for (std::size_t i = 0; i < zero.frames().size(); ++i) {
    if (!zero.isBlackout(i)) continue;
    ASSERT_EQ(cv::countNonZero(zero.loadFrame(i).image), 0);
  }

  const FaultInjectedSequence gone(base, parseFaultSpec("blackout=4.99:2:none"));
  EXPECT_EQ(gone.frames().size(), base.frames().size() - 60);
  for (const auto& r : gone.frames()) EXPECT_FALSE(rel(r.t) >= 5.0 && rel(r.t) < 7.0);
  expectOrderedStream(gone);
}

TEST(FaultInjection, FrozenBurstsRepeatTheLastImageBeforeTheBurst) {
  const MemorySequence base(20.0);
  const FaultInjectedSequence f(base, parseFaultSpec("frozen=1.99:0.5,frozen=9.01:0.3"));
  const int before = 59;  // frame 59 at 1.967 s is the last one before 1.99 s
  std::size_t frozen = 0;
  for (std::size_t i = 0; i < f.frames().size(); ++i) {
    const double t = rel(f.frames()[i].t);
    const int shown = MemorySequence::indexOf(f.loadFrame(i).image);
    if (t >= 1.99 && t < 2.49) {
      EXPECT_EQ(shown, before);
      EXPECT_TRUE(f.isFrozen(i));
      ++frozen;
    } else if (t >= 9.01 && t < 9.31) {
      EXPECT_EQ(shown, 270);  // 9.0 s
      ++frozen;
    } else {
      EXPECT_EQ(shown, static_cast<int>(i));
      EXPECT_FALSE(f.isFrozen(i));
    }
  }
  EXPECT_EQ(frozen, 15u + 9u);
  EXPECT_EQ(f.stats().frozen, frozen);
  // Byte-identical repeats (what the frontend's frozen-frame test looks for).
  const cv::Mat a = f.loadFrame(60).image, b = f.loadFrame(61).image;
  EXPECT_EQ(cv::norm(a, b, cv::NORM_INF), 0.0);

  const FaultInjectedSequence bursts(base, parseFaultSpec("frozen_bursts=3:0.4,seed=2"));
  EXPECT_GE(bursts.stats().frozen, 3u * 11u);  // 3 bursts of 12 frames (fewer if two overlap)
  EXPECT_LE(bursts.stats().frozen, 3u * 12u);
  for (std::size_t i = 0; i < bursts.frames().size(); ++i)
    if (bursts.isFrozen(i)) {
      const double t = rel(bursts.frames()[i].t);
      EXPECT_GE(t, 2.0);
      EXPECT_LE(t, 18.0);
    }
}

TEST(FaultInjection, ImuDropoutLeavesAGapExactlyThere) {
  const MemorySequence base(10.0);
  const FaultInjectedSequence f(base, parseFaultSpec("imu_dropout=3.0:0.5"));
  for (const auto& s : f.imu()) EXPECT_FALSE(rel(s.t) >= 3.0 && rel(s.t) < 3.5) << rel(s.t);
  EXPECT_EQ(f.stats().imu_removed, 100u);  // 0.5 s at 200 Hz
  EXPECT_EQ(f.imu().size(), base.imu().size() - 100);
  Timestamp at = 0;
  EXPECT_EQ(f.imuMaxGap(&at), 505000000);  // 2.995 s -> 3.5 s
  EXPECT_NEAR(rel(at), 2.995, 1e-9);
  EXPECT_EQ(f.frames().size(), base.frames().size());
  expectOrderedStream(f);
}

TEST(FaultInjection, AccelBiasJumpAddsToTheAccelerometerFromItsStart) {
  const MemorySequence base(10.0);
  const FaultInjectedSequence f(base, parseFaultSpec("accel_bias_jump=4:0.5:-0.25:0,accel_bias_jump=6:0:0:1"));
  ASSERT_EQ(f.imu().size(), base.imu().size());
  std::size_t changed = 0;
  for (std::size_t i = 0; i < f.imu().size(); ++i) {
    const double t = rel(f.imu()[i].t);
    const Vec3 want = (t >= 4.0 ? Vec3(0.5, -0.25, 0.0) : Vec3::Zero()) + (t >= 6.0 ? Vec3(0.0, 0.0, 1.0) : Vec3::Zero());
    ASSERT_LT((f.imu()[i].accel - base.imu()[i].accel - want).norm(), 1e-12) << t;
    ASSERT_EQ(f.imu()[i].gyro, base.imu()[i].gyro);
    changed += t >= 4.0;
  }
  EXPECT_EQ(f.stats().imu_biased, changed);
  EXPECT_EQ(changed, 1201u);  // 4.0 to 10.0 s at 200 Hz, both ends
  EXPECT_NE(f.stats().summary().find("1201 with an accelerometer bias jump"), std::string::npos) << f.stats().summary();
  expectOrderedStream(f);
}

TEST(FaultInjection, JitterAndOffsetMoveOnlyTheCameraStamps) {
  const MemorySequence base(60.0);
  const FaultInjectedSequence off(base, parseFaultSpec("offset_ms=20"));
  ASSERT_EQ(off.frames().size(), base.frames().size());
  for (std::size_t i = 0; i < off.frames().size(); ++i) {
    ASSERT_EQ(off.frames()[i].t - base.frames()[i].t, 20000000);
    ASSERT_EQ(off.frames()[i].t_file - base.frames()[i].t_file, 20000000);
  }
  for (std::size_t i = 0; i < off.imu().size(); ++i) ASSERT_EQ(off.imu()[i].t, base.imu()[i].t);

  const FaultInjectedSequence jit(base, parseFaultSpec("jitter_ms=2,seed=4"));
  double sum2 = 0, max_abs = 0;
  for (std::size_t i = 0; i < jit.frames().size(); ++i) {
    const double d_ms = (jit.frames()[i].t - base.frames()[i].t) * 1e-6;
    sum2 += d_ms * d_ms;
    max_abs = std::max(max_abs, std::abs(d_ms));
  }
  const double rms = std::sqrt(sum2 / jit.frames().size());
  EXPECT_NEAR(rms, 2.0, 0.15);  // 1800 draws of N(0, 2 ms) clipped at 3 sigma
  EXPECT_LE(max_abs, 6.0 + 1e-6);
  EXPECT_GT(max_abs, 4.0);
  expectOrderedStream(jit);
}

TEST(FaultInjection, SpecParsesRoundTripsAndNamesBadItems) {
  const FaultSpec s = parseFaultSpec(
      "drop=0.05, frozen=3:0.5,frozen_bursts=2:0.4,blackout=5.0:2.0:none,imu_dropout=12:0.5,accel_bias_jump=7:0.1:0:-0.2,"
      "jitter_ms=2,offset_ms=20,seed=9");
  EXPECT_DOUBLE_EQ(s.drop_rate, 0.05);
  ASSERT_EQ(s.frozen.size(), 1u);
  EXPECT_EQ(s.frozen_bursts, 2);
  ASSERT_EQ(s.blackout.size(), 1u);
  EXPECT_DOUBLE_EQ(s.blackout[0].duration_s, 2.0);
  EXPECT_EQ(s.blackout_mode, BlackoutMode::None);
  ASSERT_EQ(s.imu_dropout.size(), 1u);
  ASSERT_EQ(s.accel_bias_jumps.size(), 1u);
  EXPECT_DOUBLE_EQ(s.accel_bias_jumps[0].delta.z(), -0.2);
  EXPECT_DOUBLE_EQ(s.offset_ms, 20.0);
  EXPECT_EQ(s.seed, 9u);
  EXPECT_EQ(parseFaultSpec(s.toString()).toString(), s.toString());
  EXPECT_TRUE(parseFaultSpec("").empty());
  EXPECT_FALSE(s.empty());
  for (const char* bad : {"drop=1.5", "drop=x", "nonsense=1", "blackout=5", "blackout=5:2:grey", "imu_dropout=3:-1",
                          "jitter_ms=-2", "frozen_bursts=0.5:1", "drop", "accel_bias_jump=3:1:2", "accel_bias_jump=-1:0:0:1"}) {
    try {
      parseFaultSpec(bad);
      ADD_FAILURE() << bad << " was accepted";
    } catch (const InputError& e) {
      EXPECT_NE(std::string(e.what()).find(std::string("'") + bad + "'"), std::string::npos) << e.what();
    }
  }
  // An empty spec wraps nothing.
  auto base = std::make_unique<MemorySequence>(1.0);
  const Sequence* raw = base.get();
  EXPECT_EQ(injectFaults(std::move(base), FaultSpec{}).get(), raw);
}
