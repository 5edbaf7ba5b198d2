#pragma once
// Timestamps are int64 nanoseconds everywhere inside tptio (as in EuRoC). Seconds as double
// appear only at the edges (TUM files, printed summaries).
#include <cstdint>
#include <cmath>

namespace tptio {

using Timestamp = std::int64_t;  ///< nanoseconds

constexpr Timestamp kNsPerSecond = 1000000000LL;

inline double toSeconds(Timestamp t) { return static_cast<double>(t) * 1e-9; }
/// Rounds to the nearest nanosecond (TUM files carry ~1e-9 s resolution at best).
inline Timestamp fromSeconds(double s) { return static_cast<Timestamp>(std::llround(s * 1e9)); }

}  // namespace tptio
