#include "tptio/frontend/thermalpoint.h"

#include <unistd.h>

#include <algorithm>
#include <cmath>
#include <filesystem>

#include <opencv2/imgproc.hpp>

#include "tptio/core/error.h"
#include "tptio/core/log.h"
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

cv::Mat ThermalPointDetector::logits(const cv::Mat& normalized) {
  CV_Assert(normalized.type() == CV_32FC1 && normalized.rows % 8 == 0 && normalized.cols % 8 == 0);
  if (config_.threads > 0) cv::setNumThreads(config_.threads);
  const int shape[4] = {1, 1, normalized.rows, normalized.cols};
  cv::Mat blob(4, shape, CV_32F, const_cast<float*>(normalized.ptr<float>()));
  if (!normalized.isContinuous()) blob = cv::Mat(4, shape, CV_32F, normalized.clone().data).clone();
  net_.setInput(blob);
  cv::Mat out = net_.forward();  // 1 x 65 x Hc x Wc
  CV_Assert(out.dims == 4 && out.size[1] == 65);
  const int sz[3] = {65, out.size[2], out.size[3]};
  return cv::Mat(3, sz, CV_32F, out.ptr<float>()).clone();
}

cv::Mat cellLogitsToHeatmap(const cv::Mat& logits) {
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

cv::Mat ThermalPointDetector::heatmap(const cv::Mat& image) {
  if (image.empty() || image.channels() != 1 || (image.depth() != CV_16U && image.depth() != CV_8U))
    throw InputError("ThermalPoint: expected a CV_16UC1 or CV_8UC1 image");
  cv::Mat src = image;
  if (config_.half_resolution) cv::resize(image, src, cv::Size(image.cols / 2, image.rows / 2), 0, 0, cv::INTER_AREA);
  cv::Mat norm = normalizeForNetwork(src);
  const int ph = (8 - norm.rows % 8) % 8, pw = (8 - norm.cols % 8) % 8;
  cv::Mat padded = norm;
  if (ph || pw) cv::copyMakeBorder(norm, padded, 0, ph, 0, pw, cv::BORDER_REPLICATE);
  cv::Mat heat = cellLogitsToHeatmap(logits(padded));
  return heat(cv::Rect(0, 0, norm.cols, norm.rows)).clone();
}

std::vector<Keypoint> ThermalPointDetector::detect(const cv::Mat& image, const cv::Mat& mask,
                                                   const DetectorOptions& opts) {
  const cv::Mat heat = heatmap(image);
  const float thr = std::max(config_.candidate_threshold, opts.threshold);
  const float s = config_.half_resolution ? 2.f : 1.f;
  std::vector<Keypoint> cand;
  cand.reserve(4096);
  for (int y = 0; y < heat.rows; ++y) {
    const float* h = heat.ptr<float>(y);
    for (int x = 0; x < heat.cols; ++x)
      if (h[x] >= thr) {
        // pixel centre of the (possibly half-resolution) heatmap in input pixel coordinates
        cand.push_back({(x + 0.5f) * s - 0.5f, (y + 0.5f) * s - 0.5f, h[x]});
      }
  }
  return nmsTopK(std::move(cand), image.cols, image.rows, opts, mask);
}

std::unique_ptr<Detector> makeThermalPointDetector(const DetectorFactoryOptions& options) {
  ThermalPointConfig c;
  c.model_path = options.model_path;
  return std::make_unique<ThermalPointDetector>(c);
}

}  // namespace tptio
