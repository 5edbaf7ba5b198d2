#include "tptio/frontend/thermalpoint.h"

#include <time.h>
#include <unistd.h>

#include <algorithm>
#include <cmath>
#include <filesystem>

#include <opencv2/imgproc.hpp>

#include "tptio/core/error.h"
#include "tptio/core/log.h"
#include "tptio/core/stopwatch.h"
#include "tptio/frontend/image_normalization.h"
#include "tptio/frontend/thermalpoint_factory_hook.h"

namespace tptio {

namespace fs = std::filesystem;

namespace {

std::string findUpwards(fs::path dir, int levels) {
  for (int i = 0; i <= levels && !dir.empty(); ++i) {
    const fs::path candidate = dir / "models" / "thermalpoint.onnx";
    std::error_code ec;
    if (fs::is_regular_file(candidate, ec)) return candidate.string();
    if (dir == dir.parent_path()) break;
    dir = dir.parent_path();
  }
  return {};
}

}  // namespace

std::string defaultThermalPointModelPath() {
  std::error_code ec;
  const fs::path exe = fs::read_symlink("/proc/self/exe", ec);
  if (!ec) {
    const std::string p = findUpwards(exe.parent_path(), 5);
    if (!p.empty()) return p;
  }
  const fs::path cwd = fs::current_path(ec);
  if (!ec) return findUpwards(cwd, 5);
  return {};
}

ThermalPointDetector::ThermalPointDetector(const ThermalPointConfig& config) : config_(config) {
  model_path_ = config.model_path.empty() ? defaultThermalPointModelPath() : config.model_path;
  if (model_path_.empty())
    throw InputError("ThermalPoint: models/thermalpoint.onnx not found next to the executable or the "
                     "working directory; pass the model path explicitly");
  std::error_code ec;
  if (!fs::is_regular_file(model_path_, ec)) throw InputError(where(model_path_, 0, "ThermalPoint model not found"));
  try {
    net_ = cv::dnn::readNetFromONNX(model_path_);
  } catch (const cv::Exception& e) {
    throw InputError(where(model_path_, 0, std::string("cannot load ONNX model: ") + e.what()));
  }
  if (net_.empty()) throw InputError(where(model_path_, 0, "cannot load ONNX model"));
  net_.setPreferableBackend(cv::dnn::DNN_BACKEND_OPENCV);
  net_.setPreferableTarget(cv::dnn::DNN_TARGET_CPU);
  TPTIO_LOG(Debug) << "ThermalPoint model " << model_path_;
}

cv::Mat ThermalPointDetector::forward(const cv::Mat& padded) {
  CV_Assert(padded.type() == CV_32FC1 && padded.rows % 8 == 0 && padded.cols % 8 == 0);
  // cv::setNumThreads is process-wide and not free: only when it would change something
  if (config_.threads > 0 && cv::getNumThreads() != config_.threads) cv::setNumThreads(config_.threads);
  const int shape[4] = {1, 1, padded.rows, padded.cols};
  const cv::Mat src = padded.isContinuous() ? padded : padded.clone();
  net_.setInput(cv::Mat(4, shape, CV_32F, const_cast<float*>(src.ptr<float>())));
  cv::Mat out = net_.forward();  // 1 x 65 x Hc x Wc
  CV_Assert(out.dims == 4 && out.size[1] == 65 && out.type() == CV_32F && out.isContinuous());
  return out;
}

cv::Mat ThermalPointDetector::logits(const cv::Mat& normalized) {
  const cv::Mat out = forward(normalized);
  const int sz[3] = {65, out.size[2], out.size[3]};
  return cv::Mat(3, sz, CV_32F, const_cast<float*>(out.ptr<float>())).clone();
}

namespace {

double processCpuMs() {
  timespec t{};
  clock_gettime(CLOCK_PROCESS_CPUTIME_ID, &t);
  return double(t.tv_sec) * 1e3 + double(t.tv_nsec) * 1e-6;
}

/// Consecutive stages of one detect(): wall and process CPU time of each.
class StageClock {
 public:
  explicit StageClock(ThermalPointTimings* t) : t_(t), wall_(SteadyClock::now()), cpu_(processCpuMs()) {}
  void lap(ThermalPointTimings::Stage s) {
    t_->wall_ms[s] = lapMs(&wall_);
    const double c = processCpuMs();
    t_->cpu_ms[s] = c - cpu_;
    cpu_ = c;
  }

