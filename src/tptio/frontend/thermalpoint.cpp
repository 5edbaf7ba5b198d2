#include "tptio/frontend/thermalpoint.h"

#include <time.h>
#include <unistd.h>

#include <algorithm>
#include <climits>
#include <cmath>
#include <cstdint>
#include <filesystem>
#include <limits>

#include <opencv2/core/utility.hpp>
#include <opencv2/dnn/all_layers.hpp>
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
  const bool split = config_.split_stem && !config_.reference_postprocess && splitStem();
  TPTIO_LOG(Debug) << "ThermalPoint model " << model_path_ << (split ? " (stem in C++)" : "");
}

bool ThermalPointDetector::splitStem() {
  using cv::dnn::DictValue;
  const std::vector<cv::String> names = net_.getLayerNames();
  std::vector<cv::Ptr<cv::dnn::Layer>> layers;
  for (const auto& n : names) layers.push_back(net_.getLayer(n));
  // a strict chain: every layer's only input is the previous layer (the first's: the image)
  for (size_t i = 1; i < layers.size(); ++i) {
    const auto in = net_.getLayerInputs(net_.getLayerId(names[i]));
    if (in.size() != 1 || in[0]->name != layers[i - 1]->name) return false;
  }
  const auto isPlainRelu = [](const cv::Ptr<cv::dnn::Layer>& l) {
    const auto relu = l.dynamicCast<cv::dnn::ReLULayer>();
    return l->type == "ReLU" && relu && relu->negativeSlope == 0.f;
  };
  const auto convParams = [](const cv::Ptr<cv::dnn::Layer>& l, int in_channels, cv::dnn::LayerParams* lp) {
    const auto conv = l.dynamicCast<cv::dnn::BaseConvolutionLayer>();
    if (l->type != "Convolution" || !conv || l->blobs.empty() || l->blobs.size() > 2) return false;
    const cv::Mat& w = l->blobs[0];
    if (w.dims != 4 || w.type() != CV_32F || w.size[1] <= 0 || in_channels % w.size[1] != 0) return false;
    if (!conv->padMode.empty() || conv->kernel_size.size() != 2 || conv->pads_begin.size() != 2 ||
        conv->pads_end.size() != 2 || conv->strides.size() != 2 || conv->dilations.size() != 2)
      return false;
    for (size_t v : conv->adjust_pads)
      if (v != 0) return false;
    const auto arr = [](std::initializer_list<size_t> v) {
      std::vector<int> i(v.begin(), v.end());
      return DictValue::arrayInt(i.data(), static_cast<int>(i.size()));
    };
    lp->set("kernel_size", arr({conv->kernel_size[0], conv->kernel_size[1]}));
    lp->set("stride", arr({conv->strides[0], conv->strides[1]}));
    lp->set("dilation", arr({conv->dilations[0], conv->dilations[1]}));
    lp->set("pad", arr({conv->pads_begin[0], conv->pads_begin[1], conv->pads_end[0], conv->pads_end[1]}));
    lp->set("num_output", w.size[0]);
    lp->set("group", in_channels / w.size[1]);
    lp->set("bias_term", l->blobs.size() == 2);
    for (const auto& b : l->blobs) lp->blobs.push_back(b.clone());
    return true;
  };
  // 3x3 kernel, padding 1, dilation 1, the given stride
  const auto is3x3 = [](const cv::Ptr<cv::dnn::Layer>& l, size_t stride) {
    const auto conv = l.dynamicCast<cv::dnn::BaseConvolutionLayer>();
    if (!conv || l->blobs.empty() || l->blobs[0].dims != 4) return false;
    const cv::Mat& w = l->blobs[0];
    return w.size[2] == 3 && w.size[3] == 3 && conv->strides.size() == 2 && conv->strides[0] == stride &&
           conv->strides[1] == stride && conv->dilations.size() == 2 && conv->dilations[0] == 1 &&
           conv->dilations[1] == 1 && conv->pads_begin.size() == 2 && conv->pads_begin[0] == 1 &&
           conv->pads_begin[1] == 1 && conv->pads_end.size() == 2 && conv->pads_end[0] == 1 && conv->pads_end[1] == 1;
  };
  const auto weightsAndBias = [](const cv::Ptr<cv::dnn::Layer>& l, std::vector<float>* w, std::vector<float>* b) {
    const cv::Mat& wm = l->blobs[0];
    w->assign(wm.ptr<float>(), wm.ptr<float>() + wm.total());
    b->assign(wm.size[0], 0.f);
    if (l->blobs.size() == 2) {
      const cv::Mat& bm = l->blobs[1];
      if (bm.total() != static_cast<size_t>(wm.size[0]) || bm.type() != CV_32F) return false;
      b->assign(bm.ptr<float>(), bm.ptr<float>() + bm.total());
    }
    return true;
  };
  if (layers.size() < 3 || !isPlainRelu(layers[1])) return false;
  {
    cv::dnn::LayerParams lp;
    if (!convParams(layers[0], 1, &lp) || !is3x3(layers[0], 1) || layers[0]->blobs[0].size[1] != 1) return false;
    stem_channels_ = layers[0]->blobs[0].size[0];
    if (!weightsAndBias(layers[0], &stem_w_, &stem_b_)) return false;
  }
  // The next block's depthwise 3x3 stride-2 convolution + ReLU joins the stem when present:
  // the full-resolution stem output then never goes to memory.
  size_t first_body = 2;
  fused_dw_ = false;
  if (layers.size() >= 5 && isPlainRelu(layers[3])) {
    cv::dnn::LayerParams lp;
    const auto& l = layers[2];
    if (convParams(l, stem_channels_, &lp) && is3x3(l, 2) && l->blobs[0].size[0] == stem_channels_ &&
        l->blobs[0].size[1] == 1 && weightsAndBias(l, &dw_w_, &dw_b_)) {
      fused_dw_ = true;
      first_body = 4;
    }
  }
  cv::dnn::Net body;
  int channels = stem_channels_;
  for (size_t i = first_body; i < layers.size(); ++i) {
    const auto& l = layers[i];
    cv::dnn::LayerParams lp;
    lp.name = l->name;
    lp.type = l->type;
    if (l->type == "Identity") continue;
    if (l->type == "Convolution") {
      if (!convParams(l, channels, &lp)) return false;
      channels = l->blobs[0].size[0];
    } else if (isPlainRelu(l)) {
      lp.set("negative_slope", 0.f);
    } else {
      return false;
    }
    body.addLayerToPrev(lp.name, lp.type, lp);
  }
  if (channels != 65) return false;
  body.setPreferableBackend(cv::dnn::DNN_BACKEND_OPENCV);
  body.setPreferableTarget(cv::dnn::DNN_TARGET_CPU);
  body_ = body;
  return true;
}

