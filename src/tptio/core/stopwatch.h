#pragma once
// Stage timing on the steady clock (timing.csv, benchmarks), in milliseconds.
#include <chrono>

namespace tptio {

using SteadyClock = std::chrono::steady_clock;

/// Milliseconds from a to b.
inline double msBetween(SteadyClock::time_point a, SteadyClock::time_point b) {
  return std::chrono::duration<double, std::milli>(b - a).count();
}
/// Milliseconds since t0.
inline double msSince(SteadyClock::time_point t0) { return msBetween(t0, SteadyClock::now()); }
/// Milliseconds since *t0, and *t0 set to now: consecutive stages of one frame.
inline double lapMs(SteadyClock::time_point* t0) {
  const auto t1 = SteadyClock::now();
  const double ms = msBetween(*t0, t1);
  *t0 = t1;
  return ms;
}

}  // namespace tptio