 private:
  ThermalPointTimings* t_;
  SteadyClock::time_point wall_;
  double cpu_;
};

/// Softmax over the 65 channels of one cell (channel k at L[k * plane]) with the cell's maximum
/// logit m; writes the 64 pixel probabilities. The same float/double arithmetic in the same
/// order as cellLogitsToHeatmap (no fast-math), so both give bit-identical scores.
inline void cellProbabilities(const float* L, size_t plane, float m, float* p64) {
  float e[65];
  double sum = 0;
  for (int k = 0; k < 65; ++k) {
    e[k] = std::exp(L[k * plane] - m);
    sum += e[k];
  }
  const float inv = static_cast<float>(1.0 / sum);
  for (int k = 0; k < 64; ++k) p64[k] = e[k] * inv;
}

/// Max of the 64 pixel logits of every cell (plane by plane, vectorizable).
void pixelLogitMax(const float* L, size_t plane, std::vector<float>* m64) {
  m64->assign(L, L + plane);
  float* m = m64->data();
  for (int k = 1; k < 64; ++k) {
    const float* Lk = L + k * plane;
    for (size_t i = 0; i < plane; ++i) m[i] = std::max(m[i], Lk[i]);
  }
}

}  // namespace

cv::Mat cellLogitsToHeatmap(const cv::Mat& logits) {
  // The previous dense code, unchanged (the benchmark's reference); cellProbabilities() is the
  // same arithmetic per cell.
  CV_Assert(logits.dims == 3 && logits.size[0] == 65 && logits.type() == CV_32F);
  const int hc = logits.size[1], wc = logits.size[2];
  const size_t plane = static_cast<size_t>(hc) * wc;
  const float* L = logits.ptr<float>();
  cv::Mat heat(hc * 8, wc * 8, CV_32FC1);
  float e[65];
  for (int cy = 0; cy < hc; ++cy) {
    for (int cx = 0; cx < wc; ++cx) {
      const size_t off = static_cast<size_t>(cy) * wc + cx;
      float m = L[off];
      for (int k = 1; k < 65; ++k) m = std::max(m, L[k * plane + off]);
      double sum = 0;
      for (int k = 0; k < 65; ++k) {
        e[k] = std::exp(L[k * plane + off] - m);
        sum += e[k];
      }
      const float inv = static_cast<float>(1.0 / sum);
      for (int k = 0; k < 64; ++k) heat.at<float>(cy * 8 + k / 8, cx * 8 + k % 8) = e[k] * inv;
    }
  }
  return heat;
}

cv::Mat ThermalPointDetector::networkInput(const cv::Mat& image, cv::Size* valid) const {
  if (image.empty() || image.channels() != 1 || (image.depth() != CV_16U && image.depth() != CV_8U))
    throw InputError("ThermalPoint: expected a CV_16UC1 or CV_8UC1 image");
  cv::Mat src = image;
  if (config_.half_resolution) cv::resize(image, src, cv::Size(image.cols / 2, image.rows / 2), 0, 0, cv::INTER_AREA);
  cv::Mat norm = normalizeForNetwork(src);
  *valid = norm.size();
  const int ph = (8 - norm.rows % 8) % 8, pw = (8 - norm.cols % 8) % 8;
  if (!ph && !pw) return norm;
  cv::Mat padded;
  cv::copyMakeBorder(norm, padded, 0, ph, 0, pw, cv::BORDER_REPLICATE);
  return padded;
}

cv::Mat ThermalPointDetector::heatmap(const cv::Mat& image) {
  cv::Size valid;
  const cv::Mat padded = networkInput(image, &valid);
  cv::Mat heat = cellLogitsToHeatmap(logits(padded));
  return heat(cv::Rect(0, 0, valid.width, valid.height)).clone();
}

std::vector<Keypoint> ThermalPointDetector::detectReference(const cv::Mat& image, const cv::Mat& mask,
                                                            const DetectorOptions& opts) {
  timings_ = {};
  StageClock clock(&timings_);
  cv::Size valid;
  const cv::Mat padded = networkInput(image, &valid);
  clock.lap(ThermalPointTimings::kNormalize);
  const cv::Mat lg = logits(padded);
  clock.lap(ThermalPointTimings::kForward);
  const cv::Mat heat = cellLogitsToHeatmap(lg)(cv::Rect(0, 0, valid.width, valid.height)).clone();
  const float thr = std::max(config_.candidate_threshold, opts.threshold);
  const float s = config_.half_resolution ? 2.f : 1.f;
  std::vector<Keypoint> cand;
  cand.reserve(4096);
  for (int y = 0; y < heat.rows; ++y) {
    const float* h = heat.ptr<float>(y);
    for (int x = 0; x < heat.cols; ++x)
      if (h[x] >= thr) cand.push_back({(x + 0.5f) * s - 0.5f, (y + 0.5f) * s - 0.5f, h[x]});
  }
  timings_.cells = timings_.cells_decoded = lg.size[1] * lg.size[2];
  timings_.candidates = static_cast<int>(cand.size());
  clock.lap(ThermalPointTimings::kDecode);
  auto kept = nmsTopKOccupancyMap(std::move(cand), image.cols, image.rows, opts, mask);
  clock.lap(ThermalPointTimings::kNms);
  return kept;
}

std::vector<Keypoint> ThermalPointDetector::detect(const cv::Mat& image, const cv::Mat& mask,
                                                   const DetectorOptions& opts) {
  if (config_.reference_postprocess) return detectReference(image, mask, opts);
  timings_ = {};
  StageClock clock(&timings_);
  cv::Size valid;
  const cv::Mat padded = networkInput(image, &valid);
  clock.lap(ThermalPointTimings::kNormalize);
  const cv::Mat out = forward(padded);
  clock.lap(ThermalPointTimings::kForward);

  const int hc = out.size[2], wc = out.size[3];
  const size_t plane = static_cast<size_t>(hc) * wc;
  const float* L = out.ptr<float>();
  const float* Ld = L + 64 * plane;
  const float thr = std::max(config_.candidate_threshold, opts.threshold);
  const float s = config_.half_resolution ? 2.f : 1.f;
  // A cell's best pixel has p = e_max / sum <= e_max / (e_max + e_dustbin) = 1 / (1 + exp(Ld - m64)):
  // below thr when Ld - m64 > log(1/thr - 1). The 1e-3 margin (0.1 % in probability) covers
  // the float rounding of the computed probabilities, so no pixel >= thr is ever skipped.
  const bool can_skip = thr > 0.f && thr < 1.f;
  const float skip_gap = can_skip ? static_cast<float>(std::log(1.0 / thr - 1.0)) + 1e-3f : 0.f;
  pixelLogitMax(L, plane, &m64_);
  probs_.resize(static_cast<size_t>(wc) * 64);
  live_.resize(wc);
  std::vector<Keypoint> cand;
  cand.reserve(2048);
  int decoded = 0;
  for (int cy = 0; cy < hc && cy * 8 < valid.height; ++cy) {
    int n_live = 0;
    for (int cx = 0; cx < wc && cx * 8 < valid.width; ++cx) {
      const size_t off = static_cast<size_t>(cy) * wc + cx;
      if (can_skip && Ld[off] - m64_[off] > skip_gap) continue;
      cellProbabilities(L + off, plane, std::max(m64_[off], Ld[off]), &probs_[static_cast<size_t>(n_live) * 64]);
      live_[n_live++] = cx;
    }
    decoded += n_live;
    // row-major pixel order, as the dense scan: equal scores keep the same order through NMS
    for (int r = 0; r < 8; ++r) {
      const int y = cy * 8 + r;
      if (y >= valid.height) break;
      for (int i = 0; i < n_live; ++i) {
        const float* p = &probs_[static_cast<size_t>(i) * 64 + r * 8];
        const int x0 = live_[i] * 8;
        const int nc = std::min(8, valid.width - x0);
        for (int c = 0; c < nc; ++c)
          if (p[c] >= thr) cand.push_back({(x0 + c + 0.5f) * s - 0.5f, (y + 0.5f) * s - 0.5f, p[c]});
      }
    }
  }
  timings_.cells = static_cast<int>(plane);
  timings_.cells_decoded = decoded;
  timings_.candidates = static_cast<int>(cand.size());
  clock.lap(ThermalPointTimings::kDecode);
  auto kept = nmsTopK(std::move(cand), image.cols, image.rows, opts, mask);
  clock.lap(ThermalPointTimings::kNms);
  return kept;
}

std::unique_ptr<Detector> makeThermalPointDetector(const DetectorFactoryOptions& options) {
  ThermalPointConfig c;
  c.model_path = options.model_path;
  return std::make_unique<ThermalPointDetector>(c);
}

}  // namespace tptio