void ThermalPointDetector::stemDepthwiseForward(const cv::Mat& x) {
  // Stem (3x3, stride 1, zero padding 1, ReLU) and depthwise 3x3 stride 2 (zero padding 1,
  // ReLU) per output row band. Each stem row is kept deinterleaved into even / odd columns,
  // so the stride-2 taps S[2X-1], S[2X], S[2X+1] are odd[X-1], even[X], odd[X]: contiguous,
  // vectorizable loops. The input is deinterleaved once the same way.
  const int H = x.rows, W = x.cols, C = stem_channels_;
  const int Ho = H / 2, Wo = W / 2;  // H, W are multiples of 8
  const int sz[4] = {1, C, Ho, Wo};
  stem_out_.create(4, sz, CV_32F);
  // padded input P (H+2 rows, W+2 columns, zeros around): even columns Pe[j] = P[2j],
  // odd columns Po[j] = P[2j+1], j = 0..Wo
  const int Wp = Wo + 1;
  stem_in_.create(2 * (H + 2), Wp, CV_32F);
  stem_in_.setTo(0);
  for (int y = 0; y < H; ++y) {
    const float* src = x.ptr<float>(y);
    float* pe = stem_in_.ptr<float>(2 * (y + 1));
    float* po = stem_in_.ptr<float>(2 * (y + 1) + 1);
    // P[i] = src[i - 1]: P[2j] = src[2j - 1], P[2j + 1] = src[2j]
    for (int j = 1; j <= Wo; ++j) pe[j] = src[2 * j - 1];
    for (int j = 0; j < Wo; ++j) po[j] = src[2 * j];
  }
  float* out = stem_out_.ptr<float>();
  const size_t plane_out = static_cast<size_t>(Ho) * Wo;
  cv::parallel_for_(cv::Range(0, Ho), [&](const cv::Range& rows) {
    // ring of 3 stem rows: per slot, per channel, even columns (Wo) and odd columns with one
    // leading zero (Wo + 1: index X holds S[2X - 1])
    const size_t even_len = Wo, odd_len = Wo + 1, slot_len = static_cast<size_t>(C) * (even_len + odd_len);
    std::vector<float> ring(3 * slot_len);
    int slot_row[3] = {INT32_MIN, INT32_MIN, INT32_MIN};
    const auto stemRow = [&](int sr) -> const float* {  // slot of stem row sr (-1 .. H-1)
      const int k = (sr + 3) % 3;
      float* slot = &ring[k * slot_len];
      if (slot_row[k] == sr) return slot;
      slot_row[k] = sr;
      if (sr < 0 || sr >= H) {
        std::fill(slot, slot + slot_len, 0.f);  // the depthwise conv's zero padding
        return slot;
      }
      const float* __restrict e0 = stem_in_.ptr<float>(2 * sr);
      const float* __restrict o0 = stem_in_.ptr<float>(2 * sr + 1);
      const float* __restrict e1 = stem_in_.ptr<float>(2 * sr + 2);
      const float* __restrict o1 = stem_in_.ptr<float>(2 * sr + 3);
      const float* __restrict e2 = stem_in_.ptr<float>(2 * sr + 4);
      const float* __restrict o2 = stem_in_.ptr<float>(2 * sr + 5);
      for (int c = 0; c < C; ++c) {
        const float* w = &stem_w_[static_cast<size_t>(c) * 9];
        const float w0 = w[0], w1 = w[1], w2 = w[2], w3 = w[3], w4 = w[4], w5 = w[5], w6 = w[6], w7 = w[7], w8 = w[8];
        const float b = stem_b_[c];
        float* __restrict ev = slot + static_cast<size_t>(c) * (even_len + odd_len);
        float* __restrict od = ev + even_len;
        od[0] = 0.f;
        for (int j = 0; j < Wo; ++j) {  // stem column 2j: P[2j], P[2j+1], P[2j+2]
          const float v = b + w0 * e0[j] + w1 * o0[j] + w2 * e0[j + 1] + w3 * e1[j] + w4 * o1[j] + w5 * e1[j + 1] +
                          w6 * e2[j] + w7 * o2[j] + w8 * e2[j + 1];
          ev[j] = v > 0.f ? v : 0.f;
        }
        for (int j = 0; j < Wo; ++j) {  // stem column 2j+1: P[2j+1], P[2j+2], P[2j+3]
          const float v = b + w0 * o0[j] + w1 * e0[j + 1] + w2 * o0[j + 1] + w3 * o1[j] + w4 * e1[j + 1] +
                          w5 * o1[j + 1] + w6 * o2[j] + w7 * e2[j + 1] + w8 * o2[j + 1];
          od[j + 1] = v > 0.f ? v : 0.f;
        }
      }
      return slot;
    };
    for (int Y = rows.start; Y < rows.end; ++Y) {
      const float* sa = stemRow(2 * Y - 1);
      const float* sb = stemRow(2 * Y);
      const float* sc = stemRow(2 * Y + 1);
      for (int c = 0; c < C; ++c) {
        const size_t off = static_cast<size_t>(c) * (even_len + odd_len);
        const float* __restrict ea = sa + off;
        const float* __restrict oa = ea + even_len;
        const float* __restrict eb = sb + off;
        const float* __restrict ob = eb + even_len;
        const float* __restrict ec = sc + off;
        const float* __restrict oc = ec + even_len;
        const float* w = &dw_w_[static_cast<size_t>(c) * 9];
        const float w0 = w[0], w1 = w[1], w2 = w[2], w3 = w[3], w4 = w[4], w5 = w[5], w6 = w[6], w7 = w[7], w8 = w[8];
        const float b = dw_b_[c];
        float* __restrict o = out + c * plane_out + static_cast<size_t>(Y) * Wo;
        for (int X = 0; X < Wo; ++X) {
          const float v = b + w0 * oa[X] + w1 * ea[X] + w2 * oa[X + 1] + w3 * ob[X] + w4 * eb[X] + w5 * ob[X + 1] +
                          w6 * oc[X] + w7 * ec[X] + w8 * oc[X + 1];
          o[X] = v > 0.f ? v : 0.f;
        }
      }
    }
  });
}

