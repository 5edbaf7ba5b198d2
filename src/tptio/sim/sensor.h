#pragma once
// Uncooled microbolometer (LWIR) sensor model: what turns the apparent temperature of the scene
// into the raw 14-bit counts a radiometric core outputs. In order:
//  1. thermal time constant tau (~10 ms): every pixel is a first-order low-pass of its
//     irradiance, i.e. the image is an exp(-s/tau)-weighted average of the scene over the recent
//     past -> motion smear; approximated with K equal-weight samples at the exponential's
//     quantiles, gathered along each pixel's image motion;
//  2. optical blur (Gaussian PSF);
//  3. detector response: counts = C_ref + G(t) (1 + g_ij) k (T - T_ref) + O(t) + o_ij(t) + n,
//     k = counts per kelvin, g_ij per-pixel gain non-uniformity (fixed), o_ij the offset
//     non-uniformity (column stripes + per-pixel + low-frequency blotches) that drifts linearly
//     after each NUC, O(t) a global offset that drifts with the sensor temperature, G(t) and O(t)
//     also jump at random "gain events"; n temporal noise with std NETD * k;
//  4. NUC / flat-field correction events: the camera repeats its last frame for 0.2-0.5 s, then
//     the offset pattern is replaced by a fresh residual one, drift restarts, the level jumps;
//  5. rounding and clipping to [0, 2^bits - 1].
// The sensor's state is a pure function of time (schedules drawn once from the seed), so any
// frame can be produced on its own.
#include <cstdint>
#include <vector>

#include "tptio/sim/render.h"

namespace tptio::sim {

struct ThermalSensorConfig {
  int bits = 14;
  double counts_per_kelvin = 40.0;    ///< k
  double counts_at_reference = 7500;  ///< C_ref
  double reference_K = 293.15;        ///< T_ref
  double netd_K = 0.050;              ///< temporal noise std, kelvin-equivalent
  double fpn_column_K = 0.04;         ///< column offset std after a NUC
  double fpn_pixel_K = 0.03;          ///< per-pixel offset std after a NUC
  double fpn_lowfreq_K = 0.08;        ///< smooth offset blotches std
  double fpn_gain_sigma = 0.01;       ///< per-pixel relative gain std (fixed)
  double fpn_drift_K_per_min = 0.06;  ///< std growth of column+pixel offsets per minute after a NUC
  double global_drift_K_per_min = 0.4;  ///< global offset drift between NUCs
  double nuc_interval_min_s = 45, nuc_interval_max_s = 90;  ///< 0 = no NUC
  double nuc_first_after_s = 6;      ///< no NUC before (leaves static initialization alone)
  double nuc_freeze_min_s = 0.2, nuc_freeze_max_s = 0.5;
  double nuc_level_jump_K = 0.4;     ///< std of the level change at a NUC
  double gain_event_rate_per_min = 0.5;  ///< sudden global gain/offset changes (Poisson)
  double gain_event_sigma = 0.04;        ///< relative gain change std
  double offset_event_sigma_K = 0.6;     ///< offset change std
  double time_constant_s = 0.010;   ///< tau; 0 disables the lag
  int lag_max_samples = 32;        ///< samples of the lag kernel for the fastest motion (4..32)
  double blur_sigma_px = 0.7;       ///< 0 disables
  bool noise = true;                ///< false: no temporal noise
  bool fpn = true;                  ///< false: no fixed-pattern noise, no drift
};

struct NucEvent {
  double t_start = 0, duration = 0;  ///< seconds, camera time since the sequence start
  double level_jump_counts = 0;
};
struct GainEvent {
  double t = 0;
  double gain_factor = 1.0;
  double offset_counts = 0.0;
};

class ThermalSensor {
 public:
  ThermalSensor(const ThermalSensorConfig& config, int width, int height, std::uint64_t seed, double t_end_s);

  const ThermalSensorConfig& config() const { return cfg_; }
  const std::vector<NucEvent>& nucEvents() const { return nucs_; }
  const std::vector<GainEvent>& gainEvents() const { return gains_; }
  /// The NUC whose freeze covers time t (camera seconds), or -1.
  int freezeAt(double t) const;
  /// Number of NUCs completed by time t (the FPN epoch).
  int epochAt(double t) const;
  double gainAt(double t) const;
  double offsetCountsAt(double t) const;  ///< O(t), counts
  /// The time before the frame (2 tau) that the renderer's flow is computed for; the lag kernel's
  /// samples are placed along that flow, scaled linearly (0 when the lag is off).
  double lagReference() const { return cfg_.time_constant_s > 0 ? 2.0 * cfg_.time_constant_s : 0.0; }
  /// Mean delay of the lag kernel (s): an image shows, to first order, the view of this much
  /// before its timestamp (the exponential's mean, tau; 0 when the lag is off).
  double meanLagDelay() const { return lag_tables_.empty() ? 0.0 : cfg_.time_constant_s; }

  /// Steps 1-2 on a rendered frame: lag smear along the flow and optical blur. Output: K.
  void optics(const RenderBuffers& rendered, std::vector<float>* irradiance_K) const;
  /// Steps 3 and 5: counts for frame `frame_index` at camera time t (s). out: w*h uint16.
  void detect(const std::vector<float>& irradiance_K, std::uint64_t frame_index, double t, std::uint16_t* out);
  /// The fixed pattern in counts at camera time t (s): the offset non-uniformity o_ij(t) (column
  /// stripes, per-pixel offsets and blotches with their drift since the last NUC) plus, given the
  /// frame's irradiance (K, w*h), the gain non-uniformity's share G(t) g_ij k (T - T_ref) -- what
  /// an ideal fixed-pattern correction of that frame removes. out: w*h. For diagnostics (tptio
  /// bench tracking).
  void fixedPattern(double t, const std::vector<float>* irradiance_K, std::vector<float>* out);
  /// Expected temporal noise std (counts).
  double noiseCounts() const { return cfg_.netd_K * cfg_.counts_per_kelvin; }
  void setThreads(int threads) { threads_ = threads; }

 private:
  void buildEpoch(int epoch);
  /// Makes the FPN epoch of time t current (building its pattern); returns the seconds since it began.
  float enterEpoch(double t);
  ThermalSensorConfig cfg_;
  int w_, h_;
  std::uint64_t seed_;
  int threads_ = 1;
  std::vector<NucEvent> nucs_;
  std::vector<GainEvent> gains_;
  std::vector<std::vector<float>> lag_tables_;  ///< 4, 8, 16, 32 samples: time / lagReference()
  std::vector<float> gain_map_;    ///< 1 + g_ij
  int epoch_ = -1;
  std::vector<float> offset0_;     ///< counts at the start of the epoch
  std::vector<float> drift_;       ///< counts per second
  mutable std::vector<float> lagged_;  ///< scratch of optics()
};

}  // namespace tptio::sim
