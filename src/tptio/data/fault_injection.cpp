#include "tptio/data/fault_injection.h"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <random>
#include <sstream>

#include "tptio/core/error.h"
#include "tptio/core/log.h"
#include "tptio/core/text.h"

namespace tptio {
namespace {

const char* kKnownKeys = "drop, frozen, frozen_bursts, blackout, imu_dropout, accel_bias_jump, jitter_ms, offset_ms, seed";

[[noreturn]] void bad(const std::string& item, const std::string& what) {
  throw InputError("--inject: '" + item + "': " + what + " (spec: key=value,...; keys: " + kKnownKeys + ")");
}

double number(const std::string& item, const std::string& s) {
  std::size_t used = 0;
  double v = 0;
  try {
    v = std::stod(s, &used);
  } catch (const std::exception&) {
    bad(item, "'" + s + "' is not a number");
  }
  if (used != s.size() || !std::isfinite(v)) bad(item, "'" + s + "' is not a number");
  return v;
}

std::vector<std::string> split(const std::string& s, char sep) {
  std::vector<std::string> out;
  std::string cur;
  std::istringstream in(s);
  while (std::getline(in, cur, sep)) out.push_back(cur);
  if (!s.empty() && s.back() == sep) out.emplace_back();
  return out;
}

FaultSpan span(const std::string& item, const std::vector<std::string>& parts) {
  FaultSpan sp{number(item, parts[0]), number(item, parts[1])};
  if (sp.start_s < 0) bad(item, "the start must be >= 0 s");
  if (sp.duration_s <= 0) bad(item, "the duration must be > 0 s");
  return sp;
}

bool inAny(const std::vector<FaultSpan>& spans, double t, const FaultSpan** which = nullptr) {
  for (const auto& s : spans)
    if (t >= s.start_s && t < s.start_s + s.duration_s) {
      if (which) *which = &s;
      return true;
    }
  return false;
}

std::string fmt(double v) {
  char b[32];
  std::snprintf(b, sizeof b, "%g", v);
  return b;
}

// Independent, reproducible random streams per fault kind (adding one fault does not change the
// draws of another).
std::mt19937_64 engine(std::uint64_t seed, std::uint64_t salt) {
  std::seed_seq seq{static_cast<std::uint32_t>(seed), static_cast<std::uint32_t>(seed >> 32),
                    static_cast<std::uint32_t>(salt)};
  return std::mt19937_64(seq);
}

}  // namespace

bool FaultSpec::empty() const {
  return drop_rate <= 0 && frozen.empty() && frozen_bursts <= 0 && blackout.empty() && imu_dropout.empty() &&
         accel_bias_jumps.empty() && jitter_ms <= 0 && offset_ms == 0;
}

std::string FaultSpec::toString() const {
  std::vector<std::string> items;
  if (drop_rate > 0) items.push_back("drop=" + fmt(drop_rate));
  for (const auto& s : frozen) items.push_back("frozen=" + fmt(s.start_s) + ":" + fmt(s.duration_s));
  if (frozen_bursts > 0) items.push_back("frozen_bursts=" + std::to_string(frozen_bursts) + ":" + fmt(frozen_burst_s));
  const char* mode = blackout_mode == BlackoutMode::Black ? "black" : blackout_mode == BlackoutMode::None ? "none" : "uniform";
  for (const auto& s : blackout) items.push_back("blackout=" + fmt(s.start_s) + ":" + fmt(s.duration_s) + ":" + mode);
  for (const auto& s : imu_dropout) items.push_back("imu_dropout=" + fmt(s.start_s) + ":" + fmt(s.duration_s));
  for (const auto& j : accel_bias_jumps)
    items.push_back("accel_bias_jump=" + fmt(j.start_s) + ":" + fmt(j.delta.x()) + ":" + fmt(j.delta.y()) + ":" +
                    fmt(j.delta.z()));
  if (jitter_ms > 0) items.push_back("jitter_ms=" + fmt(jitter_ms));
  if (offset_ms != 0) items.push_back("offset_ms=" + fmt(offset_ms));
  if (!items.empty()) items.push_back("seed=" + std::to_string(seed));
  std::string out;
  for (const auto& i : items) out += (out.empty() ? "" : ",") + i;
  return out;
}

FaultSpec parseFaultSpec(const std::string& text) {
  FaultSpec spec;
  bool mode_set = false;
  for (const std::string& raw : split(text, ',')) {
    const std::string item = trim(raw);
    if (item.empty()) continue;
    const auto eq = item.find('=');
    if (eq == std::string::npos) bad(item, "expected key=value");
    const std::string key = trim(item.substr(0, eq));
    const std::vector<std::string> parts = split(trim(item.substr(eq + 1)), ':');
    auto want = [&](std::size_t lo, std::size_t hi, const char* form) {
      if (parts.size() < lo || parts.size() > hi) bad(item, std::string("expected ") + key + "=" + form);
    };
    if (key == "drop") {
      want(1, 1, "P (0 <= P < 1)");
      spec.drop_rate = number(item, parts[0]);
      if (spec.drop_rate < 0 || spec.drop_rate >= 1) bad(item, "the rate must be in [0, 1)");
    } else if (key == "frozen") {
      want(2, 2, "START:DUR (s)");
      spec.frozen.push_back(span(item, parts));
    } else if (key == "frozen_bursts") {
      want(2, 2, "N:DUR (count, s)");
      const double n = number(item, parts[0]);
      if (n < 1 || n != std::floor(n) || n > 1e6) bad(item, "N must be a positive integer");
      spec.frozen_bursts = static_cast<int>(n);
      spec.frozen_burst_s = number(item, parts[1]);
      if (spec.frozen_burst_s <= 0) bad(item, "the duration must be > 0 s");
    } else if (key == "blackout") {
      want(2, 3, "START:DUR[:uniform|black|none]");
      spec.blackout.push_back(span(item, parts));
      if (parts.size() == 3) {
        BlackoutMode m;
        if (parts[2] == "uniform") m = BlackoutMode::Uniform;
        else if (parts[2] == "black") m = BlackoutMode::Black;
        else if (parts[2] == "none") m = BlackoutMode::None;
        else bad(item, "mode must be uniform, black or none");
        if (mode_set && m != spec.blackout_mode) bad(item, "all blackouts must use the same mode");
        spec.blackout_mode = m;
        mode_set = true;
      }
    } else if (key == "imu_dropout") {
      want(2, 2, "START:DUR (s)");
      spec.imu_dropout.push_back(span(item, parts));
    } else if (key == "accel_bias_jump") {
      want(4, 4, "START:AX:AY:AZ (s, m/s^2)");
      FaultSpec::AccelJump j;
      j.start_s = number(item, parts[0]);
      if (j.start_s < 0) bad(item, "the start must be >= 0 s");
      j.delta = Vec3(number(item, parts[1]), number(item, parts[2]), number(item, parts[3]));
      spec.accel_bias_jumps.push_back(j);
    } else if (key == "jitter_ms") {
      want(1, 1, "SIGMA (ms)");
      spec.jitter_ms = number(item, parts[0]);
      if (spec.jitter_ms < 0) bad(item, "sigma must be >= 0");
    } else if (key == "offset_ms") {
      want(1, 1, "D (ms)");
      spec.offset_ms = number(item, parts[0]);
    } else if (key == "seed") {
      want(1, 1, "N");
      const double s = number(item, parts[0]);
      if (s < 0 || s != std::floor(s) || s > 9.007e15) bad(item, "the seed must be a non-negative integer");
      spec.seed = static_cast<std::uint64_t>(s);
    } else {
      bad(item, "unknown fault '" + key + "'");
    }
  }
  return spec;
}

std::string FaultStats::summary() const {
  std::ostringstream os;
  os << "frames " << frames_in << " -> " << frames_out << " (" << dropped << " dropped, " << frozen << " frozen, "
     << blackout << " blacked out), IMU samples " << imu_in << " -> " << (imu_in - imu_removed) << " ("
     << imu_removed << " removed" << (imu_biased ? ", " + std::to_string(imu_biased) + " with an accelerometer bias jump" : std::string()) << ")";
  if (max_jitter_ms > 0) os << ", max jitter " << fmt(max_jitter_ms) << " ms";
  return os.str();
}

FaultInjectedSequence::FaultInjectedSequence(const Sequence& base, const FaultSpec& spec) : base_(&base), spec_(spec) {
  build();
}

FaultInjectedSequence::FaultInjectedSequence(std::unique_ptr<Sequence> base, const FaultSpec& spec)
    : owned_(std::move(base)), base_(owned_.get()), spec_(spec) {
  if (!base_) throw std::invalid_argument("FaultInjectedSequence: null base sequence");
  build();
}

void FaultInjectedSequence::build() {
  const auto& bf = base_->frames();
  const auto& bi = base_->imu();
  stats_.frames_in = bf.size();
  stats_.imu_in = bi.size();
  Timestamp t0 = 0;
  if (!bf.empty()) t0 = bf.front().t;
  if (!bi.empty()) t0 = bf.empty() ? bi.front().t : std::min(t0, bi.front().t);
  Timestamp t_last = t0;
  if (!bf.empty()) t_last = std::max(t_last, bf.back().t);
  if (!bi.empty()) t_last = std::max(t_last, bi.back().t);
  const double length_s = toSeconds(t_last - t0);
  auto rel = [&](Timestamp t) { return toSeconds(t - t0); };

  std::vector<FaultSpan> frozen = spec_.frozen;
  if (spec_.frozen_bursts > 0) {
    auto rng = engine(spec_.seed, 2);
    const double lo = 0.1 * length_s, hi = std::max(lo, 0.9 * length_s - spec_.frozen_burst_s);
    std::uniform_real_distribution<double> u(lo, hi);
    for (int k = 0; k < spec_.frozen_bursts; ++k) frozen.push_back({u(rng), spec_.frozen_burst_s});
  }

  auto drop_rng = engine(spec_.seed, 1);
  auto jitter_rng = engine(spec_.seed, 3);
  std::uniform_real_distribution<double> u01(0.0, 1.0);
  std::normal_distribution<double> n01(0.0, 1.0);
  const Timestamp offset = fromSeconds(spec_.offset_ms * 1e-3);
  Timestamp prev_t = 0;
  bool have_prev = false;
  for (std::size_t i = 0; i < bf.size(); ++i) {
    const double t = rel(bf[i].t);
    // Draw for every frame, used or not, so that each stream's draws depend only on the index.
    const bool drop = u01(drop_rng) < spec_.drop_rate;
    const double jitter_ms = spec_.jitter_ms > 0 ? std::clamp(n01(jitter_rng), -3.0, 3.0) * spec_.jitter_ms : 0.0;
    const bool black = inAny(spec_.blackout, t);
    if (drop) {
      ++stats_.dropped;
      continue;
    }
    if (black && spec_.blackout_mode == BlackoutMode::None) {
      ++stats_.blackout;
      continue;
    }
    Planned p{i, i, black};
    const FaultSpan* fz = nullptr;
    if (!black && inAny(frozen, t, &fz)) {
      // The last base frame exposed before the freeze started (a freeze before the first frame
      // shows the first frame of the span).
      std::size_t s = i;
      while (s > 0 && rel(bf[s].t) >= fz->start_s) --s;
      if (rel(bf[s].t) >= fz->start_s) s = i;
      p.source = s;
      if (s != i) ++stats_.frozen;
    }
    if (black) ++stats_.blackout;
    FrameRef ref = bf[i];
    const Timestamp shift = offset + fromSeconds(jitter_ms * 1e-3);
    ref.t += shift;
    ref.t_file += shift;
    if (have_prev && ref.t <= prev_t) {  // keep the stream strictly increasing
      const Timestamp fix = prev_t + 1 - ref.t;
      ref.t += fix;
      ref.t_file += fix;
    }
    stats_.max_jitter_ms = std::max(stats_.max_jitter_ms, std::abs(jitter_ms));
    prev_t = ref.t;
    have_prev = true;
    plan_.push_back(p);
    frames_.push_back(std::move(ref));
  }
  stats_.frames_out = frames_.size();

  imu_.reserve(bi.size());
  for (const auto& s : bi) {
    if (inAny(spec_.imu_dropout, rel(s.t))) {
      ++stats_.imu_removed;
      continue;
    }
    imu_.push_back(s);
    bool biased = false;
    for (const auto& j : spec_.accel_bias_jumps)
      if (rel(s.t) >= j.start_s) {
        imu_.back().accel += j.delta;
        biased = true;
      }
    stats_.imu_biased += biased;
  }
  stream_ = mergeStream(imu_, frames_);
}

std::string FaultInjectedSequence::describe() const {
  return base_->describe() + " with injected faults [" + spec_.toString() + "]";
}

LoadedImage FaultInjectedSequence::loadFrame(std::size_t i) const {
  const Planned& p = plan_.at(i);
  LoadedImage li = base_->loadFrame(p.source);
  if (!li.ok() || !p.blackout) return li;
  if (spec_.blackout_mode == BlackoutMode::Black) {
    li.image.setTo(cv::Scalar::all(0));
  } else {
    const cv::Scalar m = cv::mean(li.image);
    li.image.setTo(cv::Scalar::all(std::round(m[0])));
  }
  return li;
}

std::unique_ptr<Sequence> injectFaults(std::unique_ptr<Sequence> base, const FaultSpec& spec) {
  if (spec.empty()) return base;
  auto out = std::make_unique<FaultInjectedSequence>(std::move(base), spec);
  TPTIO_LOG(Warn) << "injecting faults [" << spec.toString() << "]: " << out->stats().summary();
  return out;
}

}  // namespace tptio