void ThermalPointDetector::stemForward(const cv::Mat& x) {
  const int H = x.rows, W = x.cols, C = stem_channels_;
  const int sz[4] = {1, C, H, W};
  stem_out_.create(4, sz, CV_32F);
  cv::copyMakeBorder(x, stem_in_, 1, 1, 1, 1, cv::BORDER_CONSTANT, cv::Scalar(0));  // the ONNX zero padding
  float* out = stem_out_.ptr<float>();
  cv::parallel_for_(cv::Range(0, H), [&](const cv::Range& rows) {
    for (int y = rows.start; y < rows.end; ++y) {
      const float* __restrict r0 = stem_in_.ptr<float>(y);
      const float* __restrict r1 = stem_in_.ptr<float>(y + 1);
      const float* __restrict r2 = stem_in_.ptr<float>(y + 2);
      for (int c = 0; c < C; ++c) {
        const float* w = &stem_w_[static_cast<size_t>(c) * 9];
        const float w0 = w[0], w1 = w[1], w2 = w[2], w3 = w[3], w4 = w[4], w5 = w[5], w6 = w[6], w7 = w[7], w8 = w[8];
        const float b = stem_b_[c];
        float* __restrict o = out + (static_cast<size_t>(c) * H + y) * W;
        for (int i = 0; i < W; ++i) {
          const float v = b + w0 * r0[i] + w1 * r0[i + 1] + w2 * r0[i + 2] + w3 * r1[i] + w4 * r1[i + 1] +
                          w5 * r1[i + 2] + w6 * r2[i] + w7 * r2[i + 1] + w8 * r2[i + 2];
          o[i] = v > 0.f ? v : 0.f;
        }
      }
    }
  });
}

