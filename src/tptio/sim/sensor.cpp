#include "tptio/sim/sensor.h"

#include <algorithm>
#include <cmath>

#include "tptio/sim/rng.h"

#include <opencv2/imgproc.hpp>

namespace tptio::sim {

namespace {
/// Standard normal quantiles at the 65536 midpoints (i + 0.5) / 65536: one 64-bit hash then gives
/// four exact-distribution (to 16-bit resolution, tails to 4.3 sigma) normals with no
/// transcendental function per pixel.
struct NormalTable {
  float q[65536];
  NormalTable() {
    for (int i = 0; i < 65536; ++i) {
      const double p = (i + 0.5) / 65536.0;
      // Bisection on Phi(x) = p (robust in the tails, where Newton from a rough start diverges).
      double lo = -10.0, hi = 10.0;
      for (int it = 0; it < 64; ++it) {
        const double mid = 0.5 * (lo + hi);
        (0.5 * std::erfc(-mid / std::sqrt(2.0)) < p ? lo : hi) = mid;
      }
      const double x = 0.5 * (lo + hi);
      q[i] = static_cast<float>(x);
    }
  }
};
const NormalTable& normalTable() {
  static const NormalTable t;
  return t;
}
}  // namespace

ThermalSensor::ThermalSensor(const ThermalSensorConfig& cfg, int width, int height, std::uint64_t seed, double t_end_s)
    : cfg_(cfg), w_(width), h_(height), seed_(seed) {
  if (cfg_.nuc_interval_max_s > 0) {
    Rng rng(seed, kStreamNucSchedule);
    double t = std::max(cfg_.nuc_first_after_s, rng.uniform(cfg_.nuc_interval_min_s, cfg_.nuc_interval_max_s));
    while (t < t_end_s) {
      NucEvent e;
      e.t_start = t;
      e.duration = rng.uniform(cfg_.nuc_freeze_min_s, cfg_.nuc_freeze_max_s);
      e.level_jump_counts = cfg_.nuc_level_jump_K * cfg_.counts_per_kelvin * rng.normal();
      nucs_.push_back(e);
      t += e.duration + rng.uniform(cfg_.nuc_interval_min_s, cfg_.nuc_interval_max_s);
    }
  }
  if (cfg_.gain_event_rate_per_min > 0) {
    Rng rng(seed, kStreamGainEvents);
    const double rate = cfg_.gain_event_rate_per_min / 60.0;
    double t = 3.0 - std::log(1.0 - rng.uniform()) / rate;
    while (t < t_end_s) {
      GainEvent g;
      g.t = t;
      g.gain_factor = std::max(0.5, 1.0 + cfg_.gain_event_sigma * rng.normal());
      g.offset_counts = cfg_.offset_event_sigma_K * cfg_.counts_per_kelvin * rng.normal();
      gains_.push_back(g);
      t += -std::log(1.0 - rng.uniform()) / rate;
    }
  }
  if (cfg_.time_constant_s > 0 && cfg_.lag_max_samples >= 4)
    for (int K = 4; K <= cfg_.lag_max_samples; K *= 2) {
      // K equal-weight samples of the exponential, each at the mean of its 1/K of the probability
      // (not at the bin's median: their mean is then tau exactly for every K, the delay that
      // SimFrame::T_w_c_seen is taken at; medians gave 0.92 tau for K = 4 and 0.99 for K = 32, a
      // delay that changed with the image speed), as fractions of the flow's time.
      // Bin [u0, u1] of u = 1 - exp(-s / tau): mean s / tau = K * int -ln(1 - u) du
      //   = K * [w ln w - w] from w0 = 1 - u0 to w1 = 1 - u1.
      const auto antiderivative = [](double w) { return w > 0 ? w * std::log(w) - w : 0.0; };
      std::vector<float> tab;
      for (int k = 0; k < K; ++k) {
        const double w0 = 1.0 - static_cast<double>(k) / K, w1 = 1.0 - static_cast<double>(k + 1) / K;
        const double mean_s = K * (antiderivative(w1) - antiderivative(w0)) * cfg_.time_constant_s;
        tab.push_back(static_cast<float>(mean_s / lagReference()));
      }
      lag_tables_.push_back(tab);
    }
  gain_map_.assign(static_cast<size_t>(w_) * h_, 1.0f);
  if (cfg_.fpn)
    for (size_t i = 0; i < gain_map_.size(); i += 2) {
      float a, b;
      normalPair(hash64(seed_, kStreamFpnGain, 0, i), &a, &b);
      gain_map_[i] = 1.0f + static_cast<float>(cfg_.fpn_gain_sigma) * a;
      if (i + 1 < gain_map_.size()) gain_map_[i + 1] = 1.0f + static_cast<float>(cfg_.fpn_gain_sigma) * b;
    }
}

int ThermalSensor::freezeAt(double t) const {
  for (size_t i = 0; i < nucs_.size(); ++i)
    if (t >= nucs_[i].t_start && t < nucs_[i].t_start + nucs_[i].duration) return static_cast<int>(i);
  return -1;
}

int ThermalSensor::epochAt(double t) const {
  int n = 0;
  for (const auto& e : nucs_)
    if (t >= e.t_start + e.duration) ++n;
  return n;
}

double ThermalSensor::gainAt(double t) const {
  double g = 1.0;
  for (const auto& e : gains_)
    if (e.t <= t) g *= e.gain_factor;
  return g;
}

double ThermalSensor::offsetCountsAt(double t) const {
  double o = 0.0, t_reset = 0.0;
  for (const auto& e : gains_)
    if (e.t <= t) o += e.offset_counts;
  for (const auto& e : nucs_)
    if (t >= e.t_start + e.duration) {
      o += e.level_jump_counts;
      t_reset = e.t_start + e.duration;
    }
  return o + cfg_.global_drift_K_per_min / 60.0 * cfg_.counts_per_kelvin * (t - t_reset);
}

void ThermalSensor::buildEpoch(int epoch) {
  const size_t n = static_cast<size_t>(w_) * h_;
  offset0_.assign(n, 0.0f);
  drift_.assign(n, 0.0f);
  epoch_ = epoch;
  if (!cfg_.fpn) return;
  const double k = cfg_.counts_per_kelvin;
  const std::uint64_t e = static_cast<std::uint64_t>(epoch);
  std::vector<float> col0(w_), col1(w_);
  for (int x = 0; x < w_; ++x) {
    normalPair(hash64(seed_, kStreamFpnColumn, e, x), &col0[x], &col1[x]);
    col0[x] *= static_cast<float>(cfg_.fpn_column_K * k);
  }
  // Low-frequency blotches: a few random plane waves with wavelengths of 0.4-2 image widths.
  constexpr int kWaves = 8;
  double kx[kWaves], ky[kWaves], ph[kWaves], amp[kWaves];
  Rng rng(hash64(seed_, kStreamFpnLowFreq, e), kStreamFpnLowFreq);
  for (int m = 0; m < kWaves; ++m) {
    const double lambda = w_ * rng.uniform(0.4, 2.0), dir = rng.uniform(0, 6.283185307179586);
    kx[m] = 6.283185307179586 / lambda * std::cos(dir);
    ky[m] = 6.283185307179586 / lambda * std::sin(dir);
    ph[m] = rng.uniform(0, 6.283185307179586);
    amp[m] = rng.normal() * cfg_.fpn_lowfreq_K * k / std::sqrt(kWaves / 2.0);
  }
  const double rate = cfg_.fpn_drift_K_per_min * k / 60.0 * 0.7071;
  parallelFor(h_, threads_, [&](int y) {
    for (int x = 0; x < w_; x += 2) {
      const size_t i = static_cast<size_t>(y) * w_ + x;
      float p0a, p0b, p1a, p1b;
      normalPair(hash64(seed_, kStreamFpnPixel, e, i), &p0a, &p0b);
      normalPair(hash64(seed_, kStreamFpnPixel, e + 0x100000000ULL, i), &p1a, &p1b);
      const float pa[2] = {p0a, p0b}, pb[2] = {p1a, p1b};
      for (int j = 0; j < 2 && x + j < w_; ++j) {
        double lf = 0;
        for (int m = 0; m < kWaves; ++m) lf += amp[m] * std::cos(kx[m] * (x + j) + ky[m] * y + ph[m]);
        offset0_[i + j] = static_cast<float>(col0[x + j] + cfg_.fpn_pixel_K * k * pa[j] + lf);
        drift_[i + j] = static_cast<float>(rate * (col1[x + j] + pb[j]));
      }
    }
  });
}

void ThermalSensor::optics(const RenderBuffers& r, std::vector<float>* out) const {
  const int w = r.width, h = r.height;
  const size_t n = static_cast<size_t>(w) * h;
  std::vector<float>& lagged = lagged_;
  lagged.resize(n);
  const float* T = r.temperature.data();
  const bool lag = !lag_tables_.empty() && r.flow.size() == 2 * n;
  const int ntab = static_cast<int>(lag_tables_.size());
  auto bilinear = [&](float x, float y) {
    x = std::clamp(x, 0.0f, static_cast<float>(w - 1));
    y = std::clamp(y, 0.0f, static_cast<float>(h - 1));
    const int x0 = std::min(static_cast<int>(x), w - 2), y0 = std::min(static_cast<int>(y), h - 2);
    const float tx = x - x0, ty = y - y0;
    const float* p = T + static_cast<size_t>(y0) * w + x0;
    return (p[0] + (p[1] - p[0]) * tx) * (1 - ty) + (p[w] + (p[w + 1] - p[w]) * tx) * ty;
  };
  parallelFor(h, threads_, [&](int y) {
    for (int x = 0; x < w; ++x) {
      const size_t i = static_cast<size_t>(y) * w + x;
      if (!lag || w < 2 || h < 2) {
        lagged[i] = T[i];
        continue;
      }
      const float fx = r.flow[2 * i], fy = r.flow[2 * i + 1];
      if (fx * fx + fy * fy < 0.04f) {  // under 0.2 px of smear: nothing to gather
        lagged[i] = T[i];
        continue;
      }
      // Enough samples that the smear over the main mass (2 tau = the flow's length) has no gaps
      // over ~2 px (the PSF closes them): 4, 8, 16 or 32 of them.
      const float len = 0.5f * std::sqrt(fx * fx + fy * fy);
      int j = 0;
      while (j + 1 < ntab && static_cast<float>(lag_tables_[j].size()) < len) ++j;
      const std::vector<float>& tab = lag_tables_[j];
      float acc = 0;
      for (float a : tab) acc += bilinear(x - a * fx, y - a * fy);
      lagged[i] = acc / static_cast<float>(tab.size());
    }
  });
  out->resize(n);
  if (!(cfg_.blur_sigma_px > 0)) {
    *out = lagged;
    return;
  }
  const int rad = std::max(1, static_cast<int>(std::ceil(2.5 * cfg_.blur_sigma_px)));
  cv::Mat kern(2 * rad + 1, 1, CV_32F);
  float ks = 0;
  for (int j = -rad; j <= rad; ++j)
    ks += kern.at<float>(j + rad) = std::exp(-0.5f * j * j / static_cast<float>(cfg_.blur_sigma_px * cfg_.blur_sigma_px));
  kern /= ks;
  const cv::Mat src(h, w, CV_32F, lagged.data());
  cv::Mat dst(h, w, CV_32F, out->data());
  cv::sepFilter2D(src, dst, CV_32F, kern, kern, cv::Point(-1, -1), 0, cv::BORDER_REPLICATE);
}

float ThermalSensor::enterEpoch(double t) {
  const int epoch = epochAt(t);
  if (epoch != epoch_) buildEpoch(epoch);
  double t_reset = 0.0;
  for (int i = 0; i < epoch; ++i) t_reset = nucs_[i].t_start + nucs_[i].duration;
  return static_cast<float>(t - t_reset);
}

void ThermalSensor::fixedPattern(double t, const std::vector<float>* irr, std::vector<float>* out) {
  const float dt = enterEpoch(t);
  const float G = static_cast<float>(gainAt(t) * cfg_.counts_per_kelvin);
  const float Tref = static_cast<float>(cfg_.reference_K);
  const bool gain = irr && irr->size() == offset0_.size();
  out->resize(offset0_.size());
  for (std::size_t p = 0; p < offset0_.size(); ++p)
    (*out)[p] = offset0_[p] + drift_[p] * dt + (gain ? G * (gain_map_[p] - 1.0f) * ((*irr)[p] - Tref) : 0.0f);
}

void ThermalSensor::detect(const std::vector<float>& irr, std::uint64_t frame_index, double t, std::uint16_t* out) {
  const float dt = enterEpoch(t);
  const float G = static_cast<float>(gainAt(t) * cfg_.counts_per_kelvin);
  const float base = static_cast<float>(cfg_.counts_at_reference + offsetCountsAt(t));
  const float Tref = static_cast<float>(cfg_.reference_K);
  const float sigma = cfg_.noise ? static_cast<float>(noiseCounts()) : 0.0f;
  const float maxv = static_cast<float>((1 << cfg_.bits) - 1);
  const float* Q = normalTable().q;
  parallelFor(h_, threads_, [&](int y) {
    const size_t row = static_cast<size_t>(y) * w_;
    for (int x = 0; x < w_; x += 4) {
      const size_t i = row + x;
      const std::uint64_t hsh = sigma > 0 ? hash64(seed_, kStreamTemporalNoise, frame_index, i) : 0;
      for (int j = 0; j < 4 && x + j < w_; ++j) {
        const size_t p = i + j;
        const float nz = sigma > 0 ? Q[(hsh >> (16 * j)) & 0xffffu] : 0.0f;
        const float c = base + G * gain_map_[p] * (irr[p] - Tref) + offset0_[p] + drift_[p] * dt + sigma * nz;
        // Round half up after clipping (c >= 0): cheaper than nearbyint, same for all inputs.
        out[p] = static_cast<std::uint16_t>(std::clamp(c, 0.0f, maxv) + 0.5f);
      }
    }
  });
}

}  // namespace tptio::sim