cv::Mat ThermalPointDetector::forward(const cv::Mat& padded) {
  CV_Assert(padded.type() == CV_32FC1 && padded.rows % 8 == 0 && padded.cols % 8 == 0);
  // cv::setNumThreads is process-wide and not free: only when it would change something
  if (config_.threads > 0 && cv::getNumThreads() != config_.threads) cv::setNumThreads(config_.threads);
  cv::Mat out;  // 1 x 65 x Hc x Wc
  if (!body_.empty()) {
    if (fused_dw_) stemDepthwiseForward(padded);
    else stemForward(padded);
    body_.setInput(stem_out_);
    out = body_.forward();
  } else {
    const int shape[4] = {1, 1, padded.rows, padded.cols};
    const cv::Mat src = padded.isContinuous() ? padded : padded.clone();
    net_.setInput(cv::Mat(4, shape, CV_32F, const_cast<float*>(src.ptr<float>())));
    out = net_.forward();
  }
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

/// Consecutive stages of one detect(): wall and process CPU time of each (summed when a stage repeats).
class StageClock {
 public:
  explicit StageClock(ThermalPointTimings* t) : t_(t), wall_(SteadyClock::now()), cpu_(processCpuMs()) {}
  void lap(ThermalPointTimings::Stage s) {
    t_->wall_ms[s] += lapMs(&wall_);
    const double c = processCpuMs();
    t_->cpu_ms[s] += c - cpu_;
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

cv::Mat ThermalPointDetector::networkInput(const cv::Mat& image, cv::Size* valid) {
  if (image.empty() || image.channels() != 1 ||
      (image.depth() != CV_16U && image.depth() != CV_8U && image.depth() != CV_32F))
    throw InputError("ThermalPoint: expected a CV_16UC1, CV_8UC1 or CV_32FC1 (counts) image");
  cv::Mat src = image;
  if (config_.half_resolution) {
    cv::resize(image, half_, cv::Size(image.cols / 2, image.rows / 2), 0, 0, cv::INTER_AREA);
    src = half_;
  }
  normalizeForNetwork(src, &norm_);  // into the reused buffer
  *valid = norm_.size();
  const int ph = (8 - norm_.rows % 8) % 8, pw = (8 - norm_.cols % 8) % 8;
  if (!ph && !pw) return norm_;
  cv::copyMakeBorder(norm_, padded_, 0, ph, 0, pw, cv::BORDER_REPLICATE);
  return padded_;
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
  refineSubpixel(lg.ptr<float>(), lg.size[1], lg.size[2], valid, opts.nms_radius, image.cols, image.rows, &kept);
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
  const float thr = std::max(config_.candidate_threshold, opts.threshold);
  pixelLogitMax(L, plane, &m64_);
  // Top-k shortcut, exact: greedy NMS visits candidates best first and stops at the k-th kept
  // point, so if the candidates >= t already give k kept points, the lower ones are never
  // visited and the result is the same as with all of them. Try t = 0.01, then 0.001, then
  // the real threshold (low thresholds such as the default 1e-4 make most pixels candidates).
  std::vector<float> ladder;
  if (opts.max_keypoints > 0)
    for (float t : {1e-2f, 1e-3f})
      if (t > thr) ladder.push_back(t);
  ladder.push_back(thr);
  std::vector<Keypoint> kept;
  timings_.cells = static_cast<int>(plane);
  for (size_t step = 0; step < ladder.size(); ++step) {
    std::vector<Keypoint> cand;
    timings_.cells_decoded = decodeCandidates(L, hc, wc, valid, ladder[step], &cand);
    timings_.candidates = static_cast<int>(cand.size());
    clock.lap(ThermalPointTimings::kDecode);
    kept = nmsTopK(std::move(cand), image.cols, image.rows, opts, mask);
    clock.lap(ThermalPointTimings::kNms);
    if (static_cast<int>(kept.size()) >= opts.max_keypoints) break;
  }
  refineSubpixel(L, hc, wc, valid, opts.nms_radius, image.cols, image.rows, &kept);
  clock.lap(ThermalPointTimings::kNms);
  return kept;
}

void ThermalPointDetector::refineSubpixel(const float* L, int hc, int wc, cv::Size valid, int nms_radius,
                                          int image_width, int image_height, std::vector<Keypoint>* kept) {
  const int r = nms_radius / 2;
  if (config_.subpixel_iterations <= 0 || r < 1 || kept->empty()) return;
  const size_t plane = static_cast<size_t>(hc) * wc;
  const double s = config_.half_resolution ? 2.0 : 1.0;
  // a cell's 64 pixel probabilities, computed once per call when a window first reaches it
  cell_probs_.resize(plane * 64);
  cell_done_.assign(plane, 0);
  auto prob = [&](int x, int y) -> float {
    const size_t off = static_cast<size_t>(y / 8) * wc + x / 8;
    float* p64 = &cell_probs_[off * 64];
    if (!cell_done_[off]) {
      float m = L[off];
      for (int k = 1; k < 65; ++k) m = std::max(m, L[k * plane + off]);
      cellProbabilities(L + off, plane, m, p64);
      cell_done_[off] = 1;
    }
    return p64[(y % 8) * 8 + x % 8];
  };
  std::vector<Keypoint> out;
  out.reserve(kept->size());
  for (const auto& k : *kept) {
    // mean shift on the probabilities: the centre of the peak's mass, not its brightest pixel
    double cx = (k.x + 0.5) / s - 0.5, cy = (k.y + 0.5) / s - 0.5;
    for (int it = 0; it < config_.subpixel_iterations; ++it) {
      const int xi = static_cast<int>(std::lround(cx)), yi = static_cast<int>(std::lround(cy));
      double sw = 0, sx = 0, sy = 0;
      for (int y = std::max(0, yi - r); y <= std::min(valid.height - 1, yi + r); ++y)
        for (int x = std::max(0, xi - r); x <= std::min(valid.width - 1, xi + r); ++x) {
          const double w = prob(x, y);
          sw += w;
          sx += w * x;
          sy += w * y;
        }
      if (!(sw > 0)) break;
      cx = sx / sw;
      cy = sy / sw;
    }
    Keypoint q = k;
    q.x = static_cast<float>(std::clamp((cx + 0.5) * s - 0.5, 0.0, image_width - 1.0));
    q.y = static_cast<float>(std::clamp((cy + 0.5) * s - 0.5, 0.0, image_height - 1.0));
    // two maxima of one blob converge to its centre: the weaker is the same point
    bool duplicate = false;
    for (const auto& o : out)
      if (std::max(std::abs(o.x - q.x), std::abs(o.y - q.y)) < 1.f) {
        duplicate = true;
        break;
      }
    if (!duplicate) out.push_back(q);
  }
  kept->swap(out);
}

int ThermalPointDetector::decodeCandidates(const float* L, int hc, int wc, cv::Size valid, float thr,
                                           std::vector<Keypoint>* cand) {
  const size_t plane = static_cast<size_t>(hc) * wc;
  const float* Ld = L + 64 * plane;
  const float s = config_.half_resolution ? 2.f : 1.f;
  // A cell's best pixel has p = e_max / sum <= e_max / (e_max + e_dustbin) = 1 / (1 + exp(Ld - m64)):
  // below thr when Ld - m64 > log(1/thr - 1). The 1e-3 margin (0.1 % in probability) covers
  // the float rounding of the computed probabilities, so no pixel >= thr is ever skipped.
  const bool can_skip = thr > 0.f && thr < 1.f;
  const float skip_gap = can_skip ? static_cast<float>(std::log(1.0 / thr - 1.0)) + 1e-3f : 0.f;
  probs_.resize(static_cast<size_t>(wc) * 64);
  live_.resize(wc);
  cand->clear();
  cand->reserve(2048);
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
      const float yc = (y + 0.5f) * s - 0.5f;
      for (int i = 0; i < n_live; ++i) {
        const float* p = &probs_[static_cast<size_t>(i) * 64 + r * 8];
        const int x0 = live_[i] * 8;
        const int nc = std::min(8, valid.width - x0);
        for (int c = 0; c < nc; ++c)
          if (p[c] >= thr) cand->push_back({(x0 + c + 0.5f) * s - 0.5f, yc, p[c]});
      }
    }
  }
  return decoded;
}

std::unique_ptr<Detector> makeThermalPointDetector(const DetectorFactoryOptions& options) {
  ThermalPointConfig c;
  c.model_path = options.model_path;
  c.half_resolution = options.thermalpoint_half_resolution;
  c.threads = options.thermalpoint_threads;
  return std::make_unique<ThermalPointDetector>(c);
}

}  // namespace tptio
